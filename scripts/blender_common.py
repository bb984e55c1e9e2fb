# SPDX-License-Identifier: Apache-2.0
"""What the Blender import checks share (scripts/check-bvh-blender.sh, check-gltf-blender.sh).

Runs inside Blender's own Python (`import bpy`), imported by the check that blender_run() of
scripts/blender_common.sh hands to `blender --python-expr`: the pose CSV read per side, the bone
count and the comparison of every bone head with the CSV, and the closing RESULT line that the
shell side reads. Lengths are metres; positions are in the body frame of docs/formats.md until
the caller's `to_blender` maps them into Blender's Z-up world.
"""

import math
import sys

# The joints printed for the frames the caller shows (the rest only count towards the largest
# error), so that a log line locates a mismatch without 57 lines a frame.
SHOWN_JOINTS = ("shoulder", "wrist", "index_tip", "thumb_tip")


def check_args():
    """The check's own arguments: those after `--`, less the scripts folder blender_run() puts
    first (it is on sys.path already, which is how this module was found)."""
    return sys.argv[sys.argv.index("--") + 2:]


def read_pose_csv(path):
    """Pose CSV (docs/formats.md): ({side: [frame, ...]}, sorted sides, frames of the first side),
    each frame {bone name "<side>_<joint>": body-frame position (x, y, z) in metres}. Frame k of
    the file is the k-th frame of every side (the two gloves' clocks differ by microseconds)."""
    per_side = {}
    with open(path) as f:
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
    return per_side, sides, len(per_side[sides[0]])


def bone_count_ok(bones, sides):
    """One bone for the body and 28 for each side of the CSV; prints a MISMATCH otherwise."""
    expect_bones = 1 + 28 * len(sides)
    if bones != expect_bones:
        print(f"MISMATCH: {bones} bones, expected {expect_bones} (body + 28 per side)")
        return False
    return True


def compare_bone_heads(scene, armature, per_side, sides, first, checked, to_blender, shown):
    """Sets the scene to Blender frame FIRST + k for each k in CHECKED and compares the head of
    every bone with frame k of the CSV mapped by TO_BLENDER((x, y, z)); prints the SHOWN_JOINTS
    at the frames k in SHOWN. Returns (ok, largest error in metres, where, bone heads compared);
    ok is false when a bone of the CSV is missing."""
    ok, worst, where, compared = True, 0.0, "", 0
    for k in checked:
        scene.frame_set(first + k)
        for name, position in (item for s in sides for item in per_side[s][k].items()):
            pb = armature.pose.bones.get(name)
            if pb is None:
                print(f"MISMATCH: no bone {name}")
                ok = False
                continue
            head = armature.matrix_world @ pb.head
            expect = to_blender(position)
            err = math.dist(head, expect)
            compared += 1
            if err > worst:
                worst, where = err, f"{name} at frame {first + k}"
            if name.split("_", 1)[1] in SHOWN_JOINTS and k in shown:
                print(f"frame {first + k} {name:<22} blender ({head.x:+.5f}, {head.y:+.5f}, "
                      f"{head.z:+.5f}) csv ({expect[0]:+.5f}, {expect[1]:+.5f}, {expect[2]:+.5f}) "
                      f"error {err * 1e3:.4f} mm")
    return ok, worst, where, compared


def worst_ok(worst, where, tolerance_m):
    """Prints the largest bone head error; False (with a MISMATCH line) above the tolerance."""
    print(f"largest bone head error {worst * 1e3:.4f} mm ({where}), tolerance "
          f"{tolerance_m * 1e3:g} mm")
    if worst > tolerance_m:
        print("MISMATCH: bone heads differ from the pose CSV")
        return False
    return True


def result(ok):
    """The line blender_run() looks for: "RESULT: ok" or "RESULT: mismatch"."""
    print("RESULT: " + ("ok" if ok else "mismatch"))
