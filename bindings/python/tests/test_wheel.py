# SPDX-License-Identifier: Apache-2.0
"""The wheel that carries libglovekit (scripts/package-wheel.sh), installed offline into a clean
venv and used with no GLOVEKIT_LIBRARY, no LD_LIBRARY_PATH and no source tree in reach."""

import os
import subprocess
import sys
import zipfile

import pytest

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(os.path.dirname(os.path.dirname(HERE)))
SCRIPT = os.path.join(REPO, "scripts", "package-wheel.sh")


def _clean_env(**extra):
    env = {k: v for k, v in os.environ.items()
           if k not in ("GLOVEKIT_LIBRARY", "PYTHONPATH", "LD_LIBRARY_PATH")}
    env.update(extra)
    return env


@pytest.fixture(scope="module")
def wheel(tmp_path_factory, library_path):
    """Built once for the tests of this file."""
    out_dir = tmp_path_factory.mktemp("dist")
    result = subprocess.run(["bash", SCRIPT, library_path, str(out_dir)], capture_output=True,
                            text=True, timeout=300, env=_clean_env())
    assert result.returncode == 0, result.stdout + result.stderr
    return result.stdout.strip().splitlines()[-1]


def test_the_wheel_carries_the_library_and_says_it_is_for_this_platform(wheel):
    name = os.path.basename(wheel)
    assert name.startswith("glovekit-") and "-py3-none-linux_" in name, name
    with zipfile.ZipFile(wheel) as z:
        names = z.namelist()
        assert "glovekit/libglovekit.so.0" in names, names
        assert "glovekit/_loader.py" in names, names
        assert "Root-Is-Purelib: false" in z.read(
            next(n for n in names if n.endswith(".dist-info/WHEEL"))).decode()


def test_the_wheel_installs_offline_into_a_clean_venv_and_streams(tmp_path, wheel):
    venv = tmp_path / "venv"
    # Debian's numpy from the system site; glovekit itself must come from the wheel only.
    subprocess.run([sys.executable, "-m", "venv", "--system-site-packages", "--without-pip",
                    str(venv)], check=True, timeout=120)
    python = str(venv / "bin" / "python")
    before = subprocess.run([python, "-c", "import glovekit"], capture_output=True, text=True,
                            cwd=str(tmp_path), env=_clean_env(), timeout=60)
    assert before.returncode != 0, "glovekit importable before the wheel is installed"
    result = subprocess.run(
        [sys.executable, "-m", "pip", "--python", python, "install", "--no-index",
         "--no-cache-dir", "--disable-pip-version-check", "-q", wheel],
        capture_output=True, text=True, timeout=300, env=_clean_env())
    assert result.returncode == 0, result.stdout + result.stderr
    code = ("import glovekit as gk\n"
            "from glovekit import capi\n"
            "print(capi.lib()._name)\n"
            "with gk.open('sim://?realtime=0&side=right') as device:\n"
            "    device.start()\n"
            "    frame = device.wait_frame(gk.Side.RIGHT, after_index=3)\n"
            "    print(frame.index)\n"
            "print(gk.version_string())\n")
    run = subprocess.run([python, "-c", code], capture_output=True, text=True, cwd=str(tmp_path),
                         env=_clean_env(GLOVEKIT_CONFIG_DIR=str(tmp_path / "config")),
                         timeout=120)
    assert run.returncode == 0, run.stdout + run.stderr
    loaded, index, version = run.stdout.split()
    assert loaded.startswith(str(venv)) and loaded.endswith("glovekit/libglovekit.so.0"), loaded
    assert int(index) > 3
    assert version == "0.12.3"


def test_a_file_that_is_not_libglovekit_is_refused_with_a_reason(tmp_path):
    missing = subprocess.run(["bash", SCRIPT, str(tmp_path / "nothing.so"), str(tmp_path / "d")],
                             capture_output=True, text=True, timeout=60, env=_clean_env())
    assert missing.returncode != 0 and "no library file" in missing.stderr, missing.stderr
    text = tmp_path / "libglovekit.so.0"
    text.write_text("not an ELF file")
    wrong = subprocess.run(["bash", SCRIPT, str(text), str(tmp_path / "d")],
                           capture_output=True, text=True, timeout=60, env=_clean_env())
    assert wrong.returncode != 0 and "not libglovekit.so.MAJOR" in wrong.stderr, wrong.stderr
    assert not list((tmp_path / "d").glob("*.whl"))
