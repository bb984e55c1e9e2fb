#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# A Python wheel of bindings/python that carries libglovekit, so that `pip install` of it is all a
# user does: no GLOVEKIT_LIBRARY (glovekit/_loader.py finds the copy in the package first after
# the variable). Offline, with Debian's setuptools and wheel (no build isolation, no index).
#
# Usage: scripts/package-wheel.sh LIBRARY OUT_DIR
#   LIBRARY  libglovekit.so.MAJOR.MINOR.PATCH (or a link to it), e.g. from the release preset:
#            build/release/sdk/src/capi/libglovekit.so.*.*.*
# Writes OUT_DIR/glovekit-VERSION-py3-none-linux_<arch>.whl with glovekit/libglovekit.so.MAJOR
# inside, and prints its path. The source tree is not touched (the build runs on a copy).
# The library links Debian's libhidapi-hidraw0, libusb-1.0-0 and libsodium23: the wheel is for
# Debian 12 and its derivatives, not a manylinux wheel (docs/packaging.md).
set -euo pipefail
if [ $# -ne 2 ]; then
  echo "usage: $0 LIBRARY OUT_DIR" >&2
  exit 2
fi
here=$(cd "$(dirname "$0")/.." && pwd)
library=$(readlink -f "$1")
[ -f "$library" ] || { echo "package-wheel: no library file $1" >&2; exit 1; }
soname=$( (readelf -d "$library" 2>/dev/null || true) | sed -n 's/.*(SONAME).*\[\(.*\)\]/\1/p')
case "$soname" in
  libglovekit.so.[0-9]*) ;;
  *) echo "package-wheel: $1 has SONAME '$soname', not libglovekit.so.MAJOR" >&2; exit 1 ;;
esac
mkdir -p "$2"
out=$(cd "$2" && pwd)
python=/usr/bin/python3  # Debian's, with python3-setuptools and python3-wheel
work=$(mktemp -d /tmp/gk-wheel.XXXXXX)
trap 'rm -rf "$work"' EXIT
cp -r "$here/bindings/python" "$work/python"
rm -rf "$work/python/build" "$work/python"/src/*.egg-info "$work/python/src/glovekit"/libglovekit.so*
find "$work/python" -name __pycache__ -prune -exec rm -rf {} +
# Under its SONAME: the name the loader and the dynamic linker expect.
# Stripped as the Debian package's copy is (--strip-unneeded keeps the dynamic symbols).
cp "$library" "$work/python/src/glovekit/$soname"
strip --strip-unneeded "$work/python/src/glovekit/$soname"
"$python" -m pip wheel --no-index --no-build-isolation --no-deps --no-cache-dir \
  --disable-pip-version-check -q -w "$work/dist" "$work/python" >&2
wheel=$(ls "$work"/dist/glovekit-*.whl)
case "$wheel" in
  *-py3-none-linux_*.whl) ;;
  *) echo "package-wheel: $wheel is not tagged py3-none-linux_*" >&2; exit 1 ;;
esac
cp "$wheel" "$out/"
echo "$out/${wheel##*/}"
