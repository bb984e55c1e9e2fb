#!/usr/bin/env python3
# SPDX-License-Identifier: Apache-2.0
"""The viewer's camera that follows a hand, and each glove's panel beside its arm.

Runs gk_viewer under Xvfb (--follow SIDE, as the bar's buttons and the F key set it) and reads
the screenshot's sidecar: the camera turns about that side's palm (its target is the palm, so
the palm is drawn in the middle of the 3D view, and the eye came to 0.6 m), and each glove's
panel is on the side of the window where that glove's shoulder is drawn. The picture itself is
looked at by hand (OUT_DIR/follow.png); gk_viewer_check needs both sides in view.

Usage: follow_test.py XVFB_RUN GK_VIEWER OUT_DIR SIDE
"""
import json
import os
import shutil
import subprocess
import sys

XVFB_RUN, VIEWER, OUT, SIDE = sys.argv[1:5]


def check(cond, what):
    if not cond:
        sys.exit("FAILED: " + what)


shutil.rmtree(OUT, ignore_errors=True)
os.makedirs(os.path.join(OUT, "config"))
env = dict(os.environ, GLOVEKIT_CONFIG_DIR=os.path.join(OUT, "config"), LIBGL_ALWAYS_SOFTWARE="1")
png = os.path.join(OUT, "follow.png")
sidecar = os.path.join(OUT, "follow.json")
# motion=calibration: the holds, then the rest pose held while the stream goes on, so the pose of
# the moment is the same whatever the load (as viewer.manual_finish).
p = subprocess.run([XVFB_RUN, "-a", "-s", "-screen 0 1600x900x24", VIEWER,
                    "sim://?seed=1&realtime=0&motion=calibration", "--follow", SIDE,
                    "--screenshot", png, "--sidecar", sidecar, "--frames", "5", "--no-grid",
                    "--size", "1280x720"], env=env, capture_output=True, text=True, timeout=120)
check(p.returncode == 0, f"gk_viewer exit {p.returncode}: {p.stdout}\n{p.stderr}")
doc = json.load(open(sidecar))
check(doc["follow"] == SIDE, "the sidecar says what is followed: " + str(doc["follow"]))
cam, view = doc["camera"], doc["viewport"]
poses = {pose["side"]: pose for pose in doc["poses"]}
check(set(poses) == {"left", "right"}, "both poses in the sidecar")


def joint(side, name):
    return next(j for j in poses[side]["joints"] if j["name"] == name)


palm = joint(SIDE, "palm")
err = max(abs(a - b) for a, b in zip(cam["target_m"], palm["position_m"]))
check(err < 1e-5, f"the camera turns about the {SIDE} palm: target {cam['target_m']}, palm "
      f"{palm['position_m']}")
check(cam["distance_m"] <= 0.6 + 1e-6, f"the eye came close: {cam['distance_m']} m")
centre = (view["x"] + view["width"] / 2.0, view["y"] + view["height"] / 2.0)
px = palm["pixel"]
check(abs(px[0] - centre[0]) < 1.5 and abs(px[1] - centre[1]) < 1.5,
      f"the {SIDE} palm is drawn in the middle of the view: {px} vs {centre}")
print(f"follow {SIDE}: palm at pixel ({px[0]:.1f}, {px[1]:.1f}), view centre "
      f"({centre[0]:.1f}, {centre[1]:.1f}), eye {cam['distance_m']:.2f} m from it")

# Each panel beside its arm: the panel whose shoulder is drawn further right is on the right.
shoulder_x = {s: joint(s, "shoulder")["pixel"][0] if any(
    j["name"] == "shoulder" for j in poses[s]["joints"]) else None for s in poses}
panels = doc["panels"]
check(panels["left"]["x"] != panels["right"]["x"], "two panels: " + str(panels))
if all(v is not None for v in shoulder_x.values()):
    left_arm_right = shoulder_x["left"] > shoulder_x["right"]
    left_panel_right = panels["left"]["x"] > panels["right"]["x"]
    check(left_arm_right == left_panel_right,
          f"panels beside their arms: shoulders drawn at x {shoulder_x}, panels {panels}")
    print(f"left shoulder drawn at x {shoulder_x['left']:.0f}, right at "
          f"{shoulder_x['right']:.0f}: left panel at x {panels['left']['x']}, right panel at x "
          f"{panels['right']['x']}")
print("ok")
