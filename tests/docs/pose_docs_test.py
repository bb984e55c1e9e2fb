#!/usr/bin/env python3
# SPDX-License-Identifier: Apache-2.0
"""docs.pose_*: the pose side of the docs read as an outsider who has only the docs, checked
against the C API (through the Python binding's ctypes layer, glovekit.capi):

  frames     docs/frames.md, docs/body-model.md, docs/joint-angles.md, docs/transports.md: the
             simulator's true poses (gk_sim_next_frame) against forward kinematics written from
             the docs' text alone: the body frame, the calibration script's N-pose and forward
             pose, q_body_from_joint as (w, x, y, z) with each bone along its joint frame's -Z,
             every joint angle's axis and sign (arm, thumb, fingers), what each joint carries,
             the default lengths and radii, the left hand as the mirror image
  geometry   docs/body-model.md: every default length and radius the doc gives in mm, and the
             checks it lists (gk_hand_geometry_from_measurements, gk_device_set_hand_geometry)
  gestures   docs/gestures.md: pinch gap and strength, the pinch and grab hysteresis and events,
             curl, splay, grab strength, the aim pose and the validity rules, on poses built
             from the docs' joint frames (gk_gesture_tracker_*)
  engine     the solved poses of a calibrated sim:// against its truth: the same frames (2.9 mm,
             0.82 deg RMS at worst), the fingertips within the 5 mm docs/gestures.md gives
  lengths    docs/body-model.md "Setting them" and "Saved with the calibration": measurements
             and a set hand geometry in the solved poses (arm lengths, phalanges, the palm joint,
             radii; the other hand), restored with a stored calibration, the angles unchanged
  missing    docs/joint-angles.md: a missing distal unit's DIP at 2/3 of its PIP, and the pose's
             measured_units, dof_valid, joint valid and ALL_VALID saying so
  pose_at    docs/pose.md: a kept frame's own pose, interpolation (slerp, linear angles and
             velocities, bones kept), prediction (Exp(omega dt) q up to 50 ms), the refusals past
             the limit and before the 128 kept frames, the velocity chain, the history (and the
             latest pose) starting afresh with a new pose calibration (gk_device_get_pose_at)

    pose_docs_test.py SOURCE_DIR CHECK      (GLOVEKIT_LIBRARY names the library)
"""
import ctypes
import math
import os
import re
import sys
import time

import numpy as np

failures = []


def fail(message):
    failures.append(message)
    print("FAIL: " + message)


def near(what, got, want, tol):
    got = np.asarray(got, dtype=float)
    want = np.asarray(want, dtype=float)
    err = float(np.max(np.abs(got - want))) if got.size else 0.0
    if not err <= tol:
        fail(f"{what}: got {np.round(got, 6).tolist()}, the docs give {np.round(want, 6).tolist()}"
             f" (off by {err:.3g}, tolerance {tol:.3g})")
    return err


# --- rotations, written from docs/frames.md: (w, x, y, z), Hamilton, q_body_from_joint ----------

def rot(q):
    w, x, y, z = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def quat(r):
    """(w, x, y, z) of a rotation matrix (Shepperd)."""
    t = np.trace(r)
    if t > 0:
        s = math.sqrt(t + 1.0) * 2
        q = [0.25 * s, (r[2, 1] - r[1, 2]) / s, (r[0, 2] - r[2, 0]) / s, (r[1, 0] - r[0, 1]) / s]
    else:
        i = int(np.argmax(np.diag(r)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = math.sqrt(1.0 + r[i, i] - r[j, j] - r[k, k]) * 2
        q = [0.0, 0.0, 0.0, 0.0]
        q[0] = (r[k, j] - r[j, k]) / s
        q[1 + i] = 0.25 * s
        q[1 + j] = (r[j, i] + r[i, j]) / s
        q[1 + k] = (r[k, i] + r[i, k]) / s
    q = np.array(q)
    return q if q[0] >= 0 else -q


def rx(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def ry(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def rz(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def rax(n, a):
    """Rotation by a about the unit axis n (Rodrigues)."""
    k = np.array([[0, -n[2], n[1]], [n[2], 0, -n[0]], [-n[1], n[0], 0]])
    return np.eye(3) + math.sin(a) * k + (1 - math.cos(a)) * k @ k


BONE = np.array([0.0, 0.0, -1.0])  # a bone's direction is its frame's -Z (docs/gestures.md)

FINGERS = ("index", "middle", "ring", "little")


def setup(source):
    sys.path.insert(0, os.path.join(source, "bindings", "python", "src"))
    import glovekit
    from glovekit import capi
    return glovekit, capi


# --- the documented defaults (docs/body-model.md) ------------------------------------------------

HL, HW = 0.185, 0.085
A_F = (-0.30, -0.08, 0.13, 0.32)
B_F = (0.440, 0.445, 0.410, 0.365)
P_F = ((0.265, 0.143, 0.118), (0.277, 0.170, 0.108), (0.259, 0.165, 0.107), (0.206, 0.117, 0.093))
R_F = (1.00, 1.04, 0.98, 0.86)


def doc_geometry():
    """The right hand's geometry of docs/body-model.md for the default measurements."""
    g = {"mcp": [np.array([a * HW, 0.0, -b * HL]) for a, b in zip(A_F, B_F)],
         "base": [np.array([a * HW, 0.0, -0.06 * HL]) for a in A_F],
         "phalanx": [[p * HL for p in row] for row in P_F],
         "cmc": np.array([-0.52 * HW, -0.12 * HW, -0.10 * HL]),
         "thumb": [0.251 * HL, 0.196 * HL, 0.158 * HL]}
    radius = [0.25 * HW, 0.25 * HW, 0.20 * HW, 0.13 * HW, 0.115 * HW, 0.10 * HW]
    for r in R_F:
        radius += [x * r * HW for x in (0.15, 0.12, 0.10, 0.09, 0.085)]
    g["radius"] = radius
    return g


# --- frames -------------------------------------------------------------------------------------

def check_frames(glovekit, capi):
    from glovekit.sim import Simulator
    J = capi.Joint
    g = doc_geometry()
    sw, ua, fa = 0.360, 0.300, 0.265

    def mirror(p, side):
        return p * np.array([-1.0, 1.0, 1.0]) if side == glovekit.Side.LEFT else p

    def anatomical_zero(joints_struct, side):
        out = (ctypes.c_float * 27)()
        capi.lib().gk_joint_angles_from_joints(int(side), 1, joints_struct, out, None)
        return np.array(out[:])

    # 1. The calibration script holds the N-pose and then the forward pose (docs/calibration.md).
    #    Find both holds by their angles (forward convention zero: the forward pose; anatomical
    #    zero: the N-pose) and check the frames docs/frames.md gives for them.
    with Simulator("sim://?seed=1&motion=calibration&errors=0&noise=0") as sim:
        for side in (glovekit.Side.LEFT, glovekit.Side.RIGHT):
            name = side.name.lower()
            sign = -1.0 if side == glovekit.Side.LEFT else 1.0
            found_forward = found_n = False
            for _ in range(1200):
                truth = sim.next_frame(side)[1]
                raw = sim._truth.joints
                # docs/transports.md: the N-pose from 0 to 4.0 s, the forward pose from 6.0 to
                # 8.5 s (the clocks' ppm aside), both perfectly still
                if 6.001 <= truth.t_s <= 8.499 and np.abs(truth.joint_angles_rad).max() > 1e-6:
                    fail(f"{name} motion=calibration at {truth.t_s:.3f} s is not the forward pose")
                if truth.t_s <= 3.999 and np.abs(anatomical_zero(raw, side)).max() > 1e-4:
                    fail(f"{name} motion=calibration at {truth.t_s:.3f} s is not the N-pose")
                if not found_forward and np.abs(truth.joint_angles_rad).max() < 1e-6:
                    found_forward = True
                    q = truth.orientations
                    for j in range(28):
                        near(f"{name} forward pose: q_body_from_{glovekit.joint_name(j)} "
                             "(every joint frame equals the body frame)", np.abs(q[j]),
                             [1, 0, 0, 0], 1e-5)
                    p = truth.positions_m
                    near(f"{name} forward pose: shoulder joint centre", p[J.SHOULDER],
                         [sign * sw / 2, 0, 0], 1e-5)
                    near(f"{name} forward pose: elbow, upper_arm_length_m forward (-Z)",
                         p[J.ELBOW], [sign * sw / 2, 0, -ua], 1e-5)
                    near(f"{name} forward pose: wrist, forearm_length_m further forward",
                         p[J.WRIST], [sign * sw / 2, 0, -ua - fa], 1e-5)
                    near(f"{name} forward pose: middle fingertip at hand_length_m from the wrist",
                         p[J.MIDDLE_TIP] - p[J.WRIST], mirror(np.array(
                             [A_F[1] * HW, 0, -HL]), side), 1e-5)
                    thumb_x = (p[J.THUMB_TIP] - p[J.INDEX_TIP])[0]
                    if not thumb_x * sign < 0:
                        fail(f"{name} forward pose: the thumb tip is {thumb_x:+.4f} m along +X of "
                             "the index tip; docs/body-model.md puts the right thumb on -X "
                             "(towards the body's midline) and the left on +X")
                if not found_n and np.abs(anatomical_zero(raw, side)).max() < 1e-4:
                    found_n = True
                    r = rot(truth.orientations[J.WRIST])
                    want = (np.array([[0, 1, 0], [0, 0, 1], [1, 0, 0]]) if sign > 0 else
                            np.array([[0, -1, 0], [0, 0, 1], [-1, 0, 0]]))
                    for j in range(28):
                        near(f"{name} N-pose: axes (columns X, Y, Z) of the "
                             f"{glovekit.joint_name(j)} frame in the body frame",
                             rot(truth.orientations[j]), want, 1e-4)
                    p = truth.positions_m
                    near(f"{name} N-pose: the wrist hangs below the shoulder",
                         p[J.WRIST], [sign * sw / 2, -ua - fa, 0], 1e-4)
                if truth.t_s > 8.6:
                    break
            if not found_forward:
                fail(f"{name}: no frame of motion=calibration with every forward angle zero")
            if not found_n:
                fail(f"{name}: no frame of motion=calibration with every anatomical angle zero")

    # 2. Any pose: forward kinematics of docs/body-model.md and docs/joint-angles.md from the
    #    true angles, against the true joints.
    with Simulator("sim://?seed=3&motion=default&errors=0&noise=0") as sim:
        for side in (glovekit.Side.LEFT, glovekit.Side.RIGHT):
            name = side.name.lower()
            s = -1.0 if side == glovekit.Side.LEFT else 1.0
            worst = {}
            flexed = 0
            for k in range(3000):
                truth = sim.next_frame(side)[1]
                if k % 10:
                    continue
                q = truth.orientations
                p = truth.positions_m
                a = truth.joint_angles_rad
                for j in range(28):
                    n = float(np.linalg.norm(q[j]))
                    if abs(n - 1) > 1e-5:
                        fail(f"{name} {glovekit.joint_name(j)}: |q| = {n}, not a unit quaternion")
                        break

                def bone(parent, child, length, what):
                    got = p[child] - p[parent]
                    want = length * rot(q[parent]) @ BONE
                    worst[what] = max(worst.get(what, 0.0), float(np.abs(got - want).max()))

                # the arm and the thumb from docs/joint-angles.md's axes ("The left side": the
                # left's axis (x, y, z) is the right's (x, -y, -z))
                r_upper = rx(a[0]) @ ry(-s * a[1]) @ rz(s * a[2])
                r_fore = r_upper @ ry(s * a[3]) @ rz(-s * a[4])
                r_hand_fk = r_fore @ rx(-a[5]) @ ry(s * a[6])
                r_meta = rot(q[J.WRIST]) @ ry(-s * a[7]) @ rx(-a[8])
                tilted = np.array([-1.0, -s, 0.0]) / math.sqrt(2)
                r_tprox = r_meta @ rax(tilted, a[9])
                r_tdist = r_tprox @ rax(tilted, a[10])
                for what, j, r in (("q_body_from_upper_arm (shoulder)", J.SHOULDER, r_upper),
                                   ("q_body_from_forearm (elbow)", J.ELBOW, r_fore),
                                   ("q_body_from_hand (wrist)", J.WRIST, r_hand_fk),
                                   ("q_body_from_thumb_metacarpal", J.THUMB_METACARPAL, r_meta),
                                   ("q_body_from_thumb_proximal", J.THUMB_PROXIMAL, r_tprox),
                                   ("q_body_from_thumb_distal", J.THUMB_DISTAL, r_tdist)):
                    what = what + " from the documented angles"
                    worst[what] = max(worst.get(what, 0.0), float(np.abs(rot(q[j]) - r).max()))
                bone(J.SHOULDER, J.ELBOW, ua, "elbow = shoulder + upper arm along q_shoulder's -Z")
                bone(J.ELBOW, J.WRIST, fa, "wrist = elbow + forearm along q_elbow's -Z")
                r_hand = rot(q[J.WRIST])
                # docs/frames.md "What each joint of a pose carries": the metacarpal joints the
                # hand's orientation, each tip its distal phalanx's
                for j, same_as in [(6 + 5 * f, J.WRIST) for f in range(4)] + \
                        [(10 + 5 * f, 9 + 5 * f) for f in range(4)] + [(J.THUMB_TIP, J.THUMB_DISTAL)]:
                    what = f"{glovekit.joint_name(j)} orientation = {glovekit.joint_name(same_as)}'s"
                    worst[what] = max(worst.get(what, 0.0),
                                      float(np.abs(rot(q[j]) - rot(q[same_as])).max()))
                worst["palm frame = wrist frame = the hand's"] = max(
                    worst.get("palm frame = wrist frame = the hand's", 0.0),
                    float(np.abs(rot(q[J.PALM]) - r_hand).max()))
                mid = p[J.WRIST] + r_hand @ mirror(g["mcp"][1], side)
                worst["palm halfway between wrist and middle MCP"] = max(
                    worst.get("palm halfway between wrist and middle MCP", 0.0),
                    float(np.abs(p[J.PALM] - (p[J.WRIST] + mid) / 2).max()))
                for f, finger in enumerate(FINGERS):
                    base = 6 + 5 * f
                    mcp, abd, pip, dip = a[11 + 4 * f], a[12 + 4 * f], a[13 + 4 * f], a[14 + 4 * f]
                    # abduction about the hand's +Y (the left hand's axes mirror: -Y), before
                    # flexion about -X; then PIP and DIP about -X.
                    r_prox = r_hand @ ry(s * abd) @ rx(-mcp)
                    r_int = r_prox @ rx(-pip)
                    r_dist = r_int @ rx(-dip)
                    pts = [p[J.WRIST] + r_hand @ mirror(g["base"][f], side),
                           p[J.WRIST] + r_hand @ mirror(g["mcp"][f], side)]
                    pts.append(pts[1] + g["phalanx"][f][0] * r_prox @ BONE)
                    pts.append(pts[2] + g["phalanx"][f][1] * r_int @ BONE)
                    pts.append(pts[3] + g["phalanx"][f][2] * r_dist @ BONE)
                    for i, label in enumerate(("metacarpal", "proximal", "intermediate", "distal",
                                               "tip")):
                        what = f"{finger}_{label} position from the documented angles and lengths"
                        worst[what] = max(worst.get(what, 0.0),
                                          float(np.abs(p[base + i] - pts[i]).max()))
                    for i, r in ((1, r_prox), (2, r_int), (3, r_dist)):
                        what = f"q_body_from_{finger}_{('proximal', 'intermediate', 'distal')[i - 1]}"
                        err = float(np.abs(rot(q[base + i]) - r).max())
                        worst[what] = max(worst.get(what, 0.0), err)
                    if f == 0 and pip > 0.5:
                        flexed += 1
                        # + flexion curls towards the palm: the fingertip moves to the hand's -Y.
                        tip_hand = r_hand.T @ (p[base + 4] - p[base + 2])
                        if not tip_hand[1] < 0:
                            fail(f"{name} index PIP flexion {math.degrees(pip):.0f} deg puts the "
                                 f"tip at hand +Y {tip_hand[1]:+.4f} m (the back of the hand)")
                # the thumb: the CMC at its documented point, its three lengths
                cmc = p[J.WRIST] + r_hand @ mirror(g["cmc"], side)
                worst["thumb_metacarpal (CMC) point"] = max(
                    worst.get("thumb_metacarpal (CMC) point", 0.0),
                    float(np.abs(p[J.THUMB_METACARPAL] - cmc).max()))
                for i in range(3):
                    bone(2 + i, 3 + i, g["thumb"][i], f"thumb bone {i} along its frame's -Z")
            for what, err in worst.items():
                if err > 2e-5:
                    fail(f"{name}: {what}: off by {err * 1000:.3f} (mm or x1000)")
            if flexed < 5:
                fail(f"{name}: the default motion flexed the index PIP past 0.5 rad in only "
                     f"{flexed} sampled frames")
            print(f"{name}: {len(worst)} relations checked on 300 frames; worst "
                  f"{max(worst.values()) * 1000:.4f} mm")
        # docs/joint-angles.md "The left side": the left model is the right one mirrored through
        # the body's YZ plane with the same angle vector. Mirror each left pose (x -> -x; the
        # joint frames stay right-handed: R -> M R M, q -> (w, x, -y, -z)) and read it as a right
        # hand: the same angles.
        worst_angle = 0.0
        for _ in range(200):
            truth = sim.next_frame(glovekit.Side.LEFT)[1]
            joints = (capi.gk_joint_pose * 28)()
            for j in range(28):
                joints[j].position_m[:] = [float(v) for v in truth.positions_m[j] * [-1, 1, 1]]
                joints[j].orientation[:] = [float(v) for v in truth.orientations[j] * [1, 1, -1, -1]]
                joints[j].valid = 1
            out = (ctypes.c_float * 27)()
            if capi.lib().gk_joint_angles_from_joints(int(glovekit.Side.RIGHT), 0, joints, out,
                                                      None) != 0:
                fail("gk_joint_angles_from_joints: " + glovekit.last_error_message())
                break
            worst_angle = max(worst_angle,
                              float(np.abs(np.array(out[:]) - truth.joint_angles_rad).max()))
        if worst_angle > 1e-4:
            fail(f"the mirrored left pose read as a right hand gives angles up to "
                 f"{math.degrees(worst_angle):.3f} deg off the left's: docs/joint-angles.md says "
                 "the left model is the right's mirror image with the same angle vector")
        # the radii of docs/body-model.md in every joint
        for side in (glovekit.Side.LEFT, glovekit.Side.RIGHT):
            truth = sim.next_frame(side)[1]
            radii = np.array([j.radius_m for j in sim._truth.joints])
            near(f"{side.name.lower()} joint radii", radii[:26], g["radius"], 1e-5)
            near(f"{side.name.lower()} shoulder and elbow radii (0.15 upper arm, 0.12 forearm)",
                 radii[26:], [0.15 * ua, 0.12 * fa], 1e-5)


# --- geometry -----------------------------------------------------------------------------------

def check_geometry(glovekit, capi, source):
    lib = capi.lib()
    m = capi.gk_body_measurements.new()
    g = capi.gk_hand_geometry.new()
    if lib.gk_hand_geometry_from_measurements(ctypes.byref(m), ctypes.byref(g)) != 0:
        fail("gk_hand_geometry_from_measurements refused the defaults")
        return
    d = doc_geometry()
    with open(os.path.join(source, "docs", "body-model.md"), encoding="utf-8") as f:
        text = f.read()
    # the formulas
    for f_ in range(4):
        near(f"{FINGERS[f_]} mcp_m (a_f HW, 0, -b_f HL)", g.finger_mcp_m[f_][:], d["mcp"][f_], 1e-6)
        near(f"{FINGERS[f_]} metacarpal_base_m", g.finger_metacarpal_base_m[f_][:], d["base"][f_],
             1e-6)
        near(f"{FINGERS[f_]} phalanges", g.finger_phalanx_length_m[f_][:], d["phalanx"][f_], 1e-6)
    near("thumb.cmc_m", g.thumb_cmc_m[:], d["cmc"], 1e-6)
    near("thumb lengths", g.thumb_length_m[:], d["thumb"], 1e-6)
    near("joint_radius_m", g.joint_radius_m[:], d["radius"], 1e-6)
    # the figures in mm the doc prints for the defaults
    figures = text.split("For the default measurements (185 x 85 mm) that gives, in mm:", 1)[1]
    figures = figures.split("\n\n", 1)[0]
    for finger, xyz in re.findall(r"(index|middle|ring|little) \((-?[\d.]+, -?[\d.]+, -?[\d.]+)\)",
                                  figures):
        f_ = FINGERS.index(finger)
        near(f"docs' knuckle of the {finger} (mm)", [float(v) for v in xyz.split(",")],
             np.array(g.finger_mcp_m[f_][:]) * 1000, 0.051)
    z = float(re.search(r"metacarpal bases at\s+z = (-?[\d.]+)", figures).group(1))
    near("docs' metacarpal base z (mm)", z, g.finger_metacarpal_base_m[0][2] * 1000, 0.051)
    for finger, lens in re.findall(r"(index|middle|ring|little) ([\d.]+ / [\d.]+ / [\d.]+)",
                                   figures):
        f_ = FINGERS.index(finger)
        near(f"docs' {finger} phalanges (mm)", [float(v) for v in lens.split("/")],
             np.array(g.finger_phalanx_length_m[f_][:]) * 1000, 0.051)
    cmc = re.search(r"thumb CMC \((-?[\d.]+), (-?[\d.]+), (-?[\d.]+)\)", figures)
    near("docs' thumb CMC (mm)", [float(v) for v in cmc.groups()],
         np.array(g.thumb_cmc_m[:]) * 1000, 0.051)
    th = re.search(r"thumb ([\d.]+) / ([\d.]+) / ([\d.]+)", figures)
    near("docs' thumb lengths (mm)", [float(v) for v in th.groups()],
         np.array(g.thumb_length_m[:]) * 1000, 0.051)
    rad = re.search(r"radii ([\d.]+)\s+\(palm, wrist\) down to ([\d.]+) \(little tip\)", figures)
    near("docs' palm radius (mm)", float(rad.group(1)), g.joint_radius_m[0] * 1000, 0.051)
    near("docs' little tip radius (mm)", float(rad.group(2)), g.joint_radius_m[25] * 1000, 0.051)

    # The checks of "## Checks": each refused with GK_ERROR_INVALID_ARGUMENT naming the field,
    # and the edges of each range accepted.
    glovekit.init()
    dev = ctypes.POINTER(capi.gk_device)()
    if lib.gk_device_open(ctypes.byref(dev), b"sim://?side=right&autostart=0") != 0:
        fail("sim:// did not open: " + glovekit.last_error_message())
        return
    try:
        def attempt(change, field, want_ok):
            h = capi.gk_hand_geometry.new()
            lib.gk_hand_geometry_from_measurements(ctypes.byref(m), ctypes.byref(h))
            change(h)
            r = lib.gk_device_set_hand_geometry(dev, int(glovekit.Side.RIGHT), ctypes.byref(h))
            msg = glovekit.last_error_message()
            if want_ok and r != 0:
                fail(f"{field}: a value docs/body-model.md allows was refused: {msg}")
            if not want_ok and (r != capi.Result.ERROR_INVALID_ARGUMENT or field not in msg):
                fail(f"{field}: a value docs/body-model.md refuses gave {r} ({msg!r}), not "
                     "GK_ERROR_INVALID_ARGUMENT naming the field")

        def setter(path, value):
            def change(h):
                obj = h
                for part in path[:-1]:
                    obj = getattr(obj, part) if isinstance(part, str) else obj[part]
                obj[path[-1]] = value
            return change

        attempt(setter(("finger_phalanx_length_m", 0, 0), 0.0),
                "fingers.index.proximal_m", False)
        attempt(setter(("finger_phalanx_length_m", 0, 0), 0.121),
                "fingers.index.proximal_m", False)
        attempt(setter(("finger_phalanx_length_m", 0, 0), 0.119),
                "fingers.index.proximal_m", True)
        attempt(setter(("finger_phalanx_length_m", 0, 0), 0.0051),
                "fingers.index.proximal_m", True)
        attempt(setter(("thumb_length_m", 2), 0.0049), "thumb.distal_m", False)
        attempt(setter(("finger_mcp_m", 2, 2), -0.01), "fingers.ring.mcp_m", False)
        attempt(setter(("finger_mcp_m", 2, 2), -0.021), "fingers.ring.mcp_m", True)
        attempt(setter(("finger_mcp_m", 1, 0), 0.121), "fingers.middle.mcp_m", False)
        attempt(setter(("thumb_cmc_m", 1), -0.061), "thumb.cmc_m", False)
        attempt(setter(("finger_metacarpal_base_m", 0, 2), -0.09),
                "fingers.index.metacarpal_base_m", False)
        attempt(setter(("joint_radius_m", 10), 0.0009), "joint_radius_m.index_tip", False)
        attempt(setter(("joint_radius_m", 10), 0.061), "joint_radius_m.index_tip", False)
        attempt(setter(("joint_radius_m", 10), 0.0011), "joint_radius_m.index_tip", True)
        # the documented edges themselves, as the C floats a caller types
        attempt(setter(("finger_phalanx_length_m", 0, 0), 0.005), "fingers.index.proximal_m", True)
        attempt(setter(("finger_phalanx_length_m", 0, 0), 0.12), "fingers.index.proximal_m", True)
        attempt(setter(("finger_mcp_m", 2, 2), -0.02), "fingers.ring.mcp_m", True)
        attempt(setter(("finger_metacarpal_base_m", 0, 2), 0.05),
                "fingers.index.metacarpal_base_m", True)
        attempt(setter(("thumb_cmc_m", 1), -0.06), "thumb.cmc_m", True)
        attempt(setter(("joint_radius_m", 10), 0.001), "joint_radius_m.index_tip", True)
        attempt(setter(("joint_radius_m", 10), 0.06), "joint_radius_m.index_tip", True)
        # the body measurements' human ranges ("## Body measurements"), edges included
        rows = re.findall(r"^\| `(\w+_m)` \| [^|]+ \| ([\d.]+) \| ([\d.]+)-([\d.]+) \|$", text,
                          re.M)
        if len(rows) != 5:
            fail(f"docs/body-model.md's measurement table: {len(rows)} rows read, want 5")
        for field, default, lo, hi in rows:
            if abs(getattr(m, field) - float(default)) > 1e-7:
                fail(f"default {field}: GK_BODY_MEASUREMENTS_INIT {getattr(m, field)}, docs {default}")
            for v, ok in ((float(lo), True), (float(hi), True), (float(lo) * 0.99, False),
                          (float(hi) * 1.01, False)):
                mm = capi.gk_body_measurements.new(**{field: v})
                r = lib.gk_device_set_body_measurements(dev, ctypes.byref(mm))
                msg = glovekit.last_error_message()
                if ok and r != 0:
                    fail(f"{field} = {v} m, inside the documented range {lo}-{hi}, refused: {msg}")
                if not ok and (r != capi.Result.ERROR_INVALID_ARGUMENT or field not in msg):
                    fail(f"{field} = {v} m, outside {lo}-{hi}: {r} ({msg!r})")
        lib.gk_device_set_body_measurements(dev, ctypes.byref(capi.gk_body_measurements.new()))
    finally:
        lib.gk_device_close(dev)


# --- gestures -----------------------------------------------------------------------------------

class HandBuilder:
    """A pose made from the docs alone: the right hand of the default geometry at the wrist
    position `wrist`, hand frame `r_hand`, fingers flexed about their frames' -X."""

    def __init__(self, capi, side=0):
        self.capi = capi
        self.g = doc_geometry()
        self.side = side
        self.r_hand = np.eye(3)
        self.wrist = np.array([0.18, 0.0, -0.565])
        self.flex = [[0.0, 0.0, 0.0] for _ in range(4)]
        self.abd = [0.0] * 4
        self.thumb_tip = None
        self.thumb_metacarpal_r = None
        self.valid = [1] * 28
        self.shoulder = None  # default: 0.565 m back along the hand's +Z from the wrist

    def pose(self, index=1, t_ns=0):
        c = self.capi
        pose = c.gk_hand_pose.new()
        pose.side = self.side
        pose.index = index
        pose.t_ns = t_ns
        pose.flags = 1
        mir = np.array([-1.0 if self.side == 0 else 1.0, 1.0, 1.0])
        joints = {}
        rh = self.r_hand
        w = self.wrist
        mid = w + rh @ (mir * self.g["mcp"][1])
        joints[1] = (w, rh)
        joints[0] = ((w + mid) / 2, rh)
        shoulder = w + rh @ np.array([0.0, 0.0, 0.565]) if self.shoulder is None else self.shoulder
        joints[26] = (shoulder, rh)
        joints[27] = (shoulder + rh @ np.array([0.0, 0.0, -0.3]), rh)
        s = 1.0 if self.side == 1 else -1.0
        for f in range(4):
            base = 6 + 5 * f
            r = rh @ ry(s * self.abd[f])
            joints[base] = (w + rh @ (mir * self.g["base"][f]), rh)
            pos = w + rh @ (mir * self.g["mcp"][f])
            for i in range(3):
                r = r @ rx(-self.flex[f][i])
                joints[base + 1 + i] = (pos, r)
                pos = pos + self.g["phalanx"][f][i] * r @ BONE
            joints[base + 4] = (pos, r)
        # the thumb straight along -Z from its CMC (docs/body-model.md), unless moved
        rt = rh if self.thumb_metacarpal_r is None else self.thumb_metacarpal_r
        pos = w + rh @ (mir * self.g["cmc"])
        for i in range(3):
            joints[2 + i] = (pos, rt)
            pos = pos + self.g["thumb"][i] * rt @ BONE
        joints[5] = (pos if self.thumb_tip is None else self.thumb_tip, rt)
        for j, (p, r) in joints.items():
            jp = pose.joints[j]
            jp.position_m[:] = [float(v) for v in p]
            jp.orientation[:] = [float(v) for v in quat(r)]
            jp.radius_m = self.g["radius"][j] if j < 26 else 0.04
            jp.valid = self.valid[j]
        return pose


def check_gestures(glovekit, capi):
    lib = capi.lib()
    events = []

    @capi.gk_gesture_callback
    def on_event(_tracker, event, _payload):
        e = event.contents
        events.append((int(e.kind), int(e.side), int(e.finger), int(e.index), int(e.t_ns),
                       float(e.strength)))

    tracker = ctypes.POINTER(capi.gk_gesture_tracker)()
    if lib.gk_gesture_tracker_create(ctypes.byref(tracker), None) != 0:
        fail("gk_gesture_tracker_create(NULL params) failed: " + glovekit.last_error_message())
        return
    lib.gk_gesture_tracker_set_callback(tracker, on_event, None)
    params = capi.gk_gesture_params.new()
    got = capi.gk_gesture_params.new()
    lib.gk_gesture_tracker_get_params(tracker, ctypes.byref(got))
    for name, _ in capi.gk_gesture_params._fields_[1:]:
        near(f"default {name} (docs/gestures.md)", np.ctypeslib.as_array(getattr(got, name))
             if not isinstance(getattr(got, name), float) else getattr(got, name),
             np.ctypeslib.as_array(getattr(params, name))
             if not isinstance(getattr(params, name), float) else getattr(params, name), 1e-6)
    out = capi.gk_hand_gestures.new()
    index = [0]

    def update(pose):
        index[0] += 1
        pose.index = index[0]
        pose.t_ns = 1_000_000_000 + index[0] * 10_000_000
        out.struct_size = ctypes.sizeof(out)
        r = lib.gk_gesture_tracker_update(tracker, ctypes.byref(out), ctypes.byref(pose))
        if r != 0:
            fail("gk_gesture_tracker_update: " + glovekit.last_error_message())
        return out

    for side in (1, 0):
        sname = ("left", "right")[side]
        lib.gk_gesture_tracker_reset(tracker)
        events.clear()
        hb = HandBuilder(capi, side)
        open_pose = update(hb.pose())
        if not open_pose.flags & capi.GestureFlag.COMPUTED:
            fail(f"{sname}: an open hand's gestures are not flagged COMPUTED")
        near(f"{sname} open hand: curl of the 5 digits", open_pose.curl[:], [0] * 5, 1e-3)
        near(f"{sname} open hand: splay of the long fingers (fingers together)",
             open_pose.splay[1:], [0] * 4, 1e-3)
        near(f"{sname} open hand: grab strength", open_pose.grab_strength, 0, 1e-4)
        # the pinch: the thumb tip placed along the index tip's +Y (above its nail) at a known
        # surface gap; the gap is centre distance less both tip radii.
        index_tip = np.array(hb.pose().joints[10].position_m[:])
        r_sum = hb.g["radius"][5] + hb.g["radius"][10]

        def pinch_at(gap_m):
            hb.thumb_tip = index_tip + np.array([0.0, gap_m + r_sum, 0.0])
            return update(hb.pose())

        for gap in (0.060, 0.045, 0.030, 0.010, 0.0, -0.004):
            res = pinch_at(gap)
            near(f"{sname} pinch_gap_m[index] for a {gap * 1000:.0f} mm gap", res.pinch_gap_m[0],
                 gap, 1e-5)
            want = min(1.0, max(0.0, (0.045 - gap) / (0.045 - 0.010)))
            near(f"{sname} pinch_strength[index] at a {gap * 1000:.0f} mm gap",
                 res.pinch_strength[0], want, 1e-4)
        lib.gk_gesture_tracker_reset(tracker)
        events.clear()
        # hysteresis: begin at 0.85 (gap 15.25 mm), end at 0.60 (gap 24 mm)
        sequence = [(0.030, 0), (0.0160, 0), (0.0150, 1), (0.0200, 1), (0.0235, 1), (0.0245, 0),
                    (0.0200, 0), (0.0150, 1)]
        for gap, pinching in sequence:
            res = pinch_at(gap)
            state = bool(res.flags & capi.GestureFlag.INDEX_PINCHING)
            if state != bool(pinching):
                fail(f"{sname}: at a {gap * 1000:.2f} mm gap (strength "
                     f"{res.pinch_strength[0]:.3f}) after the gaps before it, INDEX_PINCHING is "
                     f"{state}; docs/gestures.md: begins at strength 0.85 (15 mm), ends at 0.60 "
                     "(24 mm)")
        kinds = [(e[0], e[1], e[2]) for e in events]
        want = [(0, side, 0), (1, side, 0), (0, side, 0)]
        if kinds != want:
            fail(f"{sname}: pinch events (kind, side, finger) {kinds}, want {want}")
        elif events[0][3] != index[0] - 5 or events[0][4] != 1_000_000_000 + events[0][3] * 10_000_000:
            fail(f"{sname}: the begin event's index/t_ns {events[0][3:5]} are not the crossing "
                 "pose's")
        elif not (0.85 <= events[0][5] <= 1.0 and events[1][5] <= 0.60):
            fail(f"{sname}: events carry strengths {[e[5] for e in events]}: a begin must carry "
                 ">= 0.85 and an end <= 0.60")
        # set_params keeps the states and applies from the next pose: a lower end threshold
        # keeps the pinch begun above through a gap that ended it before
        lower = capi.gk_gesture_params.new(pinch_end_strength=0.3)
        lib.gk_gesture_tracker_set_params(tracker, ctypes.byref(lower))
        n_events = len(events)
        res = pinch_at(0.0245)
        if not res.flags & capi.GestureFlag.INDEX_PINCHING or len(events) != n_events:
            fail(f"{sname}: after set_params(pinch_end_strength 0.3) a 24.5 mm gap ended the "
                 "pinch or made an event (docs: the states are kept, the new thresholds apply)")
        lib.gk_gesture_tracker_set_params(tracker, ctypes.byref(capi.gk_gesture_params.new()))
        # reset forgets the states without events
        lib.gk_gesture_tracker_reset(tracker)
        res = pinch_at(0.040)
        if res.flags & capi.GestureFlag.INDEX_PINCHING or len(events) != n_events:
            fail(f"{sname}: after gk_gesture_tracker_reset() the pinch still held or an event "
                 "came (docs: reset forgets the states without events)")
        res = pinch_at(0.0150)
        # an invalid tip: the pinch is invalid, 0, and holds its state
        hb.valid[5] = 0
        res = pinch_at(0.040)
        hb.valid[5] = 1
        if res.pinch_valid & 1 or res.pinch_strength[0] != 0:
            fail(f"{sname}: with the thumb tip invalid pinch_valid bit 0 is "
                 f"{res.pinch_valid & 1} and the strength {res.pinch_strength[0]} (docs: 0)")
        if not res.flags & capi.GestureFlag.INDEX_PINCHING:
            fail(f"{sname}: an invalid frame ended the pinch (docs: it holds its state)")
        hb.thumb_tip = None
        lib.gk_gesture_tracker_reset(tracker)
        events.clear()
        # validity: curl and splay need the digit's joints and the palm; the grab all four
        # fingers; an invalid grab holds its state
        hb.valid[0] = 0
        res = update(hb.pose())
        hb.valid[0] = 1
        if res.digit_valid != 0:
            fail(f"{sname}: with the palm invalid digit_valid is {res.digit_valid:#x} (docs: 0)")
        hb.valid[13] = 0  # middle intermediate
        res = update(hb.pose())
        hb.valid[13] = 1
        if res.digit_valid != 0b11011:
            fail(f"{sname}: with the middle PIP invalid digit_valid is {res.digit_valid:#07b}, "
                 "want only the middle's bit clear")
        if res.curl[2] != 0:
            fail(f"{sname}: an invalid curl is {res.curl[2]} (docs: 0)")

        # curl: the sum of MCP, PIP, DIP flexions over 90 + 100 + 70 deg; hyperextension 0
        hb.flex[0] = [math.radians(45), math.radians(50), math.radians(35)]
        res = update(hb.pose())
        near(f"{sname} index curl at half of each full flexion", res.curl[1],
             (45 + 50 + 35) / (math.degrees(1.57) + math.degrees(1.75) + math.degrees(1.22)),
             2e-3)
        hb.flex[0] = [math.radians(-20), math.radians(50), 0.0]
        res = update(hb.pose())
        near(f"{sname} index curl with the MCP hyperextended 20 deg (counts 0)", res.curl[1],
             50 / (math.degrees(1.57) + math.degrees(1.75) + math.degrees(1.22)), 2e-3)
        hb.flex[0] = [0.0, 0.0, 0.0]
        # grab: mean curl 0.30 -> 0, 0.70 -> 1; begin 0.85, end 0.50
        full = np.array([1.57, 1.75, 1.22])
        events.clear()
        for mean_curl, grabbing in ((0.2, 0), (0.5, 0), (0.65, 1), (0.2, 1), (0.55, 1),
                                    (0.49, 0)):
            for f in range(4):
                hb.flex[f] = list(full * mean_curl)
            if mean_curl == 0.2 and grabbing:
                # an open hand seen with the little DIP invalid: the grab is invalid (0) and
                # holds its state
                hb.valid[24] = 0
                res = update(hb.pose())
                hb.valid[24] = 1
                if res.grab_strength != 0 or not res.flags & capi.GestureFlag.GRABBING:
                    fail(f"{sname}: an invalid grab gave strength {res.grab_strength} and "
                         f"GRABBING {bool(res.flags & capi.GestureFlag.GRABBING)} (docs: 0, held)")
                continue
            res = update(hb.pose())
            near(f"{sname} grab strength at mean curl {mean_curl}", res.grab_strength,
                 min(1, max(0, (mean_curl - 0.3) / 0.4)), 2e-3)
            if bool(res.flags & capi.GestureFlag.GRABBING) != bool(grabbing):
                fail(f"{sname}: GRABBING is {not grabbing} at grab strength "
                     f"{res.grab_strength:.3f} (docs: begins at 0.85, ends at 0.50)")
        kinds = [e[0] for e in events if e[0] >= 2]
        if kinds != [2, 3]:
            fail(f"{sname}: grab events {kinds}, want [GRAB_BEGIN, GRAB_END]")
        for f in range(4):
            hb.flex[f] = [0.0, 0.0, 0.0]
        # splay: the index's proximal bone turned 10 deg radially (towards the thumb) in the
        # palm plane: index-middle angle 10 deg -> splay[1] = 10/20.
        hb.abd[0] = math.radians(10)
        res = update(hb.pose())
        near(f"{sname} index splay at 10 deg from the middle finger", res.splay[1], 0.5, 2e-3)
        # a flexed finger spreads in the plane of the hand: flexion changes no splay
        hb.flex[0] = [math.radians(60), 0.0, 0.0]
        res = update(hb.pose())
        near(f"{sname} index splay at 10 deg, MCP flexed 60 deg", res.splay[1], 0.5, 2e-3)
        hb.abd[0] = 0.0
        hb.flex[0] = [0.0, 0.0, 0.0]
        # the neighbours: the little finger 10 deg ulnar (forward abduction -10) spreads
        # ring-little and little-ring; the middle 10 deg radial index-middle and middle-ring
        for f, deg, want in ((3, -10, [0, 0, 0, 0.5, 0.5]), (1, 10, [0, 0.5, 0.5, 0, 0])):
            hb.abd[f] = math.radians(deg)
            res = update(hb.pose())
            near(f"{sname} splay[1..4] with finger {f} abducted {deg} deg", res.splay[1:],
                 want[1:], 2e-3)
            hb.abd[f] = 0.0
        # the thumb's splay: its metacarpal turned radially in the palm plane, 0 at 11.46 deg
        # (0.20 rad), 1 at 51.57 deg (0.90 rad)
        s_ = 1.0 if side == 1 else -1.0
        for deg in (5.0, 30.0, 45.0, 60.0):
            hb.thumb_metacarpal_r = hb.r_hand @ ry(s_ * math.radians(deg))
            res = update(hb.pose())
            near(f"{sname} thumb splay at {deg:g} deg from the index metacarpal", res.splay[0],
                 min(1.0, max(0.0, (math.radians(deg) - 0.20) / 0.70)), 2e-3)
        hb.thumb_metacarpal_r = None
        # aim: origin midway between the thumb's and index's proximal joints, -Z along the ray
        # from the shoulder through it, +Y near body up
        pose = hb.pose()
        res = update(pose)
        p = lambda j: np.array(pose.joints[j].position_m[:])
        origin = (p(3) + p(7)) / 2
        near(f"{sname} aim origin (midway between thumb and index proximal joints)",
             res.aim.position_m[:], origin, 1e-5)
        ray = origin - p(26)
        ray /= np.linalg.norm(ray)
        r_aim = rot(res.aim.orientation[:])
        near(f"{sname} aim -Z along the shoulder-to-origin ray", r_aim @ BONE, ray, 1e-4)
        up = np.array([0.0, 1.0, 0.0])
        y_want = up - ray * (up @ ray)
        y_want /= np.linalg.norm(y_want)
        near(f"{sname} aim +Y as near body up as the ray allows", r_aim[:, 1], y_want, 1e-4)
        if not res.flags & capi.GestureFlag.AIM_VALID or not res.aim.valid:
            fail(f"{sname}: the aim of a fully valid pose is not valid")
        hb.valid[26] = 0
        res = update(hb.pose())
        hb.valid[26] = 1
        if res.flags & capi.GestureFlag.AIM_VALID:
            fail(f"{sname}: the aim is valid without the shoulder (docs: needs it)")
        if res.side != side or res.index != index[0] or res.t_ns != 1_000_000_000 + index[0] * 10_000_000:
            fail(f"{sname}: gk_hand_gestures side/index/t_ns {res.side}/{res.index}/{res.t_ns} are "
                 "not the pose's")
        # the arm hanging (hand pointing down, palm facing +X or -X): the ray from the shoulder
        # is vertical, so +Y is the palm's +Y
        hb.r_hand = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]])  # N-pose, right
        if side == 0:
            hb.r_hand = np.array([[0.0, -1.0, 0.0], [0.0, 0.0, 1.0], [-1.0, 0.0, 0.0]])
        pose = hb.pose()
        res = update(pose)
        p = lambda j: np.array(pose.joints[j].position_m[:])
        ray = (p(3) + p(7)) / 2 - p(26)
        ray /= np.linalg.norm(ray)
        tilt = math.degrees(math.acos(min(1.0, abs(ray[1]))))
        r_aim = rot(res.aim.orientation[:])
        palm_y = rot(pose.joints[0].orientation[:])[:, 1]
        y_want = palm_y - ray * (palm_y @ ray)
        y_want /= np.linalg.norm(y_want)
        if tilt >= 11:
            fail(f"{sname}: the hanging-arm aim ray is {tilt:.1f} deg from vertical; the test "
                 "wants it within 11")
        near(f"{sname} aim +Y with a vertical ray ({tilt:.1f} deg off): the palm's +Y",
             r_aim[:, 1], y_want, 1e-3)
        near(f"{sname} aim -Z along a vertical ray", r_aim @ BONE, ray, 1e-4)
        # the edge: |cos| > 0.98 (11.48 deg) takes the palm's +Y, beyond it the body's up
        for tilt_deg, palm in ((11.3, True), (11.7, False)):
            t = math.radians(tilt_deg)
            hb.shoulder = origin_n = (p(3) + p(7)) / 2
            hb.shoulder = origin_n + 0.5 * np.array([0.0, math.cos(t), math.sin(t)])
            pose = hb.pose()
            res = update(pose)
            ray = -np.array([0.0, math.cos(t), math.sin(t)])
            up = palm_y if palm else np.array([0.0, 1.0, 0.0])
            y_want = up - ray * (up @ ray)
            y_want /= np.linalg.norm(y_want)
            near(f"{sname} aim +Y with the ray {tilt_deg} deg from vertical "
                 f"({'the palm' if palm else 'the body'}'s up)", rot(res.aim.orientation[:])[:, 1],
                 y_want, 1e-3)
        hb.shoulder = None
        hb.r_hand = np.eye(3)
    # the two sides' states are separate; out_gestures may be NULL; a non-unit orientation
    # makes its joint invalid; a value that is not finite is refused, nothing written
    lib.gk_gesture_tracker_reset(tracker)
    events.clear()
    left, right = HandBuilder(capi, 0), HandBuilder(capi, 1)
    tip = np.array(left.pose().joints[10].position_m[:])
    left.thumb_tip = tip + np.array([0.0, 0.005 + left.g["radius"][5] + left.g["radius"][10],
                                     0.0])
    if lib.gk_gesture_tracker_update(tracker, None, ctypes.byref(left.pose())) != 0:
        fail("gk_gesture_tracker_update(out_gestures NULL) refused: " +
             glovekit.last_error_message())
    begun = [e for e in events if e[0] == 0 and e[1] == 0 and e[2] == 0]
    res = update(right.pose())
    if not begun or res.flags & 0x3C or any(e[1] == 1 for e in events):
        fail(f"a left pinch ({len(begun)} begin events) leaked into the right side: right flags "
             f"{res.flags:#x}, events {events}")
    res = update(left.pose())
    if not res.flags & capi.GestureFlag.INDEX_PINCHING:
        fail("the left pinch did not survive a right pose (docs: states per side)")
    bad = left.pose()
    bad.joints[12].orientation[:] = [0.5, 0.0, 0.0, 0.0]  # middle proximal, |q| = 0.5
    res = update(bad)
    if res.digit_valid >> 2 & 1:
        fail("a middle proximal joint with |q| = 0.5 left the middle finger's curl valid")
    for label, edit in (("a NaN position", lambda p: p.joints[12].position_m.__setitem__(
                            0, float("nan"))),
                        ("an infinite radius of an invalid joint",
                         lambda p: (p.joints[13].__setattr__("radius_m", float("inf")),
                                    p.joints[13].__setattr__("valid", 0)))):
        bad = left.pose()
        edit(bad)
        out.struct_size = ctypes.sizeof(out)
        out.index = 4242
        r = lib.gk_gesture_tracker_update(tracker, ctypes.byref(out), ctypes.byref(bad))
        if r != capi.Result.ERROR_INVALID_ARGUMENT or out.index != 4242:
            fail(f"gk_gesture_tracker_update with {label}: {r}, out.index {out.index} (header: "
                 "GK_ERROR_INVALID_ARGUMENT, nothing written)")

    # "## Thresholds": each refusal names the field and keeps the old thresholds; the edges of
    # each range are accepted.
    def try_params(what, field, value, want_ok):
        p = capi.gk_gesture_params.new()
        obj, key = p, field
        if isinstance(field, tuple):
            obj = getattr(p, field[0])
            for k in field[1:-1]:
                obj = obj[k]
            key = field[-1]
            obj[key] = value
        else:
            setattr(p, field, value)
        r = lib.gk_gesture_tracker_set_params(tracker, ctypes.byref(p))
        msg = glovekit.last_error_message()
        name = field if isinstance(field, str) else field[0]
        if want_ok and r != 0:
            fail(f"gk_gesture_tracker_set_params refused {what}, which docs/gestures.md allows: "
                 f"{msg}")
        if not want_ok:
            kept = capi.gk_gesture_params.new()
            lib.gk_gesture_tracker_get_params(tracker, ctypes.byref(kept))
            if r != capi.Result.ERROR_INVALID_ARGUMENT or name not in msg:
                fail(f"gk_gesture_tracker_set_params({what}) gave {r} ({msg!r}); docs/gestures.md:"
                     " refused with a message naming the field")
            elif abs(kept.pinch_open_gap_m - 0.045) > 1e-7 or abs(kept.grab_end_strength - 0.5) > 1e-7:
                fail(f"gk_gesture_tracker_set_params({what}): the old thresholds were not kept")
        lib.gk_gesture_tracker_set_params(tracker, ctypes.byref(capi.gk_gesture_params.new()))

    try_params("pinch_open_gap_m NaN", "pinch_open_gap_m", float("nan"), False)
    try_params("pinch_closed_gap_m = open", "pinch_closed_gap_m", 0.045, False)
    try_params("pinch_open_gap_m 0.2", "pinch_open_gap_m", 0.2, True)
    try_params("pinch_open_gap_m 0.21", "pinch_open_gap_m", 0.21, False)
    try_params("pinch_closed_gap_m -0.05", "pinch_closed_gap_m", -0.05, True)
    try_params("pinch_closed_gap_m -0.06", "pinch_closed_gap_m", -0.06, False)
    try_params("pinch_end_strength = begin", "pinch_end_strength", 0.85, False)
    try_params("pinch_begin_strength 1.1", "pinch_begin_strength", 1.1, False)
    try_params("pinch_end_strength -0.1", "pinch_end_strength", -0.1, False)
    try_params("grab_end_strength = begin", "grab_end_strength", 0.85, False)
    try_params("grab_open_curl = closed", "grab_open_curl", 0.70, False)
    try_params("finger_curl_full_rad 0.09", ("finger_curl_full_rad", 2, 1), 0.09, False)
    try_params("finger_curl_full_rad 3.0", ("finger_curl_full_rad", 2, 1), 3.0, True)
    try_params("thumb_curl_full_rad 3.1", ("thumb_curl_full_rad", 0), 3.1, False)
    try_params("finger_splay_full_rad 1.5", "finger_splay_full_rad", 1.5, True)
    try_params("finger_splay_full_rad 1.6", "finger_splay_full_rad", 1.6, False)
    try_params("thumb_splay_zero_rad -0.01", "thumb_splay_zero_rad", -0.01, False)
    try_params("thumb_splay_zero_rad = full", "thumb_splay_zero_rad", 0.90, False)
    try_params("thumb_splay_full_rad 3.0", "thumb_splay_full_rad", 3.0, True)
    try_params("thumb_splay_full_rad 3.1", "thumb_splay_full_rad", 3.1, False)
    lib.gk_gesture_tracker_destroy(tracker)


# --- engine -------------------------------------------------------------------------------------

def check_engine(glovekit, capi):
    """The solved poses of a calibrated sim:// (gk_device_get_latest_pose / the pose callback) are
    in the frame the truth is, the one check_frames held to the docs: the same body frame, joint
    order, frames and units. docs/gestures.md: "the solved fingertips of the engine are within
    about 5 mm of the truth"."""
    from glovekit.sim import Simulator
    uri = "sim://?realtime=0&seed=1"
    got = {glovekit.Side.LEFT: {}, glovekit.Side.RIGHT: {}}
    with glovekit.open(uri) as d:
        if not d.calibrate(glovekit.CalibrationKind.POSE, timeout_s=60).ok:
            fail("the pose calibration of sim:// failed")
            return
        d.on_pose(lambda p: got[p.side].__setitem__(p.index, p))
        for side in got:
            first = d.wait_pose(side, timeout_s=20)
            d.wait_pose(side, after_index=first.index + 3000, timeout_s=30)
        d.stop()
        d.on_pose(None)
    with Simulator(uri) as sim:
        for side, poses in got.items():
            name = side.name.lower()
            pos, ori = [], []
            for k in range(1, max(poses) + 1):
                truth = sim.next_frame(side)[1]
                p = poses.get(k)
                if p is None:
                    continue
                pos.append(np.linalg.norm(p.positions_m - truth.positions_m, axis=1))
                dots = np.abs(np.sum(p.orientations * truth.orientations, axis=1)).clip(0, 1)
                ori.append(np.degrees(2 * np.arccos(dots)))
            pos_rms = np.sqrt((np.array(pos) ** 2).mean(0)) * 1000
            ori_rms = np.sqrt((np.array(ori) ** 2).mean(0))
            tips = pos_rms[[5, 10, 15, 20, 25]]
            print(f"{name}: {len(pos)} solved poses against the truth: fingertips RMS "
                  f"{[round(float(v), 1) for v in tips]} mm, joints worst RMS {pos_rms.max():.1f} mm, "
                  f"{ori_rms.max():.2f} deg")
            if len(pos) < 2000:
                fail(f"{name}: only {len(pos)} solved poses to compare")
            if tips.max() > 6.0 or ori_rms.max() > 2.0:
                fail(f"{name}: solved poses off the truth by fingertip RMS {tips.max():.1f} mm, "
                     f"orientation RMS {ori_rms.max():.2f} deg: not the documented frames, or "
                     "not the documented 5 mm")


# --- lengths ------------------------------------------------------------------------------------

def check_lengths(glovekit, capi):
    """docs/body-model.md "Setting them": gk_device_set_body_measurements() rebuilds both sides
    and replaces both hands' geometry by the defaults of the new measurements; then
    gk_device_set_hand_geometry() sets one hand. The lengths set where the joints are and the
    radii, not the joint angles; the palm joint sits halfway between the wrist and the middle
    MCP of the set geometry."""
    J = capi.Joint
    m = glovekit.BodyMeasurements(hand_length_m=0.20, hand_width_m=0.09, forearm_length_m=0.28,
                                  upper_arm_length_m=0.32, shoulder_width_m=0.40)
    with glovekit.open("sim://?realtime=0&seed=2") as d:
        if not d.calibrate(glovekit.CalibrationKind.POSE, timeout_s=60).ok:
            fail("the pose calibration of sim:// failed")
            return
        d.body_measurements = m
        scaled = glovekit.HandGeometry.from_measurements(m)
        mine = glovekit.HandGeometry.from_measurements(m)
        mine.finger_phalanx_length_m[0] = [0.055, 0.030, 0.024]
        mine.finger_mcp_m[1] = [-0.01, 0.004, -0.095]
        mine.joint_radius_m[J.INDEX_TIP] = 0.0105
        d.set_hand_geometry(glovekit.Side.RIGHT, mine)
        for side, g in ((glovekit.Side.LEFT, scaled), (glovekit.Side.RIGHT, mine)):
            name = side.name.lower()
            back = d.hand_geometry(side)
            near(f"{name}: gk_device_get_hand_geometry reads back what was set",
                 back.finger_phalanx_length_m, g.finger_phalanx_length_m, 1e-7)
            last = d.wait_pose(side, timeout_s=10)
            pose = d.wait_pose(side, after_index=last.index + 5, timeout_s=10)
            p = pose.positions_m
            q = pose.orientations
            sign = -1 if side == glovekit.Side.LEFT else 1
            near(f"{name}: shoulder at +-shoulder_width_m/2", p[J.SHOULDER],
                 [sign * m.shoulder_width_m / 2, 0, 0], 1e-6)
            near(f"{name}: |elbow - shoulder| = upper_arm_length_m",
                 np.linalg.norm(p[J.ELBOW] - p[J.SHOULDER]), m.upper_arm_length_m, 1e-5)
            near(f"{name}: |wrist - elbow| = forearm_length_m",
                 np.linalg.norm(p[J.WRIST] - p[J.ELBOW]), m.forearm_length_m, 1e-5)
            for f in range(4):
                for k in range(3):
                    a, b = 7 + 5 * f + k, 8 + 5 * f + k
                    near(f"{name}: {FINGERS[f]} phalanx {k} in the pose",
                         np.linalg.norm(p[b] - p[a]), g.finger_phalanx_length_m[f][k], 1e-5)
            mirror = np.array([sign, 1.0, 1.0])
            mid = p[J.WRIST] + rot(q[J.WRIST]) @ (mirror * g.finger_mcp_m[1])
            near(f"{name}: middle MCP (the proximal joint) at the set point", p[J.MIDDLE_PROXIMAL],
                 mid, 1e-5)
            near(f"{name}: palm halfway between the wrist and the set middle MCP", p[J.PALM],
                 (p[J.WRIST] + mid) / 2, 1e-5)
            near(f"{name}: the pose's radii are the set geometry's", pose.radii_m[:26],
                 g.joint_radius_m, 1e-6)
        # new measurements replace the hand someone set
        d.body_measurements = glovekit.BodyMeasurements()
        near("set_body_measurements replaced the right hand's geometry",
             d.hand_geometry(glovekit.Side.RIGHT).finger_phalanx_length_m,
             glovekit.HandGeometry.from_measurements().finger_phalanx_length_m, 1e-7)

    # "Saved with the calibration": gk_calibration_save() stores the lengths in use with the pose
    # calibration; installing it (at open, or a load) restores the measurements and that side's
    # set geometry, and the other hand, at its defaults, follows the new measurements
    import tempfile
    with tempfile.TemporaryDirectory() as store:
        mine = glovekit.HandGeometry.from_measurements(m)
        mine.finger_phalanx_length_m[0] = [0.055, 0.030, 0.024]
        with glovekit.open("sim://?realtime=0&seed=5") as d:
            d.body_measurements = m
            d.set_hand_geometry(glovekit.Side.RIGHT, mine)
            if not d.calibrate(glovekit.CalibrationKind.POSE, timeout_s=60).ok:
                fail("the pose calibration of sim:// failed")
                return
            d.calibration_save(store)
        for how in ("at open", "by gk_calibration_load"):
            old_dir = os.environ.get("GLOVEKIT_CONFIG_DIR")
            empty = tempfile.mkdtemp(dir=store)
            os.environ["GLOVEKIT_CONFIG_DIR"] = store if how == "at open" else empty
            try:
                with glovekit.open("sim://?realtime=0&seed=5") as d:
                    if how != "at open":
                        d.calibration_load(store)
                    got = d.body_measurements
                    near(f"body measurements restored {how}",
                         [got.hand_length_m, got.upper_arm_length_m, got.shoulder_width_m],
                         [m.hand_length_m, m.upper_arm_length_m, m.shoulder_width_m], 1e-6)
                    near(f"the right hand's set geometry restored {how}",
                         d.hand_geometry(glovekit.Side.RIGHT).finger_phalanx_length_m,
                         mine.finger_phalanx_length_m, 1e-7)
                    near(f"the left hand (defaults) follows the restored measurements {how}",
                         d.hand_geometry(glovekit.Side.LEFT).finger_phalanx_length_m,
                         glovekit.HandGeometry.from_measurements(m).finger_phalanx_length_m, 1e-7)
            finally:
                if old_dir is None:
                    os.environ.pop("GLOVEKIT_CONFIG_DIR", None)
                else:
                    os.environ["GLOVEKIT_CONFIG_DIR"] = old_dir

    # "the lengths do not change the joint angles it reports": the same stream solved with the
    # default and with other measurements gives the same angles and orientations, frame by frame
    # Each stream is 4000 frames long and every pose of it is kept, from the calibration's end
    # (which frame that is depends on how fast the machine polled it) to the last frame, so the
    # two runs share the frames from the later calibration's end on: about 3000.
    last_frame = 4000

    def solve(measurements):
        got = {}
        with glovekit.open(f"sim://?realtime=0&seed=2&side=right&frames={last_frame}") as d:
            if measurements is not None:
                d.body_measurements = measurements
            d.on_pose(lambda p: got.__setitem__(p.index, p))
            if not d.calibrate(glovekit.CalibrationKind.POSE, timeout_s=60).ok:
                fail("the pose calibration of sim:// failed")
                return got
            deadline = time.monotonic() + 60
            while max(got, default=0) < last_frame and time.monotonic() < deadline:
                time.sleep(0.01)
            d.stop()
            d.on_pose(None)
        return got

    a, b = solve(None), solve(m)
    common = sorted(set(a) & set(b))
    if len(common) < 500:
        fail(f"only {len(common)} frames solved by both devices")
    else:
        angles = max(float(np.abs(a[k].joint_angles_rad - b[k].joint_angles_rad).max())
                     for k in common)
        turns = max(float(np.abs(a[k].orientations - b[k].orientations).max()) for k in common)
        print(f"{len(common)} frames solved with two sets of measurements: angles differ by "
              f"{angles} rad, orientations by {turns}")
        if angles > 1e-6 or turns > 1e-6:
            fail(f"other body measurements changed the solved angles by {angles} rad and the "
                 f"orientations by {turns} (docs/body-model.md: they do not)")


# --- missing ------------------------------------------------------------------------------------

def check_missing(glovekit, capi):
    """docs/joint-angles.md "A unit that is not measured" and gk_hand_pose's field docs: a missing
    distal unit's DIP follows its PIP (2/3), its bits are clear, its joints not valid."""
    J, S = capi.Joint, capi.Segment
    with glovekit.open("sim://?realtime=0&seed=1&side=right&missing=index_distal") as d:
        if not d.calibrate(glovekit.CalibrationKind.POSE, timeout_s=60).ok:
            fail("the pose calibration of sim:// without its index distal unit failed")
            return
        poses = []
        d.on_pose(poses.append)
        first = d.wait_pose(glovekit.Side.RIGHT, timeout_s=10)
        d.wait_pose(glovekit.Side.RIGHT, after_index=first.index + 500, timeout_s=20)
        d.stop()
        d.on_pose(None)
    flexed = 0
    for p in poses:
        if p.measured_units >> S.INDEX_DISTAL & 1 or not p.measured_units >> S.INDEX_INTERMEDIATE & 1:
            fail(f"pose {p.index}: measured_units {p.measured_units:#x}: the index distal unit "
                 "is missing, the intermediate is not")
            break
        if p.dof_valid >> 14 & 1 or not p.dof_valid >> 13 & 1:
            fail(f"pose {p.index}: dof_valid {p.dof_valid:#x}: index_dip_flexion (14) must be "
                 "clear, index_pip_flexion (13) set")
            break
        want_valid = np.ones(28, bool)
        want_valid[[J.INDEX_DISTAL, J.INDEX_TIP]] = False
        if not np.array_equal(p.valid, want_valid) or p.flags & 1:
            fail(f"pose {p.index}: valid joints {p.valid.astype(int).tolist()}, flags "
                 f"{p.flags:#x}: only index_distal and index_tip invalid, no ALL_VALID")
            break
        near(f"pose {p.index}: index DIP = 2/3 index PIP", p.joint_angles_rad[14],
             p.joint_angles_rad[13] * 2 / 3, 1e-5)
        flexed += abs(p.joint_angles_rad[13]) > 0.2
    if flexed < 20:
        fail(f"only {flexed} poses flexed the index PIP past 0.2 rad")
    print(f"{len(poses)} poses without the index distal unit, {flexed} with the PIP flexed")
    # docs/frames.md: a joint is valid when its unit and every one before it were measured
    for missing, invalid in (("hand", range(26)), ("index_intermediate", (8, 9, 10))):
        with glovekit.open(f"sim://?realtime=0&seed=1&side=right&missing={missing}") as d:
            if not d.calibrate(glovekit.CalibrationKind.POSE, timeout_s=60).ok:
                fail(f"the pose calibration of sim:// without {missing} failed")
                continue
            first = d.wait_pose(glovekit.Side.RIGHT, timeout_s=10)
            pose = d.wait_pose(glovekit.Side.RIGHT, after_index=first.index + 50, timeout_s=10)
        want = np.ones(28, bool)
        want[list(invalid)] = False
        if not np.array_equal(pose.valid, want):
            fail(f"without the {missing} unit the valid joints are "
                 f"{pose.valid.astype(int).tolist()}, docs/frames.md gives "
                 f"{want.astype(int).tolist()}")


# --- pose_at ------------------------------------------------------------------------------------

def qmul(a, b):
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return np.array([aw * bw - ax * bx - ay * by - az * bz, aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx, aw * bz + ax * by - ay * bx + az * bw])


def qexp(v):
    """Exp of a rotation vector (axis times angle) as (w, x, y, z)."""
    a = float(np.linalg.norm(v))
    if a < 1e-12:
        return np.array([1.0, 0.0, 0.0, 0.0])
    return np.concatenate([[math.cos(a / 2)], np.asarray(v) / a * math.sin(a / 2)])


def slerp(a, b, u):
    a, b = np.asarray(a, float), np.asarray(b, float)
    d = float(a @ b)
    if d < 0:
        b, d = -b, -d
    if d > 0.9995:
        q = a + u * (b - a)
        return q / np.linalg.norm(q)
    th = math.acos(d)
    return (math.sin((1 - u) * th) * a + math.sin(u * th) * b) / math.sin(th)


def qnear(what, got, want, tol):
    err = min(float(np.abs(np.asarray(got) - want).max()),
              float(np.abs(np.asarray(got) + want).max()))
    if err > tol:
        fail(f"{what}: q {np.round(got, 5).tolist()}, the docs give {np.round(want, 5).tolist()}")
    return err


def check_pose_at(glovekit, capi):
    """docs/pose.md "What comes back" and "How" against gk_device_get_pose_at."""
    Res = capi.Result
    with glovekit.open("sim://?realtime=0&side=right&seed=4") as d:
        side = glovekit.Side.RIGHT

        def refused(t_ns):
            try:
                d.pose_at(side, t_ns)
            except glovekit.GloveKitError as e:
                return e.result, str(e)
            return None, ""

        r, _ = refused(glovekit.now_ns())
        if r != Res.ERROR_BAD_STATE:
            fail(f"no pose calibration: {r}, docs/pose.md: GK_ERROR_BAD_STATE")
        if not d.calibrate(glovekit.CalibrationKind.POSE, timeout_s=60).ok:
            fail("the pose calibration of sim:// failed")
            return
        kept = []
        d.on_pose(kept.append)
        first = d.wait_pose(side, timeout_s=20)
        d.wait_pose(side, after_index=first.index + 300, timeout_s=20)
        d.stop()
        d.on_pose(None)
        newest = d.latest_pose(side)
        kept = [p for p in kept if p.index <= newest.index][-128:]
        if kept[-1].index != newest.index or len(kept) < 128 or \
                kept[0].index != newest.index - 127:
            fail(f"the pose callback did not see the last 128 frames ({len(kept)})")
            return
        parents = [glovekit.joint_parent(j) for j in range(28)]
        parents = [-1 if p is None else int(p) for p in parents]

        # a kept frame's own time: that pose, unchanged, no flag, prediction 0
        frame = kept[-10]
        pose, vel = d.pose_at(side, frame.t_ns)
        if pose.index != frame.index or pose.flags & (4 | 8) or vel.prediction_ns != 0 or \
                vel.frame_t_ns != (frame.t_ns, frame.t_ns):
            fail(f"pose_at(a kept frame's t_ns): index {pose.index} (want {frame.index}), flags "
                 f"{pose.flags:#x}, prediction {vel.prediction_ns}, frames {vel.frame_t_ns}")
        near("pose_at(a kept frame's t_ns): positions unchanged", pose.positions_m,
             frame.positions_m, 0)
        # v_joint = v_parent + omega_parent x (p_joint - p_parent), from the shoulder
        worst = 0.0
        for j in range(28):
            pj = parents[j]
            if pj < 0 or not (vel.valid[j] and vel.valid[pj]):
                continue
            want = vel.linear_m_s[pj] + np.cross(vel.angular_rad_s[pj],
                                                 pose.positions_m[j] - pose.positions_m[pj])
            worst = max(worst, float(np.abs(vel.linear_m_s[j] - want).max()))
        if worst > 1e-3:
            fail(f"linear velocities do not follow v_parent + omega_parent x r: off by {worst} m/s")

        # between two kept frames: INTERPOLATED, t_ns the time asked for, the newer frame's index,
        # orientations slerped, angles linear, bones keep their lengths
        a, b = kept[-20], kept[-19]
        u = 0.3
        t = a.t_ns + int(round(u * (b.t_ns - a.t_ns)))
        u = (t - a.t_ns) / (b.t_ns - a.t_ns)
        pose, vel = d.pose_at(side, t)
        if not pose.flags & 4 or pose.t_ns != t or pose.index != b.index or \
                vel.frame_t_ns != (a.t_ns, b.t_ns):
            fail(f"pose_at(between two frames): flags {pose.flags:#x}, t_ns {pose.t_ns} (asked "
                 f"{t}), index {pose.index} (newer {b.index}), frames {vel.frame_t_ns}")
        for field in ("device_time_us", "measured_units", "dof_valid", "dof_at_limit",
                      "dof_beyond_limit"):
            if getattr(pose, field) != getattr(b, field):
                fail(f"pose_at(between two frames): {field} {getattr(pose, field)} is not the newer "
                     f"frame's {getattr(b, field)}")
        if not np.array_equal(pose.valid, a.valid & b.valid):
            fail("pose_at(between two frames): a joint is valid only when valid in both frames")
        for j in range(28):
            qnear(f"interpolated {glovekit.joint_name(j)} = slerp of the two frames",
                  pose.orientations[j], slerp(a.orientations[j], b.orientations[j], u), 2e-5)
        near("interpolated angles are linear between the frames", pose.joint_angles_rad,
             (1 - u) * a.joint_angles_rad + u * b.joint_angles_rad, 2e-5)
        for j in range(28):
            pj = parents[j]
            if pj < 0:
                continue
            la = np.linalg.norm(a.positions_m[j] - a.positions_m[pj])
            lp = np.linalg.norm(pose.positions_m[j] - pose.positions_m[pj])
            if abs(la - lp) > 2e-6:
                fail(f"interpolated bone {glovekit.joint_name(pj)}-{glovekit.joint_name(j)}: "
                     f"{lp * 1000:.4f} mm, the frames' {la * 1000:.4f} mm (bones keep lengths)")

        # predicted: up to 50 ms past the newest, q(t) = Exp(omega dt) q with the body-frame rate
        _, vel_newest = d.pose_at(side, newest.t_ns)
        if vel_newest.valid.sum() < 20:
            fail(f"only {vel_newest.valid.sum()} joints of the newest frame have a valid rate")
        for ahead in (20_000_000, capi.GK_POSE_PREDICTION_LIMIT_NS):
            pose, vel = d.pose_at(side, newest.t_ns + ahead)
            if not pose.flags & 8 or vel.prediction_ns != ahead or pose.t_ns != newest.t_ns + ahead \
                    or pose.index != newest.index:
                fail(f"pose_at(newest + {ahead / 1e6:g} ms): flags {pose.flags:#x}, prediction "
                     f"{vel.prediction_ns}, t_ns {pose.t_ns}, index {pose.index}")
            for j in range(28):
                if not vel_newest.valid[j]:
                    continue
                want = qmul(qexp(vel_newest.angular_rad_s[j] * ahead * 1e-9),
                            newest.orientations[j])
                qnear(f"predicted {glovekit.joint_name(j)} {ahead / 1e6:g} ms = Exp(omega dt) q",
                      pose.orientations[j], want / np.linalg.norm(want), 1e-4)
        # predicted angles move at their rates since the previous frame
        prev = kept[-2]
        for ahead in (20_000_000,):
            pose, _ = d.pose_at(side, newest.t_ns + ahead)
            rate = (newest.joint_angles_rad - prev.joint_angles_rad) / (newest.t_ns - prev.t_ns)
            near(f"predicted angles {ahead / 1e6:g} ms ahead = angle + rate since the previous "
                 "frame x dt", pose.joint_angles_rad, newest.joint_angles_rad + rate * ahead, 1e-3)
        # between two frames the velocities are linear too
        _, va = d.pose_at(side, a.t_ns)
        _, vb = d.pose_at(side, b.t_ns)
        _, vm = d.pose_at(side, t)
        both = va.valid & vb.valid
        near("interpolated angular velocities are linear between the frames",
             vm.angular_rad_s[both], ((1 - u) * va.angular_rad_s + u * vb.angular_rad_s)[both],
             1e-4)
        near("interpolated linear velocities are linear between the frames",
             vm.linear_m_s[both], ((1 - u) * va.linear_m_s + u * vb.linear_m_s)[both], 1e-4)
        # on an error nothing is written
        out = capi.gk_hand_pose.new()
        out.index = 777
        out.joints[3].position_m[1] = 1.25
        out_v = capi.gk_hand_velocity.new()
        out_v.prediction_ns = 555
        r = capi.lib().gk_device_get_pose_at(d.handle, int(side), newest.t_ns + 60_000_000,
                                             ctypes.byref(out), ctypes.byref(out_v))
        if r == 0 or out.index != 777 or out.joints[3].position_m[1] != 1.25 or \
                out_v.prediction_ns != 555:
            fail("a refused gk_device_get_pose_at wrote into the pose or the velocity")
        r, msg = refused(newest.t_ns + capi.GK_POSE_PREDICTION_LIMIT_NS + 1)
        if r != Res.ERROR_TIMEOUT or "ms" not in msg:
            fail(f"pose_at(newest + 50 ms + 1 ns): {r} ({msg!r}); docs/pose.md: GK_ERROR_TIMEOUT "
                 "with the distance in ms")
        # the header's other refusals: a side the device lacks, a bad side
        for bad_side, want in ((int(glovekit.Side.LEFT), Res.ERROR_NOT_FOUND),
                               (7, Res.ERROR_INVALID_ARGUMENT)):
            out = capi.gk_hand_pose.new()
            r = capi.lib().gk_device_get_pose_at(d.handle, bad_side, newest.t_ns,
                                                 ctypes.byref(out), None)
            if r != want:
                fail(f"gk_device_get_pose_at(side {bad_side}) of a right-only device: {r}, the "
                     f"header gives {want.name}")
        # the oldest kept frame is answered; before it, GK_ERROR_NOT_FOUND
        pose, _ = d.pose_at(side, kept[0].t_ns)
        if pose.index != kept[0].index:
            fail(f"pose_at(the oldest of the {capi.GK_POSE_HISTORY_FRAMES} kept frames) gave "
                 f"index {pose.index}, want {kept[0].index}")
        r, msg = refused(kept[0].t_ns - 1)
        if r != Res.ERROR_NOT_FOUND or "ms" not in msg:
            fail(f"pose_at(1 ns before the oldest kept frame): {r} ({msg!r}); docs/pose.md: "
                 "GK_ERROR_NOT_FOUND with the distance in ms")

        # "The history starts afresh when the side's pose calibration changes": after a second
        # pose calibration, the poses solved before it (well inside 128 frames) are not answered
        d.start()
        before = {}
        d.on_pose(lambda p: before.__setitem__(p.index, p))
        if not d.calibrate(glovekit.CalibrationKind.POSE, timeout_s=60).ok:
            fail("the second pose calibration of sim:// failed")
            return
        d.stop()
        d.on_pose(None)
        # gk_device_get_latest_pose after it: GK_ERROR_TIMEOUT while no frame was solved since
        # (its header), else a pose of the new calibration, which pose_at answers too
        try:
            newest = d.latest_pose(side)
        except glovekit.GloveKitError as e:
            newest = None
            if e.result != Res.ERROR_TIMEOUT:
                fail(f"latest_pose right after a new pose calibration: {e.result}")
        if newest is not None:
            r, msg = refused(newest.t_ns)
            if r is not None:
                fail(f"gk_device_get_latest_pose gave pose {newest.index} after a new pose "
                     f"calibration, but gk_device_get_pose_at refuses its time ({msg}): a pose "
                     "of the previous body frame handed out as the latest")
        # The new calibration took effect at one frame: the poses solved before it are refused,
        # those solved with it (between its end and the stop: more of them on a busy machine)
        # are answered. So every answered pose is newer than every refused one.
        cut = max(before)
        recent = sorted(k for k in before if cut - 120 <= k <= cut)
        answered = [k for k in recent if refused(before[k].t_ns)[0] is None]
        gone = [k for k in recent if k not in set(answered)]
        if len(gone) < 50 or (answered and gone and min(answered) < max(gone)):
            fail(f"after a new pose calibration {len(answered)} of {len(recent)} recent poses were "
                 f"still answered, {len(gone)} refused, not the oldest ones refused "
                 "(docs/pose.md: the history starts afresh)")


def main():
    source, check = sys.argv[1], sys.argv[2]
    # No stored calibration of the user's (~/.config/glovekit) may reach these devices, and none
    # is written there.
    import tempfile
    config = tempfile.TemporaryDirectory(prefix="gk-pose-docs-")
    os.environ["GLOVEKIT_CONFIG_DIR"] = config.name
    glovekit, capi = setup(source)
    if check == "frames":
        check_frames(glovekit, capi)
    elif check == "geometry":
        check_geometry(glovekit, capi, source)
    elif check == "gestures":
        check_gestures(glovekit, capi)
    elif check == "engine":
        check_engine(glovekit, capi)
    elif check == "lengths":
        check_lengths(glovekit, capi)
    elif check == "missing":
        check_missing(glovekit, capi)
    elif check == "pose_at":
        check_pose_at(glovekit, capi)
    else:
        print("unknown check " + check)
        return 2
    if failures:
        print(f"{len(failures)} mismatch(es) between the docs and the library")
        return 1
    print(f"{check}: the library does what the docs say")
    return 0


if __name__ == "__main__":
    sys.exit(main())
