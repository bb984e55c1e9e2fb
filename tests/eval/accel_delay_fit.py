#!/usr/bin/env python3
# SPDX-License-Identifier: Apache-2.0
"""How late BROAD's accelerometer and magnetometer are against its gyro (docs/fusion.md,
"Magnetometer delay" and "The 6D inclination").

From the IMU alone, no reference: a vector fixed in the world (gravity, the earth's field) turns
in the IMU frame as dv/dt = -omega x v. If the sensor samples the body tau later than the gyro,
the gyro sample that turns it is omega(t - tau) ~ omega - tau d(omega)/dt, so
    dv/dt + omega x v = tau (d(omega)/dt x v) + (what is not fixed in the world),
and tau is the least-squares slope over the movement phases turning faster than 0.5 rad/s
(derivatives by central differences, all signals alike). For the field, "not fixed" is a
disturbance; for the accelerometer it is the linear acceleration. Prints tau per trial in
samples, for the whole trial and the median and quartiles over 20 chunks of it. A sensor's
delay is the same on every trial; a tau that changes sign from trial to trial is not one.

Usage: python3 tests/eval/accel_delay_fit.py [BROAD_DIR]   (needs numpy: python3-numpy)
"""
import os

import numpy as np

from lever_arm_fit import broad_trials  # the same trials, read the same way

FS_HZ = 285.714


def main():
    for path, d in broad_trials("accel_delay_fit"):
        gyro = np.stack([d["gyr_x_rad_s"], d["gyr_y_rad_s"], d["gyr_z_rad_s"]], 1)
        gyro_dot = np.gradient(gyro, 1 / FS_HZ, axis=0)
        used = np.where((d["movement"] == 1) & (np.linalg.norm(gyro, axis=1) > 0.5))[0]
        if len(used) < 1000:
            continue
        line = f"{os.path.basename(path)[:34]:34s}"
        for label, cols in (("accel", ("acc_x_m_s2", "acc_y_m_s2", "acc_z_m_s2")),
                            ("mag", ("mag_x_uT", "mag_y_uT", "mag_z_uT"))):
            v = np.stack([d[c] for c in cols], 1)
            lhs = np.gradient(v, 1 / FS_HZ, axis=0) + np.cross(gyro, v)
            reg = np.cross(gyro_dot, v)

            def slope(idx):
                return (lhs[idx] * reg[idx]).sum() / (reg[idx] ** 2).sum() * FS_HZ

            chunks = [slope(c) for c in np.array_split(used, 20)]
            line += (f" | {label} tau {slope(used):6.2f}, chunks {np.median(chunks):6.2f} "
                     f"({np.percentile(chunks, 25):6.2f} .. {np.percentile(chunks, 75):6.2f})")
        print(line)


if __name__ == "__main__":
    main()
