# SPDX-License-Identifier: Apache-2.0
"""Scoring `glovekit solve`'s pose CSV (docs/formats.md "Pose CSV") against my truth."""
import numpy as np

import rot
from armhand import PARENT, SEGMENTS

# docs/formats.md "Pose CSV" joint rows; docs/frames.md: a joint frame's +Z points back along the
# bone that starts at the joint, so the row of the joint at a bone's base carries that bone.
JOINT_OF_SEGMENT = {"upper_arm": "shoulder", "forearm": "elbow", "hand": "wrist"}
for _s in SEGMENTS:
    JOINT_OF_SEGMENT.setdefault(_s, _s)

# The docs' frames in mine (docs/frames.md): body +X right = -y_M, +Y up = +z_M, +Z back = -x_M;
# joint +Z back along the bone = -x_s, +Y out of the back of the hand = +z_s, +X = -y_s.
R_DOCSBODY_FROM_M = np.array([[0.0, -1.0, 0.0], [0.0, 0.0, 1.0], [-1.0, 0.0, 0.0]])
R_SEG_FROM_JOINT = R_DOCSBODY_FROM_M.T.copy()

POSE_HEADER = "t_s,side,joint,px_m,py_m,pz_m,qw,qx,qy,qz"


def read_pose_csv(path):
    """{side: {joint: {t_us: q (4,)}}}"""
    out = {"left": {}, "right": {}}
    with open(path) as f:
        header = f.readline().strip()
        if header != POSE_HEADER:
            raise ValueError(f"{path}: unexpected header")
        for line in f:
            c = line.rstrip("\n").split(",")
            if len(c) != 10:
                continue
            t_us = int(round(float(c[0]) * 1e6))
            out[c[1]].setdefault(c[2], {})[t_us] = np.array([float(v) for v in c[6:10]])
    return out


def align(t, pose, side):
    """R_body_from_joint (N,3,3) per segment on my time base; NaN where the solver gave none."""
    keys = np.round(t * 1e6).astype(np.int64)
    res = {}
    for seg in SEGMENTS:
        rows = pose[side].get(JOINT_OF_SEGMENT[seg], {})
        q = np.full((len(t), 4), np.nan)
        for i, k in enumerate(keys):
            v = rows.get(int(k))
            if v is not None:
                q[i] = v
        m = np.full((len(t), 3, 3), np.nan)
        ok = ~np.isnan(q[:, 0])
        if ok.any():
            m[ok] = rot.quat_to_mat(q[ok])
        res[seg] = m
    return res


def errors_deg(solved, truth, a, c):
    """{seg: (N,) deg}: angle of (A R_truth C_s)^T R_solved."""
    out = {}
    for seg in SEGMENTS:
        pred = a @ truth[seg] @ c[seg]
        e = np.full(len(pred), np.nan)
        ok = ~np.isnan(solved[seg][:, 0, 0])
        e[ok] = np.degrees(rot.rot_angle(rot.tr(pred[ok]) @ solved[seg][ok]))
        out[seg] = e
    return out


def fit_offsets(solved_by_side, truth_by_side, mask_by_side, iterations=12, trim_deg=10.0):
    """Least squares (chordal) fit of R_solved ~ A R_truth C_s: one constant A (my body frame to
    the solver's, shared by both sides) and one constant C_s per side and segment (my segment
    frame to the docs' joint frame), alternating; frames whose error exceeds trim_deg after the
    first pass are left out of the fit (so that a jump does not pull the offsets)."""
    a = R_DOCSBODY_FROM_M.copy()
    c = {side: {seg: R_SEG_FROM_JOINT.copy() for seg in SEGMENTS} for side in solved_by_side}
    use = {side: {seg: mask_by_side[side] & ~np.isnan(solved_by_side[side][seg][:, 0, 0])
                  for seg in SEGMENTS} for side in solved_by_side}
    for it in range(iterations):
        if it >= 2:
            for side in solved_by_side:
                e = errors_deg(solved_by_side[side], truth_by_side[side], a, c[side])
                for seg in SEGMENTS:
                    base = mask_by_side[side] & ~np.isnan(e[seg])
                    use[side][seg] = base & (e[seg] < trim_deg)
        for side in solved_by_side:
            for seg in SEGMENTS:
                u = use[side][seg]
                if u.sum() == 0:
                    continue
                m = (rot.tr(truth_by_side[side][seg][u]) @ a.T @ solved_by_side[side][seg][u]).sum(0)
                c[side][seg] = rot.project_so3(m)
        m = np.zeros((3, 3))
        for side in solved_by_side:
            for seg in SEGMENTS:
                u = use[side][seg]
                m += (solved_by_side[side][seg][u] @ rot.tr(c[side][seg])[None] @
                      rot.tr(truth_by_side[side][seg][u])).sum(0)
        a = rot.project_so3(m)
    return a, c


def relative_errors_deg(solved, truth, c):
    """{seg: (N,) deg}: error of the child-from-parent rotation (joint angle error as a rotation;
    A cancels)."""
    out = {}
    for seg in SEGMENTS:
        p = PARENT[seg]
        if p is None:
            continue
        t_rel = rot.tr(truth[p] @ c[p]) @ (truth[seg] @ c[seg])
        ok = ~np.isnan(solved[seg][:, 0, 0]) & ~np.isnan(solved[p][:, 0, 0])
        e = np.full(len(t_rel), np.nan)
        s_rel = rot.tr(solved[p][ok]) @ solved[seg][ok]
        e[ok] = np.degrees(rot.rot_angle(rot.tr(t_rel[ok]) @ s_rel))
        out[seg] = e
    return out


def rms(x):
    x = x[~np.isnan(x)]
    return float(np.sqrt(np.mean(x * x))) if len(x) else float("nan")


def jump_margins(err, excess, mask):
    """{seg: (N,)} child error - parent error - excess (deg) on the scored frames (NaN elsewhere).
    The issue's no-jump rule: never more than 2 deg. The upper arm's neighbour is the thorax
    (no unit, error 0)."""
    out = {}
    for seg in SEGMENTS:
        p = PARENT[seg]
        parent_err = 0.0 if p is None else err[p]
        d = err[seg] - parent_err - excess
        out[seg] = np.where(mask, d, np.nan)
    return out
