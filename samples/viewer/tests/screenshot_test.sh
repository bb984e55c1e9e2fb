#!/bin/bash
# SPDX-License-Identifier: Apache-2.0
# screenshot_test.sh VIEWER CHECKER OUT_DIR URI [--record | --same-pose OTHER.json |
#                    --viewer-arg ARG | --live]...
# Renders the viewer under Xvfb with Mesa's software rasteriser (llvmpipe), then checks the PNG
# against the sidecar's pose with gk_viewer_check: not blank, the skeleton where the pose says.
# With --record the stream is also recorded to OUT_DIR/take.gkrec (for the replay test); with
# --same-pose the poses must equal those of another run's sidecar (the replay of that recording);
# --viewer-arg passes ARG on to gk_viewer; --live captures while the stream goes on (no
# --wait-for-end: for an endless stream). A failed run's files are copied to OUT_DIR.failed.
set -u
viewer=$1
checker=$2
out=$3
uri=$4
shift 4
record=()
same=()
extra=()
wait_for_end=(--wait-for-end)
while [ $# -gt 0 ]; do
  case "$1" in
    --record) record=(--record "$out/take.gkrec"); shift ;;
    --same-pose) same=(--same-pose "$2"); shift 2 ;;
    --viewer-arg) extra+=("$2"); shift 2 ;;
    --live) wait_for_end=(); shift ;;
    *) echo "screenshot_test.sh: unknown argument $1"; exit 2 ;;
  esac
done
rm -rf "$out"
mkdir -p "$out/config"
# A failed run's files are copied to OUT_DIR.failed: the next run (a re-run of a flaky failure)
# removes OUT_DIR, and its shifted.txt (expected failures) is no record of what failed.
fail() {
  echo "FAIL: $1"
  rm -rf "$out.failed"
  cp -r "$out" "$out.failed" && echo "the failed run's files: $out.failed"
  exit 1
}
# An empty configuration directory: the simulated gloves load no calibration of the user's.
export GLOVEKIT_CONFIG_DIR="$out/config"
export LIBGL_ALWAYS_SOFTWARE=1
# The screen is larger than the window: pixels of a window outside the screen are undefined.
xvfb-run -a -s "-screen 0 1600x900x24" \
  "$viewer" "$uri" --screenshot "$out/viewer.png" --sidecar "$out/viewer.json" --frames 5 "${wait_for_end[@]}" \
  --no-grid --size 1280x720 "${record[@]}" "${extra[@]}"
rc=$?
if [ "$rc" -ne 0 ]; then
  fail "gk_viewer exited with status $rc"
fi
"$checker" "$out/viewer.png" "$out/viewer.json" "${same[@]}" ||
  fail "the screenshot does not show the sidecar's pose (the checker's reasons above)"
# The same picture with the pose moved 6 cm up must be refused: the check looks at the pixels.
echo "# gk_viewer_check --shift-pose 0,0.06,0: the FAIL lines below are expected, the test" \
  "requires the picture to be refused for the moved pose" >"$out/shifted.txt"
"$checker" "$out/viewer.png" "$out/viewer.json" --shift-pose 0,0.06,0 >>"$out/shifted.txt"
rc=$?
if [ "$rc" -ne 1 ] || ! grep -q "but the pixel there is background" "$out/shifted.txt"; then
  cat "$out/shifted.txt"
  fail "the checker accepted the picture for a pose moved by 6 cm (status $rc)"
fi
echo "ok: the checker refuses the picture for a pose moved by 6 cm"
