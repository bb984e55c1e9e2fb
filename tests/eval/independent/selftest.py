#!/usr/bin/env python3
# SPDX-License-Identifier: Apache-2.0
"""Checks of the generator itself, before its figures are believed: the calibration poses are the
docs' (docs/frames.md), and the error-free samples are consistent with the truth (the gyro
integrates to the truth's orientation, the accelerometer reads gravity at the holds, the
magnetometer the earth field). Exit 0 when all hold, 1 otherwise."""
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import armhand  # noqa: E402
import rot  # noqa: E402
import score  # noqa: E402

FAILURES = []


def check(ok, what):
    print(f"{'ok  ' if ok else 'FAIL'} {what}")
    if not ok:
        FAILURES.append(what)


def main():
    script = armhand.Script(6.0, excess_deg=5.0, magnet_uT=0.0)
    rate = 100.0
    t, samples, truth, excess, units = armhand.generate(script, rate, seed=3, error_level=0.0)
    p = score.R_DOCSBODY_FROM_M
    i_n = int(2.0 * rate)                     # inside the N-pose hold
    i_f = int(7.0 * rate)                     # inside the forward-pose hold
    # docs/frames.md: N-pose, right: joint +Z = body +Y, +Y = body +X, +X = body +Z; left: +Z =
    # body +Y, +Y = body -X, +X = body -Z. Forward pose: every joint frame is the body frame.
    want_n = {"right": np.array([[0, 0, 1], [1, 0, 0], [0, 1, 0]]).T,
              "left": np.array([[0, 0, -1], [-1, 0, 0], [0, 1, 0]]).T}
    for side in ("left", "right"):
        worst_n, worst_f = 0.0, 0.0
        for seg in armhand.SEGMENTS:
            docs_n = p @ truth[side][seg][i_n] @ score.R_SEG_FROM_JOINT
            docs_f = p @ truth[side][seg][i_f] @ score.R_SEG_FROM_JOINT
            worst_n = max(worst_n, np.degrees(rot.rot_angle(want_n[side].T @ docs_n)))
            worst_f = max(worst_f, np.degrees(rot.rot_angle(docs_f)))
        check(worst_n < 1e-6, f"{side} N-pose: every joint frame as docs/frames.md says "
                              f"(worst {worst_n:.2e} deg)")
        check(worst_f < 1e-6, f"{side} forward pose: every joint frame is the body frame "
                              f"(worst {worst_f:.2e} deg)")
    # Error-free samples: integrate each unit's gyro from its true start; compare at the end.
    worst_int, worst_acc, worst_mag, worst_dip = 0.0, 0.0, 0.0, 0.0
    for side in ("left", "right"):
        for seg in armhand.SEGMENTS:
            gyr, acc, mag = samples[side][seg]
            _, r_enu_imu = units[side][seg]
            r = r_enu_imu[0].copy()
            for k in range(1, len(t)):
                w = 0.5 * (gyr[k - 1] + gyr[k]) / rate
                r = r @ rot.axis_angle(w, np.linalg.norm(w)) if np.linalg.norm(w) > 0 else r
            worst_int = max(worst_int, np.degrees(rot.rot_angle(r_enu_imu[-1].T @ r)))
            hold = slice(int(0.5 * rate), int(3.5 * rate))
            worst_acc = max(worst_acc, np.max(np.abs(np.linalg.norm(acc[hold], axis=1) - 9.81)))
            worst_mag = max(worst_mag, np.max(np.abs(np.linalg.norm(mag, axis=1) -
                                                     armhand.EARTH_FIELD_UT)))
            up_imu = np.einsum("nji,j->ni", r_enu_imu, [0.0, 0.0, 1.0])
            dip = np.degrees(np.arcsin(-np.sum(mag * up_imu, axis=1) / np.linalg.norm(mag, axis=1)))
            worst_dip = max(worst_dip, np.max(np.abs(dip - armhand.DIP_DEG)))
    check(worst_int < 0.5, f"gyro integrates to the true orientation over {t[-1]:.0f} s "
                           f"(worst {worst_int:.3f} deg)")
    check(worst_acc < 1e-6, f"accelerometer reads 9.81 m/s^2 in the N-pose hold "
                            f"(worst {worst_acc:.2e})")
    check(worst_mag < 1e-6 and worst_dip < 1e-6,
          f"magnetometer: {armhand.EARTH_FIELD_UT:g} uT, dip {armhand.DIP_DEG:g} deg "
          f"(worst {worst_mag:.2e} uT, {worst_dip:.2e} deg)")
    peak = max(float(excess[s].max()) for s in excess)
    check(abs(peak - 5.0) < 1e-9, f"the excursion reaches 5 deg past the limit ({peak:.3f})")
    return 1 if FAILURES else 0


if __name__ == "__main__":
    sys.exit(main())
