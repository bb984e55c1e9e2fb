# SPDX-License-Identifier: Apache-2.0
"""Calibration through the idiomatic layer: gyro bias and pose with progress, refusals, storage.
The sensor calibration runs in test_plots.py (Figure 4 is made from it)."""

import os

import numpy as np
import pytest

import glovekit as gk

R = gk.Side.RIGHT


def test_gyro_bias_calibration_reports_progress_and_a_bias():
    seen = []
    with gk.open("sim://?realtime=0&side=right&motion=rest&seed=4") as device:
        report = device.calibrate(gk.CalibrationKind.GYRO_BIAS,
                                  progress=lambda st: seen.append(st[R].progress), timeout_s=60)
        assert report.kind == gk.CalibrationKind.GYRO_BIAS and report.ok
        assert report.side_present == (False, True) and list(report.units) == [R]
        assert all(u.accepted for u in report.units[R])
        detail = device.calibration_unit_detail(R, gk.Segment.HAND)
        assert detail.result_kind == gk.CalibrationKind.GYRO_BIAS and detail.accepted
        assert detail.gyro_bias_rad_s.shape == (3,)
        # The simulator's gyro biases are a few deg/s at most (MPU9250 zero-rate tolerance).
        assert 0 < np.linalg.norm(detail.gyro_bias_rad_s) < np.deg2rad(10)
    assert seen and 0.0 <= min(seen) and max(seen) <= 1.0
    assert seen[-1] == pytest.approx(1.0)  # the status that said done


def test_pose_calibration_then_poses():
    steps = set()
    with gk.open("sim://?realtime=0&side=right&seed=2") as device:
        with pytest.raises(gk.GloveKitError) as e:
            device.latest_pose(R)
        assert e.value.result == gk.Result.ERROR_BAD_STATE  # no pose calibration yet
        report = device.calibrate(gk.CalibrationKind.POSE,
                                  progress=lambda st: steps.add(st[R].step), timeout_s=60)
        assert report.ok and report.message == ""
        assert all(u.accepted and u.residual < 0.05 for u in report.units[R])
        # The status went through the documented steps and ended with both poses found.
        assert steps <= {0, 1, 2} and max(steps) == 2
        info = device.calibration_info(R)
        assert info.has_pose and info.pose_source == gk.CalibrationSource.SESSION
        assert info.unsaved
        pose = device.wait_pose(R, timeout_s=10)
        assert pose.positions_m.shape == (28, 3) and pose.orientations.shape == (28, 4)
        assert pose.joint_angles_rad.shape == (27,)
        assert pose.valid.all() and pose.flags & gk.PoseFlag.ALL_VALID
        assert pose.measured_units == (1 << 18) - 1
        np.testing.assert_allclose(np.linalg.norm(pose.orientations, axis=1), 1.0, atol=1e-4)
        assert (pose.radii_m > 0).all()
        # The hand is a hand: the index tip 5-25 cm from the wrist.
        reach = np.linalg.norm(pose.position(gk.Joint.INDEX_TIP) - pose.position(gk.Joint.WRIST))
        assert 0.05 < reach < 0.25
        poses = list(device.poses(R, count=5, after_index=pose.index))
        assert [p.index for p in poses] == sorted({p.index for p in poses})
        assert poses[0].index > pose.index


def test_a_refused_pose_calibration_raises_with_its_report():
    with gk.open("sim://?realtime=0&side=right&motion=fist&wearer=0") as device:
        with pytest.raises(gk.GloveKitError) as e:
            device.calibration_report()
        assert e.value.result == gk.Result.ERROR_NOT_FOUND  # no attempt finished yet
        device.calibration_start(gk.CalibrationKind.POSE)
        device.start()
        device.wait_frame(R, after_index=500, timeout_s=30)
        with pytest.raises(gk.CalibrationFailed) as e:
            device.calibration_finish()
        assert e.value.result == gk.Result.ERROR_CALIBRATION_FAILED
        assert "right" in e.value.message
        assert not e.value.report.ok
        hand = e.value.report.units[R][gk.Segment.HAND]
        assert not hand.accepted and hand.reason
        last = device.calibration_report()  # the last finished attempt: this refusal
        assert last.kind == gk.CalibrationKind.POSE and not last.ok
        assert last.message == e.value.report.message
        status = device.calibration_status(R)
        assert status.kind == gk.CalibrationKind.POSE and not status.done  # started over
        assert status.unit_progress.shape == (18,)
        # Why it waits, in words (gk_calibration_status::reason): names the side.
        assert isinstance(status.reason, str) and status.reason.startswith("right")
        device.calibration_cancel()
        assert device.calibration_status(R).kind == gk.CalibrationKind.NONE
        with pytest.raises(gk.GloveKitError) as e:
            device.calibration_cancel()
        assert e.value.result == gk.Result.ERROR_BAD_STATE


def test_calibration_save_load_reset(tmp_path):
    directory = str(tmp_path / "calibration")
    os.makedirs(directory)
    uri = "sim://?realtime=0&side=right&seed=2&factory=0"  # before the line
    with gk.open(uri) as device:
        with pytest.raises(gk.GloveKitError) as e:
            device.calibration_save(directory)
        assert e.value.result == gk.Result.ERROR_BAD_STATE  # nothing calibrated yet
        device.calibrate(gk.CalibrationKind.POSE, timeout_s=60)
        device.stop()
        device.calibration_save(directory)
        info = device.calibration_info(R)
        assert not info.unsaved and info.path.startswith(directory)
        assert os.path.isfile(info.path)
    with gk.open(uri) as device:
        assert not device.calibration_info(R).has_pose  # the default directory has none
        device.calibration_load(directory)
        info = device.calibration_info(R)
        assert info.has_pose and info.pose_source == gk.CalibrationSource.HOST_FILE
        device.calibration_reset(directory)
        assert not device.calibration_info(R).has_pose
        with pytest.raises(gk.GloveKitError) as e:
            device.calibration_load(directory)
        assert e.value.result == gk.Result.ERROR_NOT_FOUND
