#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# Imports a .glb written by `glovekit export --format gltf` with Blender's own glTF importer
# (io_scene_gltf2) and compares it with the pose CSV it was made from: one armature with every
# joint as a bone, the skinned mesh bound to it, the action's frame range, and the head of every
# bone at every frame (docs/formats.md "glTF").
#
# Usage: scripts/check-gltf-blender.sh GLB POSE_CSV [EVERY]
#   EVERY: compare every EVERY-th frame (default 1: all of them; the first and last always).
# Frame k of the .glb is compared with the k-th frame of each side of POSE_CSV. If export
# resampled (it says so), compare with the pose CSV on the same grid:
#   glovekit export POSE.csv --format csv --rate HZ --out GRID.csv   (HZ: the .glb's rate)
# Exit status: 0 the import matches, 1 mismatch or import failure, 2 usage, 77 blender not
# installed (ctest's SKIP_RETURN_CODE). Environment: BLENDER (default `blender`),
# GK_GLTF_TOLERANCE_M (default 0.0001, i.e. 0.1 mm). What the BVH check shares with this one is
# in scripts/blender_common.sh and scripts/blender_common.py.
set -euo pipefail
# shellcheck source=scripts/blender_common.sh
source "$(dirname "$0")/blender_common.sh"

if [[ $# -lt 2 || $# -gt 3 ]]; then
  echo "usage: $0 GLB POSE_CSV [EVERY]" >&2
  exit 2
fi
glb=$1
csv=$2
every=${3:-1}
if ! [[ $every =~ ^[1-9][0-9]*$ ]]; then
  echo "$0: EVERY must be a positive whole number" >&2
  exit 2
fi
blender_require "$glb" "$csv"

# The check runs inside Blender's Python; it prints "RESULT: ok" or "RESULT: mismatch".
read -r -d '' check_py << 'EOF_PY' || true
import json
import struct
import sys
import time

import bpy

import blender_common as bc

glb, csv, every, tolerance_m = bc.check_args()
every, tolerance_m = int(every), float(tolerance_m)

# Frame k of the .glb is the k-th frame of every side of the pose CSV.
per_side, sides, count = bc.read_pose_csv(csv)

# The frame rate the file's keys are spaced at: the importer places a key at time t on frame
# t * scene fps, so the scene must run at the file's rate for one Blender frame per pose frame.
with open(glb, "rb") as f:
    magic, version, length, json_length, json_type = struct.unpack("<4sIIII", f.read(20))
    doc = json.loads(f.read(json_length))
rate_hz = doc["asset"]["extras"]["rate_hz"]
# An empty scene (the factory start-up has a cube, a camera and a light).
bpy.ops.wm.read_factory_settings(use_empty=True)
scene = bpy.context.scene
scene.render.fps = int(round(rate_hz))
scene.render.fps_base = 1.0

# Debian 12's blender 3.4 runs its stock importer with Debian's numpy 1.24, which no longer has
# np.bool: the default "Shading: Use Normal Data" fails on every mesh ("module 'numpy' has no
# attribute 'bool'"). The file's mesh has no normals (flat faces), so "Flat" is its shading anyway.
started = time.monotonic()
bpy.ops.import_scene.gltf(filepath=glb, import_shading="FLAT")
print(f"import took {time.monotonic() - started:.1f} s")
armatures = [o for o in scene.objects if o.type == "ARMATURE"]
meshes = [o for o in scene.objects if o.type == "MESH"]
ok = True
if len(armatures) != 1:
    print(f"MISMATCH: {len(armatures)} armatures, expected 1")
    bc.result(False)
    sys.exit(0)
armature = armatures[0]
action = armature.animation_data.action if armature.animation_data else None
first, last = (int(round(v)) for v in action.frame_range) if action else (0, -1)
bones = len(armature.data.bones)
print(f"armature {armature.name}: {bones} bones, frames {first}..{last}, scene {rate_hz:g} fps, "
      f"{len(meshes)} mesh(es)")

ok = bc.bone_count_ok(bones, sides) and ok
if (first, last) != (0, count - 1) or any(len(per_side[s]) != count for s in sides):
    print(f"MISMATCH: frames {first}..{last}, expected 0..{count - 1}")
    ok = False
# The skinned mesh: bound to this armature by an Armature modifier, one vertex group per bone it
# uses.
for m in meshes:
    mods = [d for d in m.modifiers if d.type == "ARMATURE" and d.object == armature]
    unknown = [g.name for g in m.vertex_groups if g.name not in armature.data.bones]
    if not mods or unknown:
        print(f"MISMATCH: mesh {m.name} not skinned to {armature.name} ({unknown})")
        ok = False
if not meshes:
    print("MISMATCH: no skinned mesh")
    ok = False

# Body frame (x, y, z) is glTF (-x, y, -z) (the body node's half turn), which the importer turns
# into Blender's Z-up: glTF (x, y, z) -> (x, -z, y), so body (x, y, z) -> Blender (-x, z, y).
checked = sorted(set(range(0, count, every)) | {count - 1})
heads_ok, worst, where, compared = bc.compare_bone_heads(
    scene, armature, per_side, sides, first, checked, lambda p: (-p[0], p[2], p[1]), {0, count - 1})
print(f"compared {compared} bone heads in {len(checked)} frames")
ok = bc.worst_ok(worst, where, tolerance_m) and heads_ok and ok
print(f"check took {time.monotonic() - started:.1f} s")
bc.result(ok)
EOF_PY

blender_run "$check_py" "$glb" "$csv" "$glb" "$csv" "$every" "${GK_GLTF_TOLERANCE_M:-0.0001}"
