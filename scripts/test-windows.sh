#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# Builds the Windows programs (scripts/build-windows.sh), packs the Unity package with its DLL,
# and runs the programs under wine, headless:
#   1. the Unity package with both native libraries (no wine needed, so it comes first):
#      glovekit.dll of this build and libglovekit.so of the dev build (scripts/test.sh builds it
#      before), packed by bindings/unity/pack.py and checked by its Tests~/check_package.py with
#      --require-windows; the tarball is left at build/unity/com.glovekit.unity-VERSION.tgz
#      (GK_UNITY_OUT=dir puts it elsewhere) and its path printed; glovekit.exe then runs 1 s of
#      sim:// under wine on the packed (stripped) DLL;
#   2. the C API tests (gk_api_tests.exe);
#   3. the COM port backend (gk_serial_win32_tests.exe) on a COM port that wine maps to a Linux
#      pty, whose master tests/transport/win32_pty_peer.py holds (echo, then hang-up);
#   4. glovekit.exe end to end: `glovekit sim --wire` writes a simulated glove's wire bytes, the
#      peer plays them into a pty mapped to another COM port at 115200 baud's pace, and
#      `glovekit stream serial://COMn` decodes them through the library.
# The wine prefix lives in build/win/wineprefix and is made once (wineboot -i). Console programs
# need no X display. Exits non-zero on the first failure.
set -euo pipefail
cd "$(dirname "$0")/.."
build_dir="${GK_WIN_BUILD_DIR:-build/win}"

step() { printf '\n==== windows: %s (%s)\n' "$1" "$(date +%H:%M:%S)"; }

step "cross build (mingw-w64)"
bash scripts/build-windows.sh

step "Unity package: the Linux .so and this build's glovekit.dll"
# The dev build gives the Linux library and the C API's description (gk_abi.py's output, what
# every binding is checked against); the version and home page come from CMake's configure of
# this build, the same CMakeLists.txt.
unity_out="${GK_UNITY_OUT:-build/unity}"
linux_lib="${GK_UNITY_LINUX_LIB:-build/dev/sdk/src/capi/libglovekit.so}"
abi_json="${GK_UNITY_ABI_JSON:-build/dev/bindings/glovekit-abi.json}"
for f in "$linux_lib" "$abi_json"; do
  [ -f "$f" ] || {
    echo "test-windows: $f is missing: build the dev preset first" \
      "(cmake --preset dev && cmake --build build/dev --target glovekit gk_abi_json)" >&2
    exit 1
  }
done
command -v mcs >/dev/null || { echo "test-windows: mcs is missing (mono-mcs; scripts/setup.sh)" >&2; exit 1; }
cache_value() { sed -n "s/^$1:[A-Z]*=//p" "$build_dir/CMakeCache.txt"; }
sdk_version=$(cache_value CMAKE_PROJECT_VERSION)
homepage=$(cache_value CMAKE_PROJECT_HOMEPAGE_URL)
python3 bindings/unity/Tests~/check_package.py --out "$unity_out" --linux-lib "$linux_lib" \
  --abi-json "$abi_json" --mcs "$(command -v mcs)" --windows-dll "$build_dir/sdk/src/capi/glovekit.dll" \
  --require-windows --sdk-version "$sdk_version" --homepage "$homepage"
tarball="$unity_out/com.glovekit.unity-$sdk_version.tgz"
[ -f "$tarball" ] || { echo "test-windows: no $tarball after packing" >&2; exit 1; }
echo "test-windows: Unity package (Linux .so + Windows .dll): $tarball ($(du -h "$tarball" | cut -f1))"

command -v wine >/dev/null || { echo "test-windows: wine is missing (scripts/setup.sh)" >&2; exit 1; }
export WINEPREFIX="$PWD/$build_dir/wineprefix"
export WINEDEBUG=-all
unset DISPLAY WAYLAND_DISPLAY
if [ ! -f "$WINEPREFIX/system.reg" ]; then
  step "wine prefix (once)"
  wineboot -i >/dev/null 2>&1
  wineserver -w
fi

# Paths the Windows programs see: / is drive Z: in every wine prefix.
winpath() { printf 'Z:%s' "$(realpath "$1" | tr / '\\')"; }
config_dir="$build_dir/test-config"
mkdir -p "$config_dir"
export GLOVEKIT_CONFIG_DIR; GLOVEKIT_CONFIG_DIR="$(winpath "$config_dir")"
# glovekit.dll is found through WINEPATH, as through PATH on Windows.
export WINEPATH; WINEPATH="$(winpath "$build_dir/sdk/src/capi")"

peers=()
cleanup() {
  for p in "${peers[@]}"; do kill "$p" 2>/dev/null || true; done
  wineserver -k 2>/dev/null || true
}
trap cleanup EXIT

step "Unity package: its stripped glovekit.dll runs under wine"
# The DLL that pack.py stripped, not the build's: the only glovekit.dll on the search path.
packed_dll_dir="$unity_out/com.glovekit.unity/Runtime/Plugins/Windows/x86_64"
packed_wire="$build_dir/unity-sim-wire.bin"
rm -f "$packed_wire"
WINEPATH="$(winpath "$packed_dll_dir")" wine "$build_dir/samples/cli/glovekit.exe" sim --duration 1 \
  --rate 100 --side right --wire "$(winpath "$(dirname "$packed_wire")")\\$(basename "$packed_wire")" >/dev/null
[ -s "$packed_wire" ] || { echo "test-windows: the packed glovekit.dll wrote no sim:// bytes" >&2; exit 1; }
echo "test-windows: glovekit.exe on the packed DLL: $(stat -c %s "$packed_wire") bytes of 1 s of sim://"

# start_peer COMn MODE ARGS...: the pty peer in the background; waits until the port is mapped.
start_peer() {
  local com=$1 out="$build_dir/peer-$1.out"
  shift
  python3 tests/transport/win32_pty_peer.py "$WINEPREFIX" "$com" "$@" >"$out" &
  peers+=("$!")
  for _ in $(seq 50); do
    [ -s "$out" ] && return 0
    sleep 0.1
  done
  echo "test-windows: the pty peer for $com did not start" >&2
  exit 1
}

step "C API tests under wine"
wine "$build_dir/tests/api/gk_api_tests.exe" --gtest_brief=1

step "COM port backend on a pty under wine"
start_peer com5 echo
GK_TEST_COM_PORT=COM5 wine "$build_dir/tests/transport/gk_serial_win32_tests.exe" --gtest_brief=1

step "glovekit.exe: a simulated glove's bytes through serial://COM6 at 115200 baud"
cli="$build_dir/samples/cli/glovekit.exe"
wire="$build_dir/sim-wire.bin"
wine "$cli" sim --duration 4 --rate 100 --side right --wire "$(winpath "$(dirname "$wire")")\\$(basename "$wire")" >/dev/null
# 11520 bytes/s: what 115200 baud 8N1 carries.
start_peer com6 wire "$wire" 11520
stats="$build_dir/stream-stats.json"
wine "$cli" stream "serial://COM6?baud=115200" --frames 200 --no-table \
  --stats-json "$(winpath "$(dirname "$stats")")\\$(basename "$stats")"
python3 - "$stats" <<'PY'
import json, sys
s = json.load(open(sys.argv[1]))
print("test-windows: glovekit stream over serial://COM6:", json.dumps(s, sort_keys=True)[:400])
PY

step "windows: all passed"
