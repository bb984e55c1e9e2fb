#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# Boots the QEMU image (qemu-system-arm -M netduinoplus2) with USART1 on a pseudo-terminal.
# The first line printed is the pty path. QEMU starts halted (-S): bytes sent before a reader
# opens the pty would be lost (DESIGN.md "Testing without hardware"), so the guest runs only
# once QEMU sees the pty open: this script holds it open itself, then resumes the guest
# through the monitor (about 1.3 s after the path is printed; see below).
# Usage: firmware/qemu/run.sh [image.elf]    (default firmware/build/qemu/glovekit-fw.elf)
# Stops when QEMU exits; kill the script (SIGTERM/SIGINT) to stop QEMU.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
image="${1:-$here/../build/qemu/glovekit-fw.elf}"
[ -f "$image" ] || { echo "run.sh: no image $image (run firmware/build.sh qemu)" >&2; exit 2; }
tmp="$(mktemp -d)"
mon="$tmp/monitor.sock"
log="$tmp/qemu.log"
qemu_pid=""
cleanup() {
  if [ -n "$qemu_pid" ] && kill -0 "$qemu_pid" 2>/dev/null; then
    kill "$qemu_pid" 2>/dev/null || true
    wait "$qemu_pid" 2>/dev/null || true
  fi
  rm -rf "$tmp"
}
trap cleanup EXIT
trap 'exit 143' TERM INT

qemu-system-arm -M netduinoplus2 -nographic -S \
  -monitor "unix:$mon,server=on,wait=off" -serial pty \
  -kernel "$image" >"$log" 2>&1 &
qemu_pid=$!

pty=""
for _ in $(seq 100); do
  pty="$(sed -n 's/.*char device redirected to \(\/dev\/pts\/[0-9]*\).*/\1/p' "$log" | head -n1)"
  [ -n "$pty" ] && [ -S "$mon" ] && break
  kill -0 "$qemu_pid" 2>/dev/null || { cat "$log" >&2; exit 1; }
  sleep 0.05
done
[ -n "$pty" ] || { echo "run.sh: QEMU gave no pty" >&2; cat "$log" >&2; exit 1; }
echo "$pty"

# QEMU 7.2 drops what the guest sends while no process has the pty open, and it notices an
# opener only on a 1 s poll timer. So this script holds the pty open itself (the bytes then wait
# in the pty's buffer until the real reader comes), lets QEMU's timer see it, then resumes the
# guest: the hello is never lost, whenever the reader opens. The pty is raw (QEMU sets it so).
exec 3<>"$pty"
sleep "${GK_FW_QEMU_SETTLE_S:-1.3}"
[ -n "${GK_FW_QEMU_DEBUG:-}" ] && echo "run.sh: cont at $(date +%s.%N)" >&2
# The monitor takes a command only once it has greeted the connection; then wait for its
# prompt after "cont", or QEMU may drop a connection that closed too early.
python3 - "$mon" <<'PY'
import socket, sys
s = socket.socket(socket.AF_UNIX)
s.settimeout(10)
s.connect(sys.argv[1])
def until_prompt():
    got = b""
    while not got.endswith(b"(qemu) "):
        chunk = s.recv(4096)
        if not chunk:
            sys.exit("run.sh: QEMU monitor closed")
        got += chunk
until_prompt()
s.sendall(b"cont\n")
until_prompt()
s.close()
PY
wait "$qemu_pid"
