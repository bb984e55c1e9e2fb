#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# Imports a BVH written by `glovekit export --format bvh` into Blender and compares it with the
# pose CSV it was made from: bone count, frame range, and the head of every bone at the first,
# middle and last frame (docs/formats.md "BVH").
#
# Usage: scripts/check-bvh-blender.sh BVH POSE_CSV [UNITS_PER_M]
#   UNITS_PER_M: 1 for a metre BVH (the default, `--units m`), 100 for `--units cm`; the import
#   scales by its inverse so that Blender shows metres either way.
# BVH frame k is compared with the k-th frame of each side of POSE_CSV. If export resampled (it
# says so), compare with the pose CSV on the same grid:
#   glovekit export POSE.csv --format csv --rate HZ --out GRID.csv   (HZ: the BVH's rate)
# Exit status: 0 the import matches, 1 mismatch or import failure, 2 usage, 77 blender not
# installed (ctest's SKIP_RETURN_CODE). Environment: BLENDER (default `blender`),
# GK_BVH_TOLERANCE_M (default 0.0001, i.e. 0.1 mm).
set -euo pipefail

if [[ $# -lt 2 || $# -gt 3 ]]; then
  echo "usage: $0 BVH POSE_CSV [UNITS_PER_M]" >&2
  exit 2
fi
bvh=$1
csv=$2
units_per_m=${3:-1}
blender=${BLENDER:-blender}
for f in "$bvh" "$csv"; do
  if [[ ! -r $f ]]; then
    echo "$0: cannot read $f" >&2
    exit 2
  fi
done
if ! command -v "$blender" > /dev/null; then
  echo "$0: $blender not found (Debian: apt-get install blender); skipped" >&2
  exit 77
fi

# The check runs inside Blender's Python; it prints "RESULT: ok" or "RESULT: mismatch".
read -r -d '' check_py << 'EOF' || true
import math
import sys

import bpy

bvh, csv, units_per_m, tolerance_m = sys.argv[sys.argv.index("--") + 1:]
units_per_m, tolerance_m = float(units_per_m), float(tolerance_m)

# Pose CSV: per side, the frames in order, each {bone name: body-frame position}. BVH frame k is
# the k-th frame of every side (the two gloves' clocks differ by microseconds).
per_side = {}
with open(csv) as f:
    f.readline()
    last_key = None
    for line in f:
        t, side, joint, x, y, z = line.strip().split(",")[:6]
        frames = per_side.setdefault(side, [])
        if (t, side) != last_key:
            frames.append({})
            last_key = (t, side)
        frames[-1][f"{side}_{joint}"] = (float(x), float(y), float(z))
sides = sorted(per_side)
count = len(per_side[sides[0]])

# Debian 12's blender 3.4 runs its stock BVH importer on the system Python 3.11, which no longer
# accepts the importer's open(path, 'rU'): every import fails with "invalid mode: 'rU'". Map the
# mode to 'r' (the same thing since Python 3.3) inside the importer module only.
import builtins
import io_anim_bvh.import_bvh as importer


def _open(file, mode="r", *args, **kwargs):
    return builtins.open(file, mode.replace("U", ""), *args, **kwargs)


importer.open = _open

bpy.ops.import_anim.bvh(filepath=bvh, target="ARMATURE", global_scale=1.0 / units_per_m,
                        frame_start=1, use_fps_scale=False, update_scene_fps=True,
                        update_scene_duration=True, rotate_mode="NATIVE", axis_forward="-Z",
                        axis_up="Y")
armature = next(o for o in bpy.context.scene.objects if o.type == "ARMATURE")
scene = bpy.context.scene
first, last = (int(round(v)) for v in armature.animation_data.action.frame_range)
bones = len(armature.data.bones)
fps = scene.render.fps / scene.render.fps_base
print(f"armature {armature.name}: {bones} bones, frames {first}..{last}, scene {fps:g} fps")

ok = True
expect_bones = 1 + 28 * len(sides)
if bones != expect_bones:
    print(f"MISMATCH: {bones} bones, expected {expect_bones} (body + 28 per side)")
    ok = False
if (first, last) != (1, count) or any(len(per_side[s]) != count for s in sides):
    print(f"MISMATCH: frames {first}..{last}, expected 1..{count}")
    ok = False

# BVH's Y-up, -Z-forward body frame becomes Blender's Z-up, -Y-forward: (x, y, z) -> (x, -z, y).
shown = ["shoulder", "wrist", "index_tip", "thumb_tip"]
worst, where = 0.0, ""
for k in sorted({0, count // 2, count - 1}):
    scene.frame_set(first + k)
    for name, (x, y, z) in (item for s in sides for item in per_side[s][k].items()):
        pb = armature.pose.bones.get(name)
        if pb is None:
            print(f"MISMATCH: no bone {name}")
            ok = False
            continue
        head = armature.matrix_world @ pb.head
        expect = (x, -z, y)
        err = math.dist(head, expect)
        if err > worst:
            worst, where = err, f"{name} at frame {first + k}"
        if name.split("_", 1)[1] in shown:
            print(f"frame {first + k} {name:<22} blender ({head.x:+.5f}, {head.y:+.5f}, "
                  f"{head.z:+.5f}) csv ({expect[0]:+.5f}, {expect[1]:+.5f}, {expect[2]:+.5f}) "
                  f"error {err * 1e3:.4f} mm")
print(f"largest bone head error {worst * 1e3:.4f} mm ({where}), tolerance "
      f"{tolerance_m * 1e3:g} mm")
if worst > tolerance_m:
    print("MISMATCH: bone heads differ from the pose CSV")
    ok = False
print("RESULT: " + ("ok" if ok else "mismatch"))
EOF

out=$("$blender" --background --factory-startup --python-exit-code 1 --python-expr "$check_py" \
  -- "$bvh" "$csv" "$units_per_m" "${GK_BVH_TOLERANCE_M:-0.0001}" 2>&1) || {
  echo "$out"
  echo "$0: blender failed" >&2
  exit 1
}
# Blender's own start-up chatter is dropped; the check's lines are kept.
echo "$out" | grep -E '^(armature|frame |largest|MISMATCH|RESULT|Traceback|  File|[A-Za-z]*Error)' || true
if ! grep -q '^RESULT: ok$' <<< "$out"; then
  echo "$0: $bvh does not match $csv in Blender" >&2
  exit 1
fi
