#!/usr/bin/env python3
# SPDX-License-Identifier: Apache-2.0
"""How much of each BROAD trial's linear acceleration a lever arm explains (docs/fusion.md,
"The 6D inclination"). Per trial, over the movement phases with a reference: the linear
acceleration in the IMU frame, a_lin = a - R_ref^T (0, 0, g), is fitted by least squares with
a_lin = (d(omega)/dt x) r + omega x (omega x r), r the IMU's position from a fixed turning point
in the IMU frame (the tangential and centripetal acceleration of a rigid turn; d(omega)/dt from
the gyro by central differences). Prints r, the RMS of a_lin, of the residual, and the share of
a_lin's energy r explains. Uses the reference orientation, so it is a diagnostic, not a filter.

Usage: python3 tests/eval/lever_arm_fit.py [BROAD_DIR]   (needs numpy: python3-numpy)
"""
import glob
import os
import sys

import numpy as np

FS_HZ = 285.714
G_M_S2 = 9.81


def rotation_matrices(q_wxyz):
    w, x, y, z = q_wxyz.T
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
        np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
        np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1)], -2)


def skew(v):
    s = np.zeros((len(v), 3, 3))
    s[:, 0, 1], s[:, 0, 2] = -v[:, 2], v[:, 1]
    s[:, 1, 0], s[:, 1, 2] = v[:, 2], -v[:, 0]
    s[:, 2, 0], s[:, 2, 1] = -v[:, 1], v[:, 0]
    return s


def broad_trials(tool):
    """(path, columns by name) of each BROAD trial in argv[1] (default ../shared/data/broad)."""
    here = os.path.dirname(os.path.abspath(__file__))
    broad = sys.argv[1] if len(sys.argv) > 1 else os.path.join(here, "../../../shared/data/broad")
    files = sorted(glob.glob(os.path.join(broad, "*.csv")))
    if not files:
        sys.exit(f"{tool}: no BROAD CSV files in {broad}")
    for path in files:
        yield path, np.genfromtxt(path, delimiter=",", names=True)


def main():
    for path, d in broad_trials("lever_arm_fit"):
        gyro = np.stack([d["gyr_x_rad_s"], d["gyr_y_rad_s"], d["gyr_z_rad_s"]], 1)
        accel = np.stack([d["acc_x_m_s2"], d["acc_y_m_s2"], d["acc_z_m_s2"]], 1)
        q = np.stack([d["ref_qw"], d["ref_qx"], d["ref_qy"], d["ref_qz"]], 1)
        used = np.isfinite(q).all(1) & (d["movement"] == 1)
        gravity_imu = np.einsum("nji,j->ni", rotation_matrices(np.nan_to_num(q)), [0, 0, G_M_S2])
        a_lin = accel - gravity_imu
        gyro_dot = np.gradient(gyro, 1 / FS_HZ, axis=0)
        w = skew(gyro)
        design = skew(gyro_dot) + np.einsum("nij,njk->nik", w, w)
        A = design[used].reshape(-1, 3)
        b = a_lin[used].reshape(-1)
        r, *_ = np.linalg.lstsq(A, b, rcond=None)
        resid = b - A @ r
        share = 1 - np.mean(resid ** 2) / np.mean(b ** 2)
        print(f"{os.path.basename(path)[:34]:34s} r = ({r[0]*100:5.1f}, {r[1]*100:5.1f}, "
              f"{r[2]*100:5.1f}) cm  a_lin RMS {np.sqrt(np.mean(b**2)):.2f} m/s^2, residual "
              f"{np.sqrt(np.mean(resid**2)):.2f}, explained {share*100:3.0f} %")


if __name__ == "__main__":
    main()
