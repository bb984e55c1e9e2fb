#!/usr/bin/env python3
# SPDX-License-Identifier: Apache-2.0
"""Draws the pictures of docs/joint-angles.md: every joint angle of the right side at zero (grey)
and at +30 deg (colour), in both conventions, from the model itself.

The poses come from gk_pose_points (tests/skeleton/pose_points.cpp: the skeleton library's
from_convention() and forward_kinematics()), so the pictures cannot drift from the code. Each
panel looks along the angle's rotation axis at zero, the axis pointing at the reader, so a positive
angle turns the moved segments counter-clockwise; an arrow from the palm shows the palm's normal.

    docs/images/make_joint_angle_figures.py [--tool build/dev/tests/skeleton/gk_pose_points]

Writes docs/images/joint-angles-{arm,hand}-{anatomical,forward}.png (needs numpy, matplotlib and
the glovekit Python binding: GLOVEKIT_LIBRARY=build/dev/sdk/src/capi/libglovekit.so
PYTHONPATH=bindings/python/src).
"""

import argparse
import json
import os
import subprocess

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))

FINGERS = ["index", "middle", "ring", "little"]
ARM_CHAIN = ["shoulder", "elbow", "wrist"]
HAND_CHAINS = [["wrist", "thumb_metacarpal", "thumb_proximal", "thumb_distal", "thumb_tip"]] + [
    ["wrist", f"{f}_metacarpal", f"{f}_proximal", f"{f}_intermediate", f"{f}_distal", f"{f}_tip"]
    for f in FINGERS]
# Slots whose axis runs along a bone: shown with the elbow bent 90 deg, as clinicians test them.
ALONG_BONE = {2, 4}


def names(convention):
    """The 27 angle names of @p convention, through the Python binding (gk_dof_name_in)."""
    import glovekit
    return glovekit.dof_names(convention)


def pose(tool, convention, angles_deg):
    args = [tool, "right", convention] + [f"{k}={v}" for k, v in angles_deg.items()]
    return json.loads(subprocess.run(args, check=True, capture_output=True, text=True).stdout)


def rotation_of(p0, p1, segment):
    r0 = np.array(p0["segments"][segment]["R"])
    r1 = np.array(p1["segments"][segment]["R"])
    d = r1 @ r0.T
    angle = np.arccos(np.clip((np.trace(d) - 1) / 2, -1, 1))
    axis = np.array([d[2, 1] - d[1, 2], d[0, 2] - d[2, 0], d[1, 0] - d[0, 1]])
    return axis / np.linalg.norm(axis), angle


def view_basis(axis):
    """(right, up) spanning the plane seen with @p axis pointing at the reader."""
    up = np.array([0.0, 1.0, 0.0])
    up = up - up.dot(axis) * axis
    if np.linalg.norm(up) < 0.3:  # looking along the vertical: forward is up in the picture
        up = np.array([0.0, 0.0, -1.0])
        up = up - up.dot(axis) * axis
    up /= np.linalg.norm(up)
    right = np.cross(up, axis)
    return right, up


def draw(ax, p, right, up, colour, width, arm):
    j = {k: np.array(v) for k, v in p["joints"].items()}
    pr = lambda v: (v.dot(right), v.dot(up))  # noqa: E731
    chains = ([ARM_CHAIN + ["palm"]] if arm else []) + HAND_CHAINS
    for chain in chains:
        pts = np.array([pr(j[n]) for n in chain])
        ax.plot(pts[:, 0], pts[:, 1], "-", color=colour, lw=width, solid_capstyle="round")
    # The palm's normal (out of the palm: the hand segment's -Y).
    hand = p["segments"]["hand"]
    normal = -np.array(hand["R"])[:, 1] * (0.07 if arm else 0.04)
    a, b = pr(j["palm"]), pr(j["palm"] + normal)
    ax.annotate("", xy=b, xytext=a,
                arrowprops=dict(arrowstyle="->", color=colour, lw=width * 0.8))
    return [pr(j[n]) for chain in chains for n in chain] + [b]


def panel(ax, tool, convention, dof, name, arm):
    base = {}
    if dof in ALONG_BONE:
        base[names(convention)[3]] = 90  # elbow flexion
    p0 = pose(tool, convention, base)
    p1 = pose(tool, convention, {**base, name: 30})
    moved = moved_segment(dof)
    axis, _ = rotation_of(p0, p1, moved)
    right, up = view_basis(axis)
    # Zero wide and grey underneath, +30 narrow and blue on top: what did not move is blue on
    # grey, what moved shows both.
    pts = draw(ax, p0, right, up, "0.7", 4.0, arm)
    pts += draw(ax, p1, right, up, "tab:blue", 1.6, arm)
    if arm:
        # The torso: the shoulder line and the trunk, for orientation.
        sh = np.array(p0["joints"]["shoulder"])
        other = sh * np.array([-1.0, 1.0, 1.0])
        for a, b in ((sh, other), ((sh + other) / 2, (sh + other) / 2 - [0, 0.5, 0])):
            ax.plot([a.dot(right), b.dot(right)], [a.dot(up), b.dot(up)], "-", color="0.85",
                    lw=4, zorder=0)
    pts = np.array(pts)
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    centre, half = (lo + hi) / 2, max(hi - lo) / 2 * 1.15 + 0.01
    ax.set_xlim(centre[0] - half, centre[0] + half)
    ax.set_ylim(centre[1] - half, centre[1] + half)
    ax.set_aspect("equal")
    ax.set_xticks([])
    ax.set_yticks([])
    ax.set_title(name.replace("_", " "), fontsize=8)
    ax.text(0.03, 0.03, "+30°" + (", elbow at 90°" if dof in ALONG_BONE else ""),
            transform=ax.transAxes, fontsize=7, color="tab:blue")
    ax.text(0.03, 0.97, view_label(right, up), transform=ax.transAxes, fontsize=6,
            color="0.35", va="top")


def view_label(right, up):
    """Which body directions point right and up in the panel."""
    words = {0: ("right", "left"), 1: ("up", "down"), 2: ("back", "forward")}

    def word(v):
        k = int(np.argmax(np.abs(v)))
        return words[k][0 if v[k] > 0 else 1] if abs(v[k]) > 0.9 else "oblique"
    return f"→ {word(right)}, ↑ {word(up)}"


SEGMENT_OF_DOF = (["upper_arm"] * 3 + ["forearm"] * 2 + ["hand"] * 2 +
                  ["thumb_metacarpal"] * 2 + ["thumb_proximal", "thumb_distal"] +
                  sum(([f"{f}_proximal", f"{f}_proximal", f"{f}_intermediate", f"{f}_distal"]
                       for f in FINGERS), []))


def moved_segment(dof):
    return SEGMENT_OF_DOF[dof]


def figure(tool, convention, dofs, columns, path, arm):
    rows = (len(dofs) + columns - 1) // columns
    fig, axes = plt.subplots(rows, columns, figsize=(1.9 * columns, 2.0 * rows))
    all_names = names(convention)
    for ax in axes.flat:
        ax.set_axis_off()
    for ax, dof in zip(axes.flat, dofs):
        ax.set_axis_on()
        panel(ax, tool, convention, dof, all_names[dof], arm)
    fig.suptitle(f"{convention}, right side: zero grey, +30° blue, seen along the axis "
                 "(+ is counter-clockwise); arrow: palm normal", fontsize=8)
    fig.tight_layout(rect=(0, 0, 1, 0.96))
    fig.savefig(path, dpi=80)
    plt.close(fig)
    print("wrote", os.path.relpath(path, ROOT))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tool", default=os.path.join(ROOT, "build/dev/tests/skeleton/gk_pose_points"))
    args = ap.parse_args()
    for convention in ("anatomical", "forward"):
        figure(args.tool, convention, list(range(7)), 4,
               os.path.join(HERE, f"joint-angles-arm-{convention}.png"), arm=True)
        figure(args.tool, convention, list(range(7, 27)), 5,
               os.path.join(HERE, f"joint-angles-hand-{convention}.png"), arm=False)


if __name__ == "__main__":
    main()
