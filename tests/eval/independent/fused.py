# SPDX-License-Identifier: Apache-2.0
"""Fusion alone, per unit: every unit's samples through `glovekit fuse` (docs/cli.md), against
the unit's true orientation in ENU (q_enu_from_imu of my generator). This separates the fusion's
own error from what the skeleton solve adds (run.py --fused-units).

`fuse` has no online gyro bias (docs/cli.md), where the engine behind `solve` learns each unit's
offset at the holds (docs/calibration.md). So each unit's gyro is first corrected by the mean of
its own samples over the forward-pose hold, the last hold before the motion (what a hold-based
estimate can know: the offset plus the bias walk up to then, with its noise); nothing of the
truth goes in. The error is split into heading (the rotation about ENU up, the part the
magnetometer must hold) and tilt (the rest, the accelerometer's part).
"""
import os
import subprocess

import numpy as np

import rot
from armhand import SEGMENTS


def _fuse(glovekit, path_in, path_out):
    proc = subprocess.run([glovekit, "fuse", "--input", path_in, "--output", path_out,
                           "--mag-delay-ms", "0"], capture_output=True, text=True, timeout=600)
    if proc.returncode != 0:
        raise RuntimeError(f"glovekit fuse exited {proc.returncode}: {proc.stderr.strip()}")
    return np.loadtxt(path_out, delimiter=",", skiprows=1)


def heading_tilt_deg(r_true, r_est):
    """(heading, tilt, total) error in deg per frame of R_est against R_true (both ENU from
    IMU): E = R_est R_true^T in ENU; its twist about up is the heading error (signed), the
    remaining swing the tilt error."""
    e = r_est @ rot.tr(r_true)
    q = rot.mat_to_quat(e)  # (w, x, y, z)
    w, z = q[:, 0], q[:, 3]
    heading = 2.0 * np.arctan2(z, w)
    heading = (heading + np.pi) % (2 * np.pi) - np.pi
    twist = np.stack([np.cos(heading / 2), np.zeros_like(heading), np.zeros_like(heading),
                      np.sin(heading / 2)], axis=1)
    swing = rot.tr(rot.quat_to_mat(twist)) @ e
    return np.degrees(heading), np.degrees(rot.rot_angle(swing)), np.degrees(rot.rot_angle(e))


def fused_units(glovekit, t, samples, units, script, workdir, name):
    """Per side and segment: (heading_deg, tilt_deg, total_deg) arrays over t (NaN where fuse
    gave no row)."""
    hold = (t >= script.t_f_hold[0] + 0.5) & (t < script.t_f_hold[1])
    out = {}
    for side in ("left", "right"):
        out[side] = {}
        for seg in SEGMENTS:
            gyr, acc, mag = samples[side][seg]
            r_enu_imu = units[side][seg][1]
            g = gyr - gyr[hold].mean(axis=0)
            path = os.path.join(workdir, f"unit_{name}_{side}_{seg}.csv")
            res = os.path.join(workdir, f"unit_{name}_{side}_{seg}_fused.csv")
            data = np.column_stack([t, g, acc, mag])
            np.savetxt(path, data, delimiter=",", fmt="%.7f",
                       header="t_s,gyr_x_rad_s,gyr_y_rad_s,gyr_z_rad_s,acc_x_m_s2,acc_y_m_s2,"
                              "acc_z_m_s2,mag_x_uT,mag_y_uT,mag_z_uT", comments="")
            rows = _fuse(glovekit, path, res)
            keys = {int(round(v * 1e6)): i for i, v in enumerate(rows[:, 0])}
            idx = np.array([keys.get(int(round(v * 1e6)), -1) for v in t])
            ok = idx >= 0
            h = np.full(len(t), np.nan)
            tl = np.full(len(t), np.nan)
            tot = np.full(len(t), np.nan)
            q = rows[idx[ok], 1:5]
            h[ok], tl[ok], tot[ok] = heading_tilt_deg(r_enu_imu[ok], rot.quat_to_mat(q))
            out[side][seg] = (h, tl, tot)
            if not os.environ.get("GK_INDEP_KEEP_UNITS"):
                os.remove(path)
                os.remove(res)
    return out


def engine_units(tool, imu_csv, t, units, workdir, name):
    """The same split from the engine itself: gk_eval_engine_units (engine_units.cpp) pushes the
    raw IMU CSV through a feed:// device, as `solve` does, and writes every unit's
    q_world_from_imu (ENU from IMU) per frame."""
    out_path = os.path.join(workdir, f"engine_units_{name}.csv")
    proc = subprocess.run([tool, imu_csv, out_path], capture_output=True, text=True, timeout=1800)
    if proc.returncode != 0:
        raise RuntimeError(f"{tool} exited {proc.returncode}: {proc.stderr.strip()}")
    side_col = np.loadtxt(out_path, delimiter=",", skiprows=1, usecols=(1, 2), dtype=str)
    vals = np.loadtxt(out_path, delimiter=",", skiprows=1, usecols=(0, 3, 4, 5, 6))
    keys_t = np.round(vals[:, 0] * 1e6).astype(np.int64)
    out = {}
    for side in ("left", "right"):
        out[side] = {}
        for seg in SEGMENTS:
            sel = (side_col[:, 0] == side) & (side_col[:, 1] == seg)
            keys = {k: i for i, k in enumerate(keys_t[sel])}
            q_all = vals[sel, 1:5]
            idx = np.array([keys.get(int(round(v * 1e6)), -1) for v in t])
            ok = idx >= 0
            h = np.full(len(t), np.nan)
            tl = np.full(len(t), np.nan)
            tot = np.full(len(t), np.nan)
            h[ok], tl[ok], tot[ok] = heading_tilt_deg(units[side][seg][1][ok],
                                                      rot.quat_to_mat(q_all[idx[ok]]))
            out[side][seg] = (h, tl, tot)
    if not os.environ.get("GK_INDEP_KEEP_UNITS"):
        os.remove(out_path)
    return out


def print_fused(res, fused, what="`glovekit fuse`, gyro corrected by its forward-hold mean"):
    """Per segment: fused heading RMSE, tilt RMSE, total RMSE, next to the solved segment error
    (fitted offsets); then both per 10 s of motion."""
    m = res["mask"]
    t = res["t"]

    def rms(x):
        x = x[~np.isnan(x)]
        return float(np.sqrt(np.mean(x * x))) if len(x) else float("nan")

    print(f"\n--- fusion alone per unit ({what}) vs the solve, scored frames, deg ---")
    print(f"{'segment':22s} {'L head':>7s} {'L tilt':>7s} {'L fused':>7s} {'L solve':>7s} "
          f"{'R head':>7s} {'R tilt':>7s} {'R fused':>7s} {'R solve':>7s}")
    for seg in SEGMENTS:
        cells = []
        for side in ("left", "right"):
            h, tl, tot = fused[side][seg]
            solved = res["fit"][side][0][seg]
            cells += [rms(h[m]), rms(tl[m]), rms(tot[m]), rms(solved[m])]
        print(f"{seg:22s} " + " ".join(f"{v:7.2f}" for v in cells))
    allf = np.concatenate([fused[s][g][2][m] for s in fused for g in SEGMENTS])
    alls = np.concatenate([res["fit"][s][0][g][m] for s in fused for g in SEGMENTS])
    allh = np.concatenate([fused[s][g][0][m] for s in fused for g in SEGMENTS])
    allt = np.concatenate([fused[s][g][1][m] for s in fused for g in SEGMENTS])
    print(f"{'overall':22s} fused {rms(allf):.2f} (heading {rms(allh):.2f}, tilt {rms(allt):.2f}),"
          f" solved {rms(alls):.2f} deg")
    t0 = t[m][0]
    cf, cs, ch = [], [], []
    for k in range(int(np.ceil((t[m][-1] - t0) / 10.0))):
        w = m & (t >= t0 + 10 * k) & (t < t0 + 10 * (k + 1))
        cf.append(rms(np.concatenate([fused[s][g][2][w] for s in fused for g in SEGMENTS])))
        ch.append(rms(np.concatenate([fused[s][g][0][w] for s in fused for g in SEGMENTS])))
        cs.append(rms(np.concatenate([res["fit"][s][0][g][w] for s in fused for g in SEGMENTS])))
    print("per 10 s, fused total:   " + " ".join(f"{v:.2f}" for v in cf))
    print("per 10 s, fused heading: " + " ".join(f"{v:.2f}" for v in ch))
    print("per 10 s, solved:        " + " ".join(f"{v:.2f}" for v in cs))
