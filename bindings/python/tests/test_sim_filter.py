# SPDX-License-Identifier: Apache-2.0
"""The simulator's truth API and the offline orientation filter."""

import numpy as np
import pytest

import glovekit as gk

R = gk.Side.RIGHT


def test_the_simulator_gives_wire_bytes_and_truth():
    with gk.Simulator("sim://?seed=3&side=right") as sim:
        hello = sim.hello(R)
        assert 0 < len(hello) <= 1024 and hello[-1] == 0  # one COBS frame, delimiter last
        wire, truth = sim.next_frame(R)
        assert len(wire) > 18 * 9 * 2  # 18 units, 9 int16 axes each, and framing
        assert truth.side == R and truth.t_s >= 0.0
        assert truth.q_world_from_imu.shape == (18, 4) and truth.positions_m.shape == (28, 3)
        np.testing.assert_allclose(np.linalg.norm(truth.q_world_from_imu, axis=1), 1, atol=1e-5)
        np.testing.assert_allclose(np.linalg.norm(truth.accel_m_s2, axis=1), 9.81, atol=2.0)
        wire2, none = sim.next_frame(R, truth=False)
        assert none is None and wire2 != wire
        with pytest.raises(gk.GloveKitError) as e:
            sim.hello(gk.Side.LEFT)
        assert e.value.result == gk.Result.ERROR_NOT_FOUND
    with pytest.raises(gk.GloveKitError) as e:
        sim.next_frame(R)
    assert e.value.result == gk.Result.ERROR_BAD_STATE
    with pytest.raises(gk.GloveKitError) as e:
        gk.Simulator("sim://?motion=moonwalk")
    assert e.value.result == gk.Result.ERROR_INVALID_ARGUMENT and "moonwalk" in e.value.message


def test_two_simulators_with_one_uri_agree():
    uri = "sim://?seed=7&side=right&motion=pinch"
    with gk.Simulator(uri) as a, gk.Simulator(uri) as b:
        a.hello(R)
        b.hello(R)
        for ta, tb in zip(a.truths(R, 30), b.truths(R, 30)):
            assert ta.device_time_us == tb.device_time_us
            np.testing.assert_array_equal(ta.positions_m, tb.positions_m)


def test_the_orientation_filter_follows_the_truth():
    # The simulator's error-free samples through the offline filter: its orientation must
    # converge to the truth's q_world_from_imu (both East-North-Up).
    with gk.Simulator("sim://?seed=2&side=right&motion=wrist_circles") as sim:
        sim.hello(R)
        truths = sim.truths(R, 600)
    hand = int(gk.Segment.HAND)
    gyro = np.array([t.gyro_rad_s[hand] for t in truths])
    accel = np.array([t.accel_m_s2[hand] for t in truths])
    mag = np.array([t.mag_uT[hand] for t in truths])
    q_true = np.array([t.q_world_from_imu[hand] for t in truths])
    with gk.OrientationFilter() as f:
        q, flags = f.run(gyro, accel, mag, 0.01)
    assert q.shape == (600, 4) and flags.shape == (600,)
    assert np.all(flags[100:] & gk.FilterFlag.VALID)
    assert np.all(flags[100:] & gk.FilterFlag.HEADING_VALID)
    err_deg = np.rad2deg(gk.quaternion_angle(q[300:], q_true[300:]))
    assert err_deg.max() < 3.0, err_deg.max()


def test_the_filter_without_magnetometer_and_with_bad_input():
    with gk.OrientationFilter(use_magnetometer=False) as f:
        q, flags = f.update([0, 0, 0], [0, 0, 9.81], None, 0.01)
        assert flags & gk.FilterFlag.VALID and not flags & gk.FilterFlag.HEADING_VALID
        np.testing.assert_allclose(np.linalg.norm(q), 1.0, atol=1e-9)
        _, flags = f.update([0, 0, np.nan], [0, 0, 9.81], None, 0.01)
        assert flags & gk.FilterFlag.BAD_INPUT
        _, flags = f.update([0, 0, 0], [0, 0, 9.81], None, -1.0)
        assert flags & gk.FilterFlag.BAD_INPUT
        with pytest.raises(ValueError, match="gyro_rad_s"):
            f.update([0, 0], [0, 0, 9.81], None, 0.01)
    with pytest.raises(gk.GloveKitError):
        f.update([0, 0, 0], [0, 0, 9.81], None, 0.01)


def test_euler_angles_of_known_rotations():
    half = np.sqrt(0.5)
    c, s = np.cos(np.pi / 8), np.sin(np.pi / 8)  # half of 45 deg
    e = gk.quaternion_to_euler(np.array([[1, 0, 0, 0], [half, half, 0, 0], [c, 0, s, 0],
                                         [half, 0, 0, half]]))
    np.testing.assert_allclose(np.rad2deg(e), [[0, 0, 0], [90, 0, 0], [0, 45, 0], [0, 0, 90]],
                               atol=1e-6)
    assert gk.quaternion_angle([1, 0, 0, 0], [-1, 0, 0, 0]) == pytest.approx(0.0)
    assert gk.quaternion_angle([1, 0, 0, 0], [half, 0, 0, half]) == pytest.approx(np.pi / 2)
