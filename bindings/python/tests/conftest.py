# SPDX-License-Identifier: Apache-2.0
"""pytest set-up for the glovekit binding: the real libglovekit (GLOVEKIT_LIBRARY, set by
ctest to the build tree's library) and the simulated glove (sim://).

The library reads and writes calibration files in GLOVEKIT_CONFIG_DIR (else ~/.config/glovekit):
every test session gets a fresh, empty one so that no file of the machine changes an outcome.
"""

import atexit
import os
import shutil
import sys
import tempfile

_SRC = os.path.join(os.path.dirname(os.path.abspath(__file__)), os.pardir, "src")
if os.environ.get("GLOVEKIT_TEST_INSTALLED") != "1":
    sys.path.insert(0, os.path.abspath(_SRC))

_CONFIG = tempfile.mkdtemp(prefix="glovekit-pytest-config-")
os.environ["GLOVEKIT_CONFIG_DIR"] = _CONFIG
atexit.register(shutil.rmtree, _CONFIG, True)

import pytest  # noqa: E402


@pytest.fixture
def config_dir():
    """The session's calibration directory (empty at the start of the session)."""
    return _CONFIG


@pytest.fixture(scope="session")
def abi_description():
    """glovekit-abi.json of the build (GK_ABI_JSON): the header's description."""
    path = os.environ.get("GK_ABI_JSON")
    if not path:
        pytest.fail("GK_ABI_JSON is not set: point it at <build>/bindings/glovekit-abi.json "
                    "(cmake --build <build> --target gk_abi_json)")
    from glovekit import abi_check
    return abi_check.load(path)


@pytest.fixture(scope="session")
def library_path():
    path = os.environ.get("GLOVEKIT_LIBRARY")
    if not path:
        pytest.fail("GLOVEKIT_LIBRARY is not set: point it at the build's libglovekit.so")
    return path
