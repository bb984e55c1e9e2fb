#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# The firmware's tests: the three builds, host unit tests, on-target tests in QEMU (semihosting exit status) and
# the end-to-end run over the QEMU image's USART pty. Called by scripts/test.sh.
# Usage: firmware/test.sh
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
cd "$here"
step() { printf -- '-- firmware: %s (%s)\n' "$1" "$(date +%H:%M:%S)"; }

step "build host, qemu and board"
./build.sh host >/dev/null
./build.sh qemu >/dev/null
# The board image has no test that runs it (no CCM in QEMU 7.2, no hardware here), but it must
# keep building and fitting: its size is printed for the record.
./build.sh board >/dev/null
arm-none-eabi-size build/board/glovekit-fw.elf

step "host unit tests"
# One process for all tests (ctest --test-dir build/host runs them one by one, 30x slower
# under ASan start-up costs).
build/host/gk_fw_host_tests --gtest_brief=1

step "on-target tests in QEMU (semihosting)"
timeout 60 qemu-system-arm -M netduinoplus2 -nographic -monitor none -serial null \
  -semihosting-config enable=on,target=native -kernel build/qemu/glovekit-fw-tests.elf

step "end to end: QEMU image on a pty, decoded by the SDK protocol"
out="$(mktemp)"
qemu/run.sh >"$out" 2>&1 &
run_pid=$!
stop_qemu() { kill "$run_pid" 2>/dev/null || true; wait "$run_pid" 2>/dev/null || true; rm -f "$out"; }
trap stop_qemu EXIT
pty=""
for _ in $(seq 300); do
  pty="$(head -n1 "$out")"
  [ -n "$pty" ] && break
  kill -0 "$run_pid" 2>/dev/null || { cat "$out" >&2; exit 1; }
  sleep 0.05
done
[ -n "$pty" ] || { echo "firmware/test.sh: run.sh printed no pty" >&2; exit 1; }
build/host/gk_fw_pty_check "$pty" 50
step "passed"
