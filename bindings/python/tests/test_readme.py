# SPDX-License-Identifier: Apache-2.0
"""The README's example (bindings/python/README.md, "## Example"), extracted and run as written
in a fresh interpreter against the build's library and plain sim:// (default sensor errors, real
time): what a new user copies must work.

It needs the pose calibration to find its holds on default sensor errors (issue 19 item 1)."""

import os
import re
import subprocess
import sys

import pytest

_HERE = os.path.dirname(os.path.abspath(__file__))
_README = os.path.join(_HERE, os.pardir, "README.md")
_SRC = os.path.abspath(os.path.join(_HERE, os.pardir, "src"))


def readme_example():
    """The first ```python block after the "## Example" heading."""
    with open(_README, encoding="utf-8") as f:
        text = f.read()
    section = text.split("\n## Example\n", 1)
    assert len(section) == 2, "README.md has no '## Example' section"
    m = re.search(r"```python\n(.*?)```", section[1], re.S)
    assert m, "no ```python block in the README's Example section"
    return m.group(1)


def test_the_example_is_the_realistic_default():
    code = readme_example()
    assert "errors=0" not in code, "the example must run on the default sensor errors"
    assert 'gk.open("sim://' in code


def test_the_example_runs_as_written(tmp_path):
    script = tmp_path / "example.py"
    script.write_text(readme_example(), encoding="utf-8")
    env = dict(os.environ)
    if env.get("GLOVEKIT_TEST_INSTALLED") != "1":
        env["PYTHONPATH"] = _SRC + os.pathsep + env.get("PYTHONPATH", "")
    env["GLOVEKIT_CONFIG_DIR"] = str(tmp_path / "config")  # nothing stored: a first run
    os.makedirs(env["GLOVEKIT_CONFIG_DIR"])
    try:
        done = subprocess.run([sys.executable, str(script)], env=env, capture_output=True,
                              text=True, timeout=150)
    except subprocess.TimeoutExpired as e:
        pytest.fail(f"the README example did not end within 150 s; output so far:\n{e.stdout}")
    assert done.returncode == 0, f"stdout:\n{done.stdout}\nstderr:\n{done.stderr}"
    # Its last line is the index tip's position, three numbers in metres.
    last = done.stdout.strip().splitlines()[-1]
    numbers = [float(x) for x in re.findall(r"-?\d+\.\d*(?:e[-+]?\d+)?", last)]
    assert len(numbers) == 3 and all(abs(x) < 2.0 for x in numbers), done.stdout
