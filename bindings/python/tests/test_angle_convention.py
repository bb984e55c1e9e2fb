# SPDX-License-Identifier: Apache-2.0
"""The angle conventions in Python (docs/joint-angles.md): names and typical ranges of both
conventions through the C API, Device.angle_convention, and the refusals; then anatomical poses
on the simulated glove with its default sensor errors: arms hanging in the N-pose read about zero
at the shoulder, where the forward convention reads about -90 deg."""

import math

import numpy as np
import pytest

import glovekit as gk

A = gk.AngleConvention.ANATOMICAL
F = gk.AngleConvention.FORWARD


def test_names_and_typical_ranges_of_both_conventions():
    assert gk.dof_names() == gk.dof_names(F) == gk.dof_names("forward")
    names = gk.dof_names("anatomical")
    assert len(names) == gk.DOF_COUNT == len(set(names))
    assert names[:7] == ["shoulder_flexion", "shoulder_abduction", "shoulder_internal_rotation",
                         "elbow_flexion", "forearm_pronation", "wrist_flexion",
                         "wrist_ulnar_deviation"]
    assert gk.dof_name(0, A) == "shoulder_flexion"
    for d in range(gk.DOF_COUNT):
        for c in (F, A):
            lo, hi = gk.typical_range(d, c)
            assert lo < hi
    lo, hi = gk.typical_range(0, "anatomical")
    assert math.degrees(lo) == pytest.approx(-60.0) and math.degrees(hi) == pytest.approx(180.0)
    # Pronation = -supination: the forward range is the anatomical one mirrored.
    lo_f, hi_f = gk.typical_range(4, F)
    lo_a, hi_a = gk.typical_range(4, A)
    assert (lo_f, hi_f) == (-hi_a, -lo_a)


def test_bad_conventions_and_dofs_are_refused_with_a_message():
    with pytest.raises(ValueError, match="unknown angle convention 'isb'"):
        gk.dof_names("isb")
    with pytest.raises(gk.GloveKitError) as e:
        gk.typical_range(gk.DOF_COUNT, A)
    assert e.value.result == gk.Result.ERROR_INVALID_ARGUMENT
    assert "dof 27 is not 0..26" in e.value.message
    with pytest.raises(ValueError):
        gk.typical_range(0, 5)  # not an AngleConvention value
    with gk.open("sim://?realtime=0&side=right") as device:
        assert device.angle_convention == F
        device.angle_convention = "anatomical"
        assert device.angle_convention == A
        with pytest.raises(ValueError):
            device.angle_convention = "sideways"
        assert device.angle_convention == A
        device.angle_convention = 0
        assert device.angle_convention == F


def test_anatomical_poses_read_the_rest_pose_near_zero_at_the_shoulder():
    # The calibration motion ends in the simulator's rest pose, arms hanging relaxed: forward
    # elevation and rotation -1.45 rad (-83 deg, what issue 20 saw), abduction 0.08 rad. In the
    # anatomical convention that is a few degrees of flexion, abduction and internal rotation.
    uri = "sim://?realtime=0&side=right&seed=4&motion=calibration&frames=2000"
    # realtime=0 streams as fast as the engine reads: poses() would see only the poses solved
    # while Python is awake, and a calibration finished by Python's polling could come after the
    # last frame. So the engine finishes the run itself (auto_finish, at a fixed frame) and a
    # pose callback keeps every pose.
    angles = []
    with gk.open(uri) as device:
        device.angle_convention = "anatomical"
        device.on_pose(lambda p: angles.append(list(p.joint_angles_rad[:3])))
        device.calibration_start(gk.CalibrationKind.POSE, auto_finish=True)
        device.start()
        after = 0
        while True:  # until the finite stream ends
            try:
                after = device.wait_frame(gk.Side.RIGHT, after, timeout_s=5.0).index
            except gk.GloveKitError as e:
                assert e.result == gk.Result.ERROR_DISCONNECTED, e.message
                break
        report = device.calibration_report()
        assert report.ok, report.message
    assert len(angles) > 1000
    poses = angles
    shoulder_deg = np.degrees(np.array(poses[-100:]))
    mean = shoulder_deg.mean(axis=0)
    print("anatomical shoulder flexion, abduction, internal rotation at rest (deg):",
          mean.round(2))
    # The truth, converted by hand from the forward angles above: 6.9, 4.6 and 6.9 deg.
    assert mean == pytest.approx([6.9, 4.6, 6.9], abs=3.0)
