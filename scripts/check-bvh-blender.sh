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
# GK_BVH_TOLERANCE_M (default 0.0001, i.e. 0.1 mm). What the glTF check shares with this one is
# in scripts/blender_common.sh and scripts/blender_common.py.
set -euo pipefail
# shellcheck source=scripts/blender_common.sh
source "$(dirname "$0")/blender_common.sh"

if [[ $# -lt 2 || $# -gt 3 ]]; then
  echo "usage: $0 BVH POSE_CSV [UNITS_PER_M]" >&2
  exit 2
fi
bvh=$1
csv=$2
units_per_m=${3:-1}
blender_require "$bvh" "$csv"

# The check runs inside Blender's Python; it prints "RESULT: ok" or "RESULT: mismatch".
read -r -d '' check_py << 'EOF' || true
import bpy

import blender_common as bc

bvh, csv, units_per_m, tolerance_m = bc.check_args()
units_per_m, tolerance_m = float(units_per_m), float(tolerance_m)

# BVH frame k is the k-th frame of every side of the pose CSV.
per_side, sides, count = bc.read_pose_csv(csv)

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

ok = bc.bone_count_ok(bones, sides)
if (first, last) != (1, count) or any(len(per_side[s]) != count for s in sides):
    print(f"MISMATCH: frames {first}..{last}, expected 1..{count}")
    ok = False

# BVH's Y-up, -Z-forward body frame becomes Blender's Z-up, -Y-forward: (x, y, z) -> (x, -z, y).
# The first, middle and last frames are compared, and shown.
checked = sorted({0, count // 2, count - 1})
heads_ok, worst, where, _ = bc.compare_bone_heads(
    scene, armature, per_side, sides, first, checked, lambda p: (p[0], -p[2], p[1]), checked)
ok = bc.worst_ok(worst, where, tolerance_m) and heads_ok and ok
bc.result(ok)
EOF

blender_run "$check_py" "$bvh" "$csv" "$bvh" "$csv" "$units_per_m" "${GK_BVH_TOLERANCE_M:-0.0001}"
