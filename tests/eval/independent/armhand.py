# SPDX-License-Identifier: Apache-2.0
"""An arm-hand generator of its own, written from GloveKit's documentation only (README.md,
docs/formats.md "Raw IMU CSV", docs/frames.md, docs/calibration.md, docs/cli.md), never from the
project's code or simulator.

My frames (deliberately not the docs' ones, so that the scoring must find the constant offsets):
- body M: +x forward (the way the wearer faces), +y to the wearer's left, +z up, origin midway
  between the shoulder joint centres (ISO 8855 vehicle axes);
- segment s (both sides alike): +x along the bone towards the fingertips, +z out of the back of
  the hand (for the arm: the side that is the back of the hand when the forearm is neutral),
  +y = z x x (radial on the right side, ulnar on the left).
In the forward pose (arms straight forward, palms down, fingers straight and together, thumb
straight against the index finger, nail up) every segment frame equals M.

My joint parametrisation, child-from-parent rotations at the joint, s = +1 right, -1 left
(every angle in degrees in the trajectory tables, radians in the code):
- shoulder (parent M): Rz(s*h) Ry(e) Rx(-s*r). h horizontal adduction (towards the midline),
  e lowering from the horizontal forward arm (90 = hanging), r internal rotation of the humerus
  about its long axis *measured from the forward pose* (docs/frames.md: the forward pose has the
  humerus rotated inwards by 90 deg, so r = -90 is neutral, the N-pose). The issue's "shoulder
  turned inwards past +15 deg" is r > 15 with the arm near the forward pose.
- elbow: Rz(s*f) Rx(-s*p): f flexion (with the forearm neutral the hand moves to its radial side),
  then p pronation about the forearm's own long axis.
- wrist: Ry(f) Rz(s*d) (order "flexion first", Wu et al. 2005's Z-X-Y for the wrist; --wrist-order
  dev-first swaps it): f palmar flexion, d radial deviation.
- finger MCP: Rz(s*a) Ry(f) (abduction about the hand's dorsal axis first, --mcp-order flex-first
  swaps it): a towards the radial side, f flexion; PIP, DIP: Ry(f).
- thumb CMC: Rz(-s*f) Ry(a): f flexion across the palm (in the palm plane, ulnarwards), a palmar
  abduction (out of the palm plane); MCP, IP: flexion about the axis (0, 1, -s)/sqrt(2), halfway
  between palmar (Ry, --thumb-axis palmar) and ulnar in the palm plane (Rz(-s f), --thumb-axis
  ulnar), the tip curling across the palm towards the little finger. The docs give no thumb axes;
  the diagonal axis is the one `glovekit solve`'s own output turns about (README.md here: found by
  measurement, a doc gap).
"""
import numpy as np

import rot

FINGERS = ("index", "middle", "ring", "little")
# The unit names of docs/formats.md "Raw IMU CSV", in its order.
SEGMENTS = ("upper_arm", "forearm", "hand", "thumb_metacarpal", "thumb_proximal", "thumb_distal") + \
    tuple(f"{f}_{p}" for f in FINGERS for p in ("proximal", "intermediate", "distal"))
PARENT = {"upper_arm": None, "forearm": "upper_arm", "hand": "forearm",
          "thumb_metacarpal": "hand", "thumb_proximal": "thumb_metacarpal",
          "thumb_distal": "thumb_proximal"}
for _f in FINGERS:
    PARENT[f"{_f}_proximal"] = "hand"
    PARENT[f"{_f}_intermediate"] = f"{_f}_proximal"
    PARENT[f"{_f}_distal"] = f"{_f}_intermediate"

# My adult geometry (m), in the parent segment's frame at the joint, radial = +y*s.
SHOULDER_HALF_WIDTH_M = 0.19
UPPER_ARM_M, FOREARM_M = 0.31, 0.265
MCP_IN_HAND = {"index": (0.092, 0.024), "middle": (0.094, 0.004), "ring": (0.089, -0.014),
               "little": (0.081, -0.031)}  # (along, radial)
PHALANX_M = {"index": (0.046, 0.027, 0.020), "middle": (0.051, 0.031, 0.022),
             "ring": (0.048, 0.030, 0.021), "little": (0.038, 0.022, 0.018),
             "thumb": (0.046, 0.034, 0.029)}
THUMB_CMC_IN_HAND = (0.028, 0.030, -0.012)  # along, radial, dorsal

# Smooth motion ranges (deg) for case (a). Inside the AAOS adult active ranges (American Academy
# of Orthopaedic Surgeons, Joint Motion: Method of Measuring and Recording, 1965; Greene &
# Heckman 1994): shoulder flexion 180, internal rotation 70, external rotation 90, horizontal
# adduction 135; elbow flexion 150, pronation 80, supination 80; wrist flexion 80, extension 70,
# radial deviation 20, ulnar deviation 30; finger MCP flexion 90, PIP 100, DIP 90 (AAOS; 70-90 in
# later tables, we stay at 50), MCP abduction about 20; thumb CMC flexion 15, abduction 70, MCP
# flexion 50, IP 80. Internal rotation r from the forward pose: anatomical internal rotation is
# 90 + r, so r in [-70, -20] is 20..70 deg internal.
RANGES_DEG = {
    "sh_h": (-20.0, 30.0), "sh_e": (10.0, 80.0), "sh_r": (-70.0, -20.0),
    "el_f": (10.0, 115.0), "el_p": (-50.0, 60.0),
    "wr_f": (-40.0, 50.0), "wr_d": (-15.0, 10.0),
    "th_cf": (0.0, 15.0), "th_ca": (0.0, 30.0), "th_m": (5.0, 40.0), "th_i": (5.0, 50.0),
}
for _f in FINGERS:
    RANGES_DEG[f"{_f}_a"] = (-3.0, 3.0) if _f == "middle" else (-6.0, 6.0)
    RANGES_DEG[f"{_f}_m"] = (5.0, 70.0)
    RANGES_DEG[f"{_f}_p"] = (5.0, 80.0)
    RANGES_DEG[f"{_f}_d"] = (3.0, 50.0)

# The model's shoulder rotation limit the issue quotes (+15 deg, forward convention).
SHOULDER_ROTATION_LIMIT_DEG = 15.0


def min_jerk(x):
    x = np.clip(x, 0.0, 1.0)
    return x * x * x * (10 - 15 * x + 6 * x * x)


class Script:
    """The time line: N-pose hold, turn to the forward pose, forward-pose hold, blend into the
    motion, the motion; optional excursion of the shoulder past its limit and a magnet."""

    def __init__(self, seconds, excess_deg=None, magnet_uT=0.0, rng=None):
        self.t_n_hold = (0.0, 4.0)          # docs/calibration.md: N-pose about 2 s (>= 1.5 s)
        self.t_turn = (4.0, 5.5)            # the whole arm turned by the shoulder alone
        self.t_f_hold = (5.5, 9.0)          # forward pose, about 2 s
        self.t_blend = (9.0, 11.0)          # forward pose -> motion
        self.t_end = self.t_blend[1] + seconds
        self.excess_deg = excess_deg
        self.magnet_uT = magnet_uT
        # The excursion: 1.5 s into the forward-ish arm with the humerus turned inwards past the
        # limit, 2 s held, 1.5 s back; the magnet for 0.5 s in the middle of the hold.
        mid = self.t_blend[1] + 0.5 * seconds
        self.t_exc = (mid - 2.5, mid - 1.0, mid + 1.0, mid + 2.5)
        self.t_magnet = (mid - 0.25, mid + 0.25)

    def scored(self, t):
        """Frames scored: the free motion (from the end of the blend)."""
        return t >= self.t_blend[1]

    def excursion_weight(self, t):
        if self.excess_deg is None:
            return np.zeros_like(t)
        a, b, c, d = self.t_exc
        return np.where(t < c, min_jerk((t - a) / (b - a)), 1.0 - min_jerk((t - c) / (d - c)))


def smooth_signal(rng, t, f_lo, f_hi, n=3):
    """Sum of n sines of random frequencies in [f_lo, f_hi] Hz, scaled into [-1, 1]."""
    amp = rng.uniform(0.4, 1.0, n)
    f = rng.uniform(f_lo, f_hi, n)
    ph = rng.uniform(0, 2 * np.pi, n)
    x = (amp[:, None] * np.sin(2 * np.pi * f[:, None] * t[None, :] + ph[:, None])).sum(axis=0)
    return x / amp.sum()


def joint_angles(script, t, side, seed):
    """Angles (rad) per DOF name over t for one side, plus the truth's limit excess (deg)."""
    rng = np.random.default_rng([seed, 0 if side == "left" else 1])
    motion = {}
    for name, (lo, hi) in RANGES_DEG.items():
        fast = name[:2] not in ("sh", "el")
        x = smooth_signal(rng, t, 0.05, 0.6 if fast else 0.3)
        motion[name] = np.radians(0.5 * (lo + hi) + 0.5 * (hi - lo) * x)
    w_blend = min_jerk((t - script.t_blend[0]) / (script.t_blend[1] - script.t_blend[0]))
    w_turn = min_jerk((t - script.t_turn[0]) / (script.t_turn[1] - script.t_turn[0]))
    q = {name: w_blend * v for name, v in motion.items()}
    # N-pose before the turn: arm hanging (e = 90), humerus neutral (r = -90), all else zero.
    q["sh_e"] = q["sh_e"] + (1 - w_turn) * np.radians(90.0)
    q["sh_r"] = q["sh_r"] + (1 - w_turn) * np.radians(-90.0)
    u = script.excursion_weight(t)
    if script.excess_deg is not None:
        target = {"sh_h": 0.0, "sh_e": np.radians(5.0),
                  "sh_r": np.radians(SHOULDER_ROTATION_LIMIT_DEG + script.excess_deg)}
        for name, v in target.items():
            q[name] = (1 - u) * q[name] + u * v
    excess_deg = np.maximum(0.0, np.degrees(q["sh_r"]) - SHOULDER_ROTATION_LIMIT_DEG)
    return q, excess_deg


def relative_rotations(q, s, wrist_order, mcp_order, thumb_axis):
    """R_parent_from_child per segment, (N, 3, 3): the child's frame in its parent's."""
    rel = {"upper_arm": rot.rz(s * q["sh_h"]) @ rot.ry(q["sh_e"]) @ rot.rx(-s * q["sh_r"]),
           "forearm": rot.rz(s * q["el_f"]) @ rot.rx(-s * q["el_p"])}
    if wrist_order == "flex-first":
        rel["hand"] = rot.ry(q["wr_f"]) @ rot.rz(s * q["wr_d"])
    else:
        rel["hand"] = rot.rz(s * q["wr_d"]) @ rot.ry(q["wr_f"])
    rel["thumb_metacarpal"] = rot.rz(-s * q["th_cf"]) @ rot.ry(q["th_ca"])
    if thumb_axis == "palmar":
        rel["thumb_proximal"] = rot.ry(q["th_m"])
        rel["thumb_distal"] = rot.ry(q["th_i"])
    elif thumb_axis == "ulnar":
        rel["thumb_proximal"] = rot.rz(-s * q["th_m"])
        rel["thumb_distal"] = rot.rz(-s * q["th_i"])
    else:  # diagonal: halfway between palmar and ulnar, across the palm towards the little finger
        axis = np.array([0.0, 1.0, -s]) / np.sqrt(2.0)
        rel["thumb_proximal"] = rot.about(axis, q["th_m"])
        rel["thumb_distal"] = rot.about(axis, q["th_i"])
    for f in FINGERS:
        if mcp_order == "abd-first":
            rel[f"{f}_proximal"] = rot.rz(s * q[f"{f}_a"]) @ rot.ry(q[f"{f}_m"])
        else:
            rel[f"{f}_proximal"] = rot.ry(q[f"{f}_m"]) @ rot.rz(s * q[f"{f}_a"])
        rel[f"{f}_intermediate"] = rot.ry(q[f"{f}_p"])
        rel[f"{f}_distal"] = rot.ry(q[f"{f}_d"])
    return rel


def joint_origins(s):
    """Position of each segment's joint in its parent's frame (m)."""
    o = {"upper_arm": np.array([0.0, -s * SHOULDER_HALF_WIDTH_M, 0.0]),
         "forearm": np.array([UPPER_ARM_M, 0.0, 0.0]),
         "hand": np.array([FOREARM_M, 0.0, 0.0]),
         "thumb_metacarpal": np.array([THUMB_CMC_IN_HAND[0], s * THUMB_CMC_IN_HAND[1],
                                       THUMB_CMC_IN_HAND[2]]),
         "thumb_proximal": np.array([PHALANX_M["thumb"][0], 0, 0]),
         "thumb_distal": np.array([PHALANX_M["thumb"][1], 0, 0])}
    for f in FINGERS:
        along, radial = MCP_IN_HAND[f]
        o[f"{f}_proximal"] = np.array([along, s * radial, 0.0])
        o[f"{f}_intermediate"] = np.array([PHALANX_M[f][0], 0, 0])
        o[f"{f}_distal"] = np.array([PHALANX_M[f][1], 0, 0])
    return o


def unit_position_on_segment(seg):
    """Where the unit sits on its segment (m, segment frame): mid-bone, on the back."""
    if seg == "upper_arm":
        return np.array([0.17, 0.0, 0.045])
    if seg == "forearm":
        return np.array([0.17, 0.0, 0.035])
    if seg == "hand":
        return np.array([0.055, 0.0, 0.018])
    f, part = seg.split("_")
    idx = ("metacarpal", "proximal", "intermediate", "distal")
    if f == "thumb":
        length = PHALANX_M["thumb"][("metacarpal", "proximal", "distal").index(part)]
    else:
        length = PHALANX_M[f][idx.index(part) - 1]
    return np.array([0.5 * length, 0.0, 0.009])


def forward_kinematics(script, t, side, seed, wrist_order="flex-first", mcp_order="abd-first",
                       thumb_axis="diagonal"):
    """{segment: (R_M_from_segment (N,3,3), p_M of its unit (N,3))}, excess (deg)."""
    s = 1.0 if side == "right" else -1.0
    q, excess = joint_angles(script, t, side, seed)
    rel = relative_rotations(q, s, wrist_order, mcp_order, thumb_axis)
    org = joint_origins(s)
    out, joint_pos = {}, {}
    for seg in SEGMENTS:
        parent = PARENT[seg]
        if parent is None:
            r_p, p_p = np.broadcast_to(np.eye(3), rel[seg].shape), np.zeros((len(t), 3))
        else:
            r_p, p_p = out[parent][0], joint_pos[parent]
        r = r_p @ rel[seg]
        joint_pos[seg] = p_p + np.einsum("nij,j->ni", r_p, org[seg])
        p_unit = joint_pos[seg] + np.einsum("nij,j->ni", r, unit_position_on_segment(seg))
        out[seg] = (r, p_unit)
    return out, excess


EARTH_FIELD_UT = 48.0


class SensorErrors:
    """Per-unit sensor errors, seeded. The raw IMU CSV holds calibrated SI samples
    (docs/formats.md), so the scale, misalignment and iron errors are what the sensor calibration
    leaves by docs/sensor-calibration.md's own measurements (level 1; --error-level scales them,
    and the noise and walk, but not the gyro offsets); the
    gyro zero-rate offsets are a factory-fresh MPU9250's (datasheet +-5 deg/s; docs/calibration.md
    says a feed:// device removes them online). Mounting: every unit turned on its segment by a
    nominal 90 deg about the dorsal axis plus up to 12 deg about a random axis."""

    COMPONENTS = ("noise", "bias", "walk", "scale", "iron", "mount")

    def __init__(self, rng, level=1.0, components=COMPONENTS):
        # Every draw is made whatever the components, so that leaving one out changes nothing else.
        on = {c: (level if c in components else 0.0) for c in self.COMPONENTS}

        def scale_misalign(scale, misalign_rad):
            d = rng.normal(0, scale, 3)
            off = rng.normal(0, misalign_rad, (3, 3))
            np.fill_diagonal(off, 0.0)
            return np.eye(3) + on["scale"] * (np.diag(d) + off)

        tilt = rot.random_rotation(rng, 12.0)
        # R_segment_from_imu: nominally turned 90 deg about the dorsal axis, then tilted.
        self.mount = rot.rz(np.pi / 2) @ (tilt if on["mount"] else np.eye(3))
        # Residuals at the worst figures docs/sensor-calibration.md measures after a calibration
        # (simulated wizard, 36 units): accel C 0.0007, accel b/g 0.0004, mag C 0.0029, mag
        # b/|h| 0.0025, gyro C 0.0035: each the largest of 9 elements (3 for a bias) over 36 units,
        # so about 3 sigma; sigma = worst / 3 per element here.
        self.gyro_m = scale_misalign(0.0035 / 3, 0.0035 / 3)
        self.acc_m = scale_misalign(0.0007 / 3, 0.0007 / 3)
        soft = rng.normal(0, 0.0029 / 3, (3, 3))
        self.mag_m = np.eye(3) + on["iron"] * 0.5 * (soft + soft.T)
        self.gyro_bias = np.radians(rng.uniform(-3.0, 3.0, 3)) * (1.0 if on["bias"] else 0.0)
        self.acc_bias = rng.normal(0, 0.0004 / 3 * 9.81, 3) * on["scale"]
        self.mag_hard = rng.normal(0, 0.0025 / 3 * EARTH_FIELD_UT, 3) * on["iron"]
        self.gyro_noise = np.radians(0.08) * on["noise"]
        self.acc_noise = 0.03 * on["noise"]
        self.mag_noise = 0.3 * on["noise"]
        # Slow gyro bias drift (random walk), rad/s per sqrt(s).
        self.gyro_walk = np.radians(0.01) * on["walk"]


DIP_DEG = 62.0


def earth_field_enu():
    """ENU field (uT): north and down components for a 62 deg dip."""
    d = np.radians(DIP_DEG)
    return np.array([0.0, EARTH_FIELD_UT * np.cos(d), -EARTH_FIELD_UT * np.sin(d)])


def r_world_from_m(heading_deg):
    """ENU from my body frame: the wearer faces heading_deg clockwise from magnetic north."""
    h = np.radians(heading_deg)
    fwd = np.array([np.sin(h), np.cos(h), 0.0])
    up = np.array([0.0, 0.0, 1.0])
    left = np.cross(up, fwd)
    return np.stack([fwd, left, up], axis=1)


def generate(script, rate_hz, seed, heading_deg=35.0, error_level=1.0, wrist_order="flex-first",
             mcp_order="abd-first", thumb_axis="diagonal", components=SensorErrors.COMPONENTS):
    """Samples and truth for both sides. Returns (t, samples, truth, excess) where
    samples[side][seg] = (gyr (N,3), acc (N,3), mag (N,3)) in the unit's axes, truth[side][seg] =
    R_M_from_segment (N,3,3), excess[side] = (N,) deg past the shoulder rotation limit and
    units[side][seg] = (SensorErrors, R_enu_from_imu (N,3,3))."""
    n = int(round(script.t_end * rate_hz)) + 1
    t = np.arange(n) / rate_hz
    h = 2e-3
    rw = r_world_from_m(heading_deg)
    g_enu = np.array([0.0, 0.0, -9.81])
    b_enu = earth_field_enu()
    rng = np.random.default_rng([seed, 7])
    samples, truth, excess, units = {}, {}, {}, {"left": {}, "right": {}}
    for side in ("left", "right"):
        fk = {k: forward_kinematics(script, t + k * h, side, seed, wrist_order, mcp_order,
                                   thumb_axis)
              for k in (-1, 0, 1)}
        excess[side] = fk[0][1]
        samples[side], truth[side] = {}, {}
        for seg in SEGMENTS:
            err = SensorErrors(rng, error_level, components)
            r_m = {k: fk[k][0][seg][0] for k in fk}
            p_m = {k: fk[k][0][seg][1] for k in fk}
            truth[side][seg] = r_m[0]
            r_w_imu = {k: rw @ r_m[k] @ err.mount for k in r_m}
            # Body rate in IMU axes: log(R(t-h)^T R(t+h)) / 2h.
            w_imu = rot.rot_log(rot.tr(r_w_imu[-1]) @ r_w_imu[1]) / (2 * h)
            a_w = (p_m[1] - 2 * p_m[0] + p_m[-1]) / (h * h) @ rw.T
            r_imu_w = rot.tr(r_w_imu[0])
            f_imu = np.einsum("nij,nj->ni", r_imu_w, a_w - g_enu)  # specific force
            b_w = np.broadcast_to(b_enu, (n, 3)).copy()
            if script.magnet_uT and side == "right" and seg == "forearm":
                a0, a1 = script.t_magnet
                # A magnet brought near for 0.5 s: 50 ms ramps, a field fixed in the world.
                ramp = min_jerk((t - a0) / 0.05) * (1 - min_jerk((t - (a1 - 0.05)) / 0.05))
                b_w += ramp[:, None] * script.magnet_uT * np.array([0.6, -0.5, 0.62])
            m_imu = np.einsum("nij,nj->ni", r_imu_w, b_w)
            walk = np.cumsum(rng.normal(0, err.gyro_walk / np.sqrt(rate_hz), (n, 3)), axis=0)
            gyr = w_imu @ err.gyro_m.T + err.gyro_bias + walk + rng.normal(0, err.gyro_noise, (n, 3))
            acc = f_imu @ err.acc_m.T + err.acc_bias + rng.normal(0, err.acc_noise, (n, 3))
            mag = m_imu @ err.mag_m.T + err.mag_hard + rng.normal(0, err.mag_noise, (n, 3))
            samples[side][seg] = (gyr, acc, mag)
            units[side][seg] = (err, rw @ truth[side][seg] @ err.mount)
    return t, samples, truth, excess, units


HEADER = ("t_s,side,unit,gyr_x_rad_s,gyr_y_rad_s,gyr_z_rad_s,acc_x_m_s2,acc_y_m_s2,acc_z_m_s2,"
          "mag_x_uT,mag_y_uT,mag_z_uT")


def write_imu_csv(path, t, samples):
    """docs/formats.md "Raw IMU CSV": per frame the left frame, then the right frame of the same
    time, 18 rows each."""
    with open(path, "w") as f:
        f.write(HEADER + "\n")
        blocks = {}
        for side in ("left", "right"):
            for seg in SEGMENTS:
                gyr, acc, mag = samples[side][seg]
                blocks[(side, seg)] = np.concatenate([gyr, acc, mag], axis=1)
        for i in range(len(t)):
            ts = f"{t[i]:.6f}"
            lines = []
            for side in ("left", "right"):
                for seg in SEGMENTS:
                    v = blocks[(side, seg)][i]
                    lines.append(f"{ts},{side},{seg},{v[0]:.7f},{v[1]:.7f},{v[2]:.7f},"
                                 f"{v[3]:.6f},{v[4]:.6f},{v[5]:.6f},{v[6]:.4f},{v[7]:.4f},{v[8]:.4f}")
            f.write("\n".join(lines) + "\n")


def write_truth_csv(path, t, truth, excess):
    """My truth: q_M_from_segment (w, x, y, z) per side, segment and frame, and the shoulder's
    excess past its rotation limit (deg)."""
    with open(path, "w") as f:
        f.write("t_s,side,segment,qw,qx,qy,qz,shoulder_excess_deg\n")
        for side in ("left", "right"):
            qs = {seg: rot.mat_to_quat(truth[side][seg]) for seg in SEGMENTS}
            for i in range(len(t)):
                for seg in SEGMENTS:
                    q = qs[seg][i]
                    f.write(f"{t[i]:.6f},{side},{seg},{q[0]:.7f},{q[1]:.7f},{q[2]:.7f},{q[3]:.7f},"
                            f"{excess[side][i]:.3f}\n")
