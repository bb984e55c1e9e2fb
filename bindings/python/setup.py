# SPDX-License-Identifier: Apache-2.0
"""Wheel tags for a package that carries libglovekit (everything else is in pyproject.toml).

A wheel built with a copy of the library in src/glovekit/ (scripts/package-wheel.sh puts it
there) holds native code, so it must not claim to be pure Python: it is tagged
py3-none-<platform> (any Python 3, no Python ABI: ctypes loads the library, nothing is compiled
against Python). Without a bundled library (`pip install bindings/python` from a clone) the
package stays pure Python and finds the library as glovekit/_loader.py says.
"""

import glob
import os

from setuptools import Distribution, setup

HERE = os.path.dirname(os.path.abspath(__file__))
BUNDLED = [p for pattern in ("libglovekit.so*", "libglovekit*.dylib", "glovekit.dll")
           for p in glob.glob(os.path.join(HERE, "src", "glovekit", pattern))]

cmdclass = {}
distclass = Distribution
if BUNDLED:
    from wheel.bdist_wheel import bdist_wheel

    class PlatformWheel(bdist_wheel):
        """bdist_wheel with a platform tag and no Python ABI tag."""

        def finalize_options(self):
            super().finalize_options()
            self.root_is_pure = False

        def get_tag(self):
            _, _, platform = super().get_tag()
            return "py3", "none", platform

    class BinaryDistribution(Distribution):
        """Installed into platlib, as a package with native code must be."""

        def has_ext_modules(self):
            return True

    cmdclass["bdist_wheel"] = PlatformWheel
    distclass = BinaryDistribution

setup(cmdclass=cmdclass, distclass=distclass)
