#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# Builds the firmware for one target into firmware/build/TARGET/.
# Usage: firmware/build.sh board|qemu|host [extra cmake --build args]
#   board  STM32F405 image: build/board/glovekit-fw.elf and .bin
#   qemu   netduinoplus2 image (build/qemu/glovekit-fw.elf, .bin) and the semihosting test image
#   host   application logic, fakes and googletest unit tests (build/host/gk_fw_host_tests)
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
target="${1:-}"
shift || true
case "$target" in
  board|qemu) toolchain=(-DCMAKE_TOOLCHAIN_FILE="$here/cmake/arm-none-eabi.cmake") ;;
  host) toolchain=() ;;
  *) echo "usage: $0 board|qemu|host" >&2; exit 2 ;;
esac
build="$here/build/$target"
gen=()
if command -v ninja >/dev/null; then gen=(-G Ninja); fi
if [ ! -f "$build/CMakeCache.txt" ]; then
  cmake -S "$here" -B "$build" "${gen[@]}" "${toolchain[@]}" -DGK_FW_TARGET="$target" >/dev/null
fi
cmake --build "$build" -j 2 "$@"
