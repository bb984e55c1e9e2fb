#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# Cross-builds GloveKit for 64-bit Windows with Debian's mingw-w64 (-posix) compilers into
# build/win (issue 7 item 7): glovekit.dll with the C API, the serial:// COM port backend, the
# glovekit CLI (glovekit.exe) and the C API test programs. hid:// is not in this build (hidapi
# is not packaged for mingw-w64). Warnings are errors here too.
# Usage: scripts/build-windows.sh [extra targets...]
#        GK_WIN_BUILD_DIR=dir   another build directory (default build/win)
# scripts/test-windows.sh runs the tests under wine.
set -euo pipefail
cd "$(dirname "$0")/.."
build_dir="${GK_WIN_BUILD_DIR:-build/win}"
jobs="${GK_JOBS:-$(nproc)}"

for tool in x86_64-w64-mingw32-g++-posix x86_64-w64-mingw32-gcc-posix; do
  command -v "$tool" >/dev/null || {
    echo "build-windows: $tool is missing (bash scripts/setup.sh installs it)" >&2
    exit 1
  }
done

# Only what item 7 needs, and the test programs that run under wine: the whole tree (evals,
# benchmarks, every unit test) would double the build for nothing Windows-specific.
targets=(glovekit glovekit_cli gk_api_tests gk_serial_win32_tests "$@")

if [ ! -f "$build_dir/build.ninja" ]; then
  # Release: the DLL as it would ship. No -g: debug info makes the static mingw links slow and
  # the objects large, and no Windows debugger runs here. -O2 rather than CMake's -O3, as Debian
  # builds its packages, for a shorter build of the Eigen-heavy stages.
  cmake -S . -B "$build_dir" -G Ninja \
    -DCMAKE_TOOLCHAIN_FILE=cmake/toolchains/mingw-w64-x86_64.cmake \
    -DCMAKE_BUILD_TYPE=Release -DCMAKE_C_FLAGS_RELEASE="-O2 -DNDEBUG" \
    -DCMAKE_CXX_FLAGS_RELEASE="-O2 -DNDEBUG" -DGK_WERROR=ON -DGK_BUILD_TESTS=ON -DGK_BUILD_BENCH=OFF \
    -DGK_BUILD_SAMPLES=ON >/dev/null
fi
cmake --build "$build_dir" -j "$jobs" --target "${targets[@]}"

# The DLL's exports are the C API and nothing else; its imports are Windows system DLLs only
# (libgcc, libstdc++ and winpthreads are linked in statically).
dll="$build_dir/sdk/src/capi/glovekit.dll"
objdump=x86_64-w64-mingw32-objdump
exports=$("$objdump" -p "$dll" | awk '/\[Ordinal\/Name Pointer\] Table/{t=1; next} t && NF==0{t=0} t{print $NF}')
bad=$(printf '%s\n' "$exports" | grep -v '^gk_' || true)
if [ -n "$bad" ]; then
  echo "build-windows: glovekit.dll exports more than the C API:" >&2
  printf '%s\n' "$bad" >&2
  exit 1
fi
imports=$("$objdump" -p "$dll" | awk '/DLL Name:/{print $3}' | sort -u)
for i in $imports; do
  case "$(printf '%s' "$i" | tr 'A-Z' 'a-z')" in
    kernel32.dll | msvcrt.dll | advapi32.dll | ws2_32.dll | api-ms-win-*) ;;
    *) echo "build-windows: glovekit.dll imports $i (expected Windows system DLLs only)" >&2; exit 1 ;;
  esac
done
echo "build-windows: $dll exports $(printf '%s\n' "$exports" | grep -c '^gk_') gk_* functions;" \
  "imports: $(echo $imports)"
