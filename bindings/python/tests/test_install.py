# SPDX-License-Identifier: Apache-2.0
"""Finding the library, and installing the package offline with pip (Debian's python3)."""

import os
import shutil
import subprocess
import sys

import pytest

from glovekit import _loader

HERE = os.path.dirname(os.path.abspath(__file__))
PACKAGE_DIR = os.path.dirname(HERE)


def test_a_missing_library_named_by_the_variable_is_a_clear_error(monkeypatch, tmp_path):
    monkeypatch.setenv("GLOVEKIT_LIBRARY", str(tmp_path / "libglovekit.so"))
    with pytest.raises(_loader.LibraryNotFoundError) as e:
        _loader.load_library()
    assert "GLOVEKIT_LIBRARY" in str(e.value) and "no such file" in str(e.value)
    not_a_library = tmp_path / "libglovekit.so"
    not_a_library.write_text("hello")
    with pytest.raises(_loader.LibraryNotFoundError) as e:
        _loader.load_library()
    assert str(not_a_library) in str(e.value)


def _clean_env(**extra):
    env = {k: v for k, v in os.environ.items()
           if k not in ("GLOVEKIT_LIBRARY", "PYTHONPATH", "LD_LIBRARY_PATH")}
    env.update(extra)
    return env


def test_without_a_library_anywhere_every_place_tried_is_listed():
    code = ("from glovekit import _loader\n"
            "try:\n    _loader.load_library()\n"
            "except _loader.LibraryNotFoundError as e:\n    print(e)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         env=_clean_env(PYTHONPATH=os.path.join(PACKAGE_DIR, "src")),
                         cwd=HERE, check=True, timeout=60).stdout
    assert "libglovekit not found" in out
    assert "GLOVEKIT_LIBRARY: not set" in out
    assert "no library file in the package" in out
    assert "libglovekit.so.0" in out


def test_a_library_in_the_package_directory_is_found(tmp_path, library_path):
    package = tmp_path / "glovekit"
    shutil.copytree(os.path.join(PACKAGE_DIR, "src", "glovekit"), package,
                    ignore=shutil.ignore_patterns("__pycache__", "libglovekit.so*"))
    os.symlink(os.path.abspath(library_path), package / "libglovekit.so")
    code = "from glovekit import capi\nprint(capi.lib()._name)\n"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, env=_clean_env(PYTHONPATH=str(tmp_path)),
                         cwd=str(tmp_path), timeout=60).stdout.strip()
    assert out == str(package / "libglovekit.so")


def test_pip_installs_offline(tmp_path, library_path):
    # A copy of the package directory, so that the build leaves nothing in the source tree.
    source = tmp_path / "source"
    shutil.copytree(PACKAGE_DIR, source,
                    ignore=shutil.ignore_patterns("build", "*.egg-info", "__pycache__",
                                                  "libglovekit.so*"))
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--system-site-packages", "--without-pip",
                    str(venv)], check=True, timeout=120)
    python = str(venv / "bin" / "python")
    result = subprocess.run(
        [sys.executable, "-m", "pip", "--python", python, "install", "--no-index",
         "--no-build-isolation", "--no-cache-dir", "--disable-pip-version-check", "--no-compile",
         "-q",
         str(source)], capture_output=True, text=True, timeout=300, env=_clean_env())
    assert result.returncode == 0, result.stdout + result.stderr
    code = ("import glovekit\n"
            "from glovekit import capi\n"
            "print(glovekit.__file__)\n"
            "print(capi.lib()._name)\n"
            "print(glovekit.version_string())\n")
    out = subprocess.run([python, "-c", code], capture_output=True, text=True, check=True,
                         cwd=str(tmp_path), env=_clean_env(GLOVEKIT_LIBRARY=library_path),
                         timeout=60).stdout.split()
    assert out[0].startswith(str(venv)), out  # the installed copy, not the source tree
    assert out[1] == library_path, out
    assert out[2] == "0.12.3"
