# SPDX-License-Identifier: Apache-2.0
"""Device.recenter() (gk_device_recenter, docs/calibration.md "Re-centre") on the simulated glove
with its default sensor errors: refused without a pose calibration; with a calibration stored
facing 35 deg and the user now facing 80 deg, it brings the solved heading back to the truth.

test_recenter_turns_a_stored_calibration_to_the_new_heading needs the pose calibration to find
its holds on default sensor errors (issue 19 item 1, the stillness fix)."""

import math
import os

import pytest

import glovekit as gk

R = gk.Side.RIGHT


def _wrap(a):
    return math.remainder(a, 2.0 * math.pi)


def test_recenter_refuses_without_a_pose_calibration_and_before_start():
    with gk.open("sim://?realtime=0&side=right") as device:
        with pytest.raises(gk.GloveKitError) as e:
            device.recenter()
        assert e.value.result == gk.Result.ERROR_BAD_STATE
        device.start()
        with pytest.raises(gk.GloveKitError) as e:
            device.recenter(timeout_s=2.0)
        assert e.value.result == gk.Result.ERROR_BAD_STATE
        assert "no pose calibration yet" in e.value.message
        assert e.value.function == "gk_device_recenter"


def test_recenter_turns_a_stored_calibration_to_the_new_heading(tmp_path):
    directory = str(tmp_path / "calibration")
    os.makedirs(directory)
    # frames=2000: the stream ends, so a run that finds no holds fails then, not at its timeout.
    with gk.open("sim://?realtime=0&side=right&seed=4&motion=calibration&heading=35"
                 "&frames=2000") as device:
        report = device.calibrate(gk.CalibrationKind.POSE, timeout_s=15)
        assert report.ok, report.message
        heading_rad = report.heading_rad
        device.stop()
        device.calibration_save(directory)
    # The user now faces 80 deg; real time, so that the re-centre's second is the motion's
    # opening N-pose hold (4 s).
    with gk.open("sim://?side=right&seed=4&motion=calibration&heading=80") as device:
        device.calibration_load(directory)
        device.start()
        device.wait_pose(R, timeout_s=10)
        change_rad = device.recenter()
        error_deg = math.degrees(_wrap(heading_rad + change_rad - math.radians(80.0)))
        print(f"re-centre 35 -> 80 deg: turned {math.degrees(change_rad):.2f} deg, "
              f"heading error {error_deg:+.2f} deg")
        assert abs(error_deg) < 3.0
    # Swinging arms: refused, naming the unit that moved.
    with gk.open("sim://?side=right&seed=4&motion=arm_swing&heading=80") as device:
        device.calibration_load(directory)
        device.start()
        device.wait_pose(R, timeout_s=10)
        with pytest.raises(gk.GloveKitError) as e:
            device.recenter()
        assert e.value.result == gk.Result.ERROR_CALIBRATION_FAILED
        assert "right side, unit " in e.value.message and ": moved " in e.value.message
