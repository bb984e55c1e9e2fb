# SPDX-License-Identifier: Apache-2.0
"""Finding and loading libglovekit.

Order, first hit wins:
  1. the environment variable GLOVEKIT_LIBRARY: the path of the library file (a test or a
     program that wants one particular build);
  2. a copy inside this package's directory (a wheel built with the library bundled);
  3. the system loader: ``libglovekit.so.<major>`` (``glovekit.dll`` on Windows,
     ``libglovekit.<major>.dylib`` on macOS), then whatever ``ctypes.util.find_library`` finds.
"""

import ctypes
import ctypes.util
import glob
import os
import sys

#: The library's major version this binding is written for: its SONAME (GK_VERSION_MAJOR).
ABI_MAJOR = 0

ENV_VAR = "GLOVEKIT_LIBRARY"


class LibraryNotFoundError(OSError):
    """libglovekit could not be loaded from any of the places searched; ``tried`` lists them."""

    def __init__(self, tried):
        self.tried = list(tried)
        lines = "\n".join(f"  - {place}: {why}" for place, why in self.tried)
        super().__init__(
            "libglovekit not found. Set GLOVEKIT_LIBRARY to the library file (e.g. "
            "build/dev/sdk/src/capi/libglovekit.so), copy it into the glovekit package "
            f"directory, or install it where the system loader finds it. Tried:\n{lines}")


def _system_names():
    if sys.platform == "win32":
        return ["glovekit.dll"]
    if sys.platform == "darwin":
        return [f"libglovekit.{ABI_MAJOR}.dylib", "libglovekit.dylib"]
    return [f"libglovekit.so.{ABI_MAJOR}", "libglovekit.so"]


def _package_candidates():
    here = os.path.dirname(os.path.abspath(__file__))
    patterns = ["libglovekit.so*", "libglovekit*.dylib", "glovekit.dll"]
    found = []
    for p in patterns:
        found.extend(sorted(glob.glob(os.path.join(here, p))))
    return found


def load_library():
    """Loads libglovekit as described in the module docstring; raises LibraryNotFoundError."""
    tried = []
    path = os.environ.get(ENV_VAR)
    if path:
        # An explicit choice that fails is an error, not a reason to pick some other copy.
        if not os.path.isfile(path):
            raise LibraryNotFoundError([(f"{ENV_VAR}={path}", "no such file")])
        try:
            return ctypes.CDLL(path)
        except OSError as e:
            raise LibraryNotFoundError([(f"{ENV_VAR}={path}", str(e))]) from e
    tried.append((ENV_VAR, "not set"))
    candidates = _package_candidates()
    if not candidates:
        tried.append((os.path.dirname(os.path.abspath(__file__)), "no library file in the package"))
    for candidate in candidates:
        try:
            return ctypes.CDLL(candidate)
        except OSError as e:
            tried.append((candidate, str(e)))
    for name in _system_names():
        try:
            return ctypes.CDLL(name)
        except OSError as e:
            tried.append((name, str(e)))
    found = ctypes.util.find_library("glovekit")
    if found:
        try:
            return ctypes.CDLL(found)
        except OSError as e:
            tried.append((found, str(e)))
    else:
        tried.append(("ctypes.util.find_library('glovekit')", "nothing found"))
    raise LibraryNotFoundError(tried)
