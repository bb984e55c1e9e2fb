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
# GK_GLTF_TOLERANCE_M (default 0.0001, i.e. 0.1 mm).
set -euo pipefail

if [[ $# -lt 2 || $# -gt 3 ]]; then
  echo "usage: $0 GLB POSE_CSV [EVERY]" >&2
  exit 2
fi
glb=$1
csv=$2
every=${3:-1}
blender=${BLENDER:-blender}
for f in "$glb" "$csv"; do
  if [[ ! -r $f ]]; then
    echo "$0: cannot read $f" >&2
    exit 2
  fi
done
if ! [[ $every =~ ^[1-9][0-9]*$ ]]; then
  echo "$0: EVERY must be a positive whole number" >&2
  exit 2
fi
if ! command -v "$blender" > /dev/null; then
  echo "$0: $blender not found (Debian: apt-get install blender); skipped" >&2
  exit 77
fi

# The check runs inside Blender's Python; it prints "RESULT: ok" or "RESULT: mismatch".
read -r -d '' check_py << 'EOF_PY' || true
import json
import math
import struct
import sys
import time

import bpy

glb, csv, every, tolerance_m = sys.argv[sys.argv.index("--") + 1:]
every, tolerance_m = int(every), float(tolerance_m)

# Pose CSV: per side, the frames in order, each {bone name: body-frame position}. Frame k of the
# file is the k-th frame of every side (the two gloves' clocks differ by microseconds).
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
    sys.exit(0 if print("RESULT: mismatch") else 0)
armature = armatures[0]
action = armature.animation_data.action if armature.animation_data else None
first, last = (int(round(v)) for v in action.frame_range) if action else (0, -1)
bones = len(armature.data.bones)
print(f"armature {armature.name}: {bones} bones, frames {first}..{last}, scene {rate_hz:g} fps, "
      f"{len(meshes)} mesh(es)")

expect_bones = 1 + 28 * len(sides)
if bones != expect_bones:
    print(f"MISMATCH: {bones} bones, expected {expect_bones} (body + 28 per side)")
    ok = False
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
shown = ["shoulder", "wrist", "index_tip", "thumb_tip"]
worst, where, compared, compared_frames = 0.0, "", 0, 0
checked = sorted(set(range(0, count, every)) | {count - 1})
for k in checked:
    scene.frame_set(first + k)
    compared_frames += 1
    for name, (x, y, z) in (item for s in sides for item in per_side[s][k].items()):
        pb = armature.pose.bones.get(name)
        if pb is None:
            print(f"MISMATCH: no bone {name}")
            ok = False
            continue
        head = armature.matrix_world @ pb.head
        expect = (-x, z, y)
        err = math.dist(head, expect)
        compared += 1
        if err > worst:
            worst, where = err, f"{name} at frame {first + k}"
        if name.split("_", 1)[1] in shown and k in (0, count - 1):
            print(f"frame {first + k} {name:<22} blender ({head.x:+.5f}, {head.y:+.5f}, "
                  f"{head.z:+.5f}) csv ({expect[0]:+.5f}, {expect[1]:+.5f}, {expect[2]:+.5f}) "
                  f"error {err * 1e3:.4f} mm")
print(f"compared {compared} bone heads in {compared_frames} frames")
print(f"largest bone head error {worst * 1e3:.4f} mm ({where}), tolerance "
      f"{tolerance_m * 1e3:g} mm")
if worst > tolerance_m:
    print("MISMATCH: bone heads differ from the pose CSV")
    ok = False
print(f"check took {time.monotonic() - started:.1f} s")
print("RESULT: " + ("ok" if ok else "mismatch"))
EOF_PY

# Blender's embedded Python finds its prefix through the first `python3` on PATH: under a pyenv
# (or venv) python that is another interpreter, whose site-packages lack the numpy that the glTF
# importer imports. Blender's own directory first keeps Debian's /usr/bin/python3 (and numpy).
blender_dir=$(dirname "$(command -v "$blender")")
out=$(PATH="$blender_dir:$PATH" "$blender" --background --factory-startup --python-exit-code 1 \
  --python-expr "$check_py" -- "$glb" "$csv" "$every" "${GK_GLTF_TOLERANCE_M:-0.0001}" 2>&1) || {
  echo "$out"
  echo "$0: blender failed" >&2
  exit 1
}
# Blender's own start-up chatter is dropped; the check's lines are kept.
echo "$out" |
  grep -E '^(armature|import took|check took|compared|frame |largest|MISMATCH|RESULT)' || true
# A failure shows Python's traceback.
echo "$out" | grep -E '^(Traceback|  File|[A-Za-z]*Error)' | head -40 || true
if ! grep -q '^RESULT: ok$' <<< "$out"; then
  echo "$0: $glb does not match $csv in Blender" >&2
  exit 1
fi
