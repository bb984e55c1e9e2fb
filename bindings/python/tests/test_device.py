# SPDX-License-Identifier: Apache-2.0
"""The idiomatic layer against the real library and the simulated glove."""

import dataclasses
import os
import threading
import time

import numpy as np
import pytest

import glovekit as gk
from glovekit import capi

FAST_RIGHT = "sim://?realtime=0&side=right"


def test_versions_and_names():
    assert gk.version_string() == "%d.%d.%d" % capi.version_parts(gk.version())
    gk.check_version()
    assert gk.result_string(gk.Result.ERROR_TIMEOUT) == "GK_ERROR_TIMEOUT"
    assert gk.segment_name(gk.Segment.INDEX_DISTAL) == "index_distal"
    assert gk.joint_name(gk.Joint.LITTLE_TIP) == "little_tip"
    names = gk.dof_names()
    assert len(names) == gk.DOF_COUNT and all(names) and len(set(names)) == len(names)
    assert gk.joint_parent(gk.Joint.WRIST) == gk.Joint.ELBOW
    assert gk.joint_parent(gk.Joint.SHOULDER) is None
    assert gk.link_state_string(gk.LinkState.STREAMING) == "GK_LINK_STATE_STREAMING"
    a = gk.now_ns()
    assert gk.now_ns() >= a > 0


def test_library_lifetime_nests():
    assert not gk.is_initialized()
    with gk.Library(gk.LogLevel.ERROR):
        assert gk.is_initialized()
        with gk.Library():
            assert gk.is_initialized()
        assert gk.is_initialized()
    assert not gk.is_initialized()
    with pytest.raises(gk.GloveKitError) as e:
        gk.shutdown()
    assert e.value.result == gk.Result.ERROR_NOT_INITIALIZED


def test_errors_carry_the_result_and_the_library_message():
    with pytest.raises(gk.GloveKitError) as e:
        gk.open("sim://?seed=banana")
    assert e.value.result == gk.Result.ERROR_INVALID_ARGUMENT
    assert "seed" in e.value.message
    assert e.value.function == "gk_device_open"
    assert "GK_ERROR_INVALID_ARGUMENT" in str(e.value)
    with pytest.raises(gk.GloveKitError) as e:
        gk.open("replay:///nonexistent/take.gkrec")
    assert e.value.result == gk.Result.ERROR_NOT_FOUND
    assert not gk.is_initialized()  # a failed open gives its gk_init() back


def test_enumerate_devices_lists_the_simulator():
    uris = [d.uri for d in gk.enumerate_devices()]
    assert "sim://" in uris


def test_open_stream_and_read_frames():
    with gk.open(FAST_RIGHT) as device:
        assert device.sides == [gk.Side.RIGHT]
        assert device.has_side(gk.Side.RIGHT) and not device.has_side(gk.Side.LEFT)
        info = device.glove_info(gk.Side.RIGHT)
        assert info.unit_count == gk.UNITS_PER_SIDE and info.rate_hz == 100.0
        with pytest.raises(gk.GloveKitError) as e:
            device.latest_frame(gk.Side.RIGHT)
        assert e.value.result == gk.Result.ERROR_TIMEOUT  # nothing streamed yet
        with pytest.raises(gk.GloveKitError) as e:
            device.glove_info(gk.Side.LEFT)
        assert e.value.result == gk.Result.ERROR_NOT_FOUND
        assert device.link_state(gk.Side.RIGHT) == gk.LinkState.CONNECTED
        device.start()
        assert device.link_state(gk.Side.RIGHT) == gk.LinkState.STREAMING
        frames = list(device.frames(gk.Side.RIGHT, count=50))
        assert len(frames) == 50
        indices = [f.index for f in frames]
        assert indices == sorted(set(indices))
        f = frames[-1]
        assert f.side == gk.Side.RIGHT and f.unit_count == 18
        assert f.q_world_from_imu.shape == (18, 4)
        assert f.accel_m_s2.shape == f.gyro_rad_s.shape == f.mag_uT.shape == (18, 3)
        assert f.has_flag(gk.UnitFlag.ORIENTATION_VALID).all()
        np.testing.assert_allclose(np.linalg.norm(f.q_world_from_imu, axis=1), 1.0, atol=1e-4)
        # Gravity plus the hand's own motion: about 1 g on every unit.
        assert np.all(np.abs(np.linalg.norm(f.accel_m_s2, axis=1) - 9.81) < 5.0)
        later = device.wait_frame(gk.Side.RIGHT, after_index=f.index)
        assert later.index > f.index and later.device_time_us > f.device_time_us
        assert device.latest_frame(gk.Side.RIGHT).index >= later.index
        device.stop()
        stats = device.stats(gk.Side.RIGHT)  # after the stop: the counters are settled
        assert stats.frames >= later.index and stats.crc_errors == 0
        assert stats.unit_flags.shape == (18,)
        with pytest.raises(gk.GloveKitError) as e:
            device.wait_frame(gk.Side.RIGHT, after_index=device.latest_frame(gk.Side.RIGHT).index)
        assert e.value.result == gk.Result.ERROR_DISCONNECTED  # stopped: none is coming
    assert device.closed
    with pytest.raises(gk.GloveKitError):
        device.start()
    assert not gk.is_initialized()


def test_callbacks_receive_every_frame_and_the_link_changes():
    got, states = [], []
    lock = threading.Lock()

    def on_frame(frame):
        with lock:
            got.append(frame.index)

    with gk.open(FAST_RIGHT) as device:
        device.on_frame(on_frame)
        device.on_link(lambda side, state, message: states.append((side, state)))
        device.start()
        deadline = time.monotonic() + 20
        while len(got) < 200 and time.monotonic() < deadline:
            time.sleep(0.005)
        device.stop()
        device.on_frame(None)
        device.on_link(None)
        n = len(got)
        assert n >= 200
        assert got == list(range(1, n + 1))  # every frame, in order
    assert (gk.Side.RIGHT, gk.LinkState.STREAMING) in states
    assert states[-1] == (gk.Side.RIGHT, gk.LinkState.CONNECTED)


def test_an_exception_in_a_callback_is_raised_by_stop():
    def broken(frame):
        raise RuntimeError(f"broken at {frame.index}")

    with gk.open(FAST_RIGHT) as device:
        device.on_frame(broken)
        device.start()
        device.wait_frame(gk.Side.RIGHT, after_index=5)
        device.on_frame(None)
        with pytest.raises(RuntimeError, match="broken at"):
            device.stop()


def test_what_waits_for_a_callback_is_refused_inside_one():
    """docs/threading.md: stop(), close() and replacing a callback wait for the running callback;
    from inside one they raise ERROR_BAD_STATE (0.12.2 hung there) and the stream goes on."""
    refused = {}

    with gk.open(FAST_RIGHT) as device:
        def inside(frame):
            if frame.index != 3:
                return
            for name, attempt in (("stop", device.stop), ("close", device.close),
                                  ("on_pose", lambda: device.on_pose(lambda p: None))):
                try:
                    attempt()
                except gk.GloveKitError as e:
                    refused[name] = e.result

        device.on_frame(inside)
        device.start()
        last = device.wait_frame(gk.Side.RIGHT, after_index=20)
        device.on_frame(None)
        assert not device.closed and last.index > 20
        device.stop()
    assert refused == {name: gk.Result.ERROR_BAD_STATE for name in ("stop", "close", "on_pose")}


def test_record_and_replay(tmp_path):
    path = str(tmp_path / "take.gkrec")
    with gk.open(FAST_RIGHT + "&frames=300") as device:
        with device.recording(path):
            device.start()
            last = list(device.frames(gk.Side.RIGHT))[-1]
        assert last.index == 300  # frames() ends with the stream
        deadline = time.monotonic() + 10
        while (device.link_state(gk.Side.RIGHT) != gk.LinkState.ENDED
               and time.monotonic() < deadline):
            time.sleep(0.005)
        assert device.link_state(gk.Side.RIGHT) == gk.LinkState.ENDED
        with pytest.raises(gk.GloveKitError) as e:
            device.record_stop()
        assert e.value.result == gk.Result.ERROR_BAD_STATE
    assert os.path.getsize(path) > 300 * 300
    with gk.open(f"replay://{path}?realtime=0") as replay:
        replay.start()
        seen = [f.index for f in replay.frames(gk.Side.RIGHT)]
    assert seen[-1] == 300
    with pytest.raises(gk.GloveKitError) as e:
        with gk.open(FAST_RIGHT) as device:
            device.record_start(str(tmp_path / "no" / "such" / "dir.gkrec"))
    assert e.value.result == gk.Result.ERROR_IO


def test_feed_runs_pushed_samples_through_the_engine():
    accel = np.tile([0.0, 0.0, 9.80665], (18, 1))
    gyro = np.zeros((18, 3))
    mag = np.tile([0.0, 25.0, -43.3], (18, 1))
    with gk.open("feed://?side=left") as device:
        device.start()
        for k in range(20):
            device.push_samples(gk.Side.LEFT, 10_000 * (k + 1), accel, gyro, mag)
        frame = device.latest_frame(gk.Side.LEFT)
        assert frame.index == 20 and frame.device_time_us == 200_000
        np.testing.assert_allclose(frame.accel_m_s2, accel, rtol=1e-6)
        assert frame.has_flag(gk.UnitFlag.ORIENTATION_VALID).all()
        with pytest.raises(gk.GloveKitError) as e:
            device.push_samples(gk.Side.LEFT, 100, accel, gyro, mag)  # back in time
        assert e.value.result == gk.Result.ERROR_INVALID_ARGUMENT
        assert "time" in e.value.message
        bad = accel.copy()
        bad[3, 0] = np.nan
        with pytest.raises(gk.GloveKitError) as e:
            device.push_samples(gk.Side.LEFT, 300_000, bad, gyro, mag)
        assert e.value.result == gk.Result.ERROR_INVALID_ARGUMENT


def test_body_measurements():
    with gk.open(FAST_RIGHT) as device:
        default = dataclasses.asdict(gk.BodyMeasurements())
        assert dataclasses.asdict(device.body_measurements) == pytest.approx(default)
        m = gk.BodyMeasurements(hand_length_m=0.2, forearm_length_m=0.28)
        device.body_measurements = m
        got = device.body_measurements
        assert got.hand_length_m == pytest.approx(0.2)
        assert got.forearm_length_m == pytest.approx(0.28)
        with pytest.raises(gk.GloveKitError) as e:
            device.body_measurements = gk.BodyMeasurements(hand_length_m=-1.0)
        assert e.value.result == gk.Result.ERROR_INVALID_ARGUMENT
        assert "hand_length" in e.value.message
        assert device.body_measurements.hand_length_m == pytest.approx(0.2)


def test_joint_limits_and_mode():
    with gk.open(FAST_RIGHT) as device:
        assert device.limit_mode == capi.LimitMode.CLAMP
        device.limit_mode = "measure"
        assert device.limit_mode == capi.LimitMode.MEASURE
        lo, hi = device.joint_limit("elbow_flexion")
        assert np.degrees(hi) == pytest.approx(150.0, abs=1e-4)
        device.set_joint_limit("index_pip_flexion", 0.0, np.radians(95.0))
        assert device.joint_limit(13) == pytest.approx((0.0, np.radians(95.0)))
        # Anatomical forearm pronation is -elbow_supination.
        device.set_joint_limit(4, np.radians(-70.0), np.radians(90.0),
                               capi.AngleConvention.ANATOMICAL)
        assert device.joint_limit(4) == pytest.approx((np.radians(-90.0), np.radians(70.0)))
        with pytest.raises(gk.GloveKitError) as e:
            device.set_joint_limit("index_pip_flexion", 1.0, 0.5)
        assert e.value.result == gk.Result.ERROR_INVALID_ARGUMENT
        assert "index_pip_flexion" in e.value.message
        with pytest.raises(gk.GloveKitError) as e:
            device.set_joint_limit(0, -1.0, 1.0, capi.AngleConvention.ANATOMICAL)
        assert "forward convention" in e.value.message
        assert device.joint_limit(13) == pytest.approx((0.0, np.radians(95.0)))
        with pytest.raises(ValueError):
            device.limit_mode = "loose"


def test_hand_geometry():
    with gk.open(FAST_RIGHT) as device:
        default = gk.HandGeometry.from_measurements()
        got = device.hand_geometry(gk.Side.RIGHT)
        assert got.finger_phalanx_length_m.shape == (4, 3)
        assert got.joint_radius_m.shape == (26,)
        np.testing.assert_allclose(got.finger_mcp_m, default.finger_mcp_m, atol=1e-7)
        # the middle finger's proximal phalanx: 0.277 of the hand length (docs/body-model.md)
        assert got.finger_phalanx_length_m[1, 0] == pytest.approx(0.277 * 0.185, rel=1e-6)
        changed = gk.HandGeometry.from_measurements()
        changed.finger_phalanx_length_m[0, 2] = 0.026
        changed.thumb_cmc_m[2] = -0.02
        device.set_hand_geometry(gk.Side.RIGHT, changed)
        got = device.hand_geometry(gk.Side.RIGHT)
        assert got.finger_phalanx_length_m[0, 2] == pytest.approx(0.026)
        assert got.thumb_cmc_m[2] == pytest.approx(-0.02)
        bad = gk.HandGeometry.from_measurements()
        bad.finger_mcp_m[2, 2] = 0.05  # the ring knuckle behind the wrist
        with pytest.raises(gk.GloveKitError) as e:
            device.set_hand_geometry(gk.Side.RIGHT, bad)
        assert e.value.result == gk.Result.ERROR_INVALID_ARGUMENT
        assert "fingers.ring.mcp_m[2]" in e.value.message
        assert device.hand_geometry(gk.Side.RIGHT).thumb_cmc_m[2] == pytest.approx(-0.02)
        bad.joint_radius_m = np.zeros(3)  # the wrong shape is the binding's ValueError
        with pytest.raises(ValueError):
            device.set_hand_geometry(gk.Side.RIGHT, bad)
        # body measurements rescale the hand from them
        device.body_measurements = gk.BodyMeasurements(hand_length_m=0.2)
        scaled = gk.HandGeometry.from_measurements(gk.BodyMeasurements(hand_length_m=0.2))
        np.testing.assert_allclose(device.hand_geometry(gk.Side.RIGHT).finger_phalanx_length_m,
                                   scaled.finger_phalanx_length_m, atol=1e-8)


def test_limit_modes_in_the_poses():
    """Measure mode reports an index PIP past a narrow limit and flags it; clamp mode holds it at
    the limit with both bits (docs/joint-angles.md "Limits and modes")."""
    pip = 13
    upper = np.radians(5.0)
    with gk.open("sim://?realtime=0&side=right&seed=2") as device:
        assert device.calibrate(gk.CalibrationKind.POSE, timeout_s=60).ok
        device.set_joint_limit("index_pip_flexion", np.radians(-5.0), upper)
        for mode in ("measure", "clamp"):
            device.limit_mode = mode
            last = device.wait_pose(gk.Side.RIGHT, timeout_s=10)
            poses = list(device.poses(gk.Side.RIGHT, count=200, after_index=last.index))
            beyond = [p for p in poses if p.dof_beyond_limit >> pip & 1]
            assert beyond, f"{mode}: the simulated PIP passes 5 deg"
            for p in poses:
                past = p.joint_angles_rad[pip] > upper + 1e-6
                if mode == "measure":
                    assert p.dof_at_limit == 0
                    assert past == bool(p.dof_beyond_limit >> pip & 1)
                else:
                    assert not past and p.dof_at_limit == p.dof_beyond_limit
            if mode == "measure":
                assert max(p.joint_angles_rad[pip] for p in beyond) > upper + np.radians(10)


def test_log_callback_receives_messages():
    messages = []
    gk.set_log_callback(lambda level, text: messages.append((level, text)), gk.LogLevel.INFO)
    try:
        with gk.open(FAST_RIGHT):
            pass
    finally:
        gk.set_log_callback(None)
    assert messages and all(isinstance(level, gk.LogLevel) for level, _ in messages)
    assert all(level >= gk.LogLevel.INFO for level, _ in messages)


def test_replacing_the_log_callback_from_inside_it_is_refused():
    """docs/threading.md: set_log_callback() waits for the running log callback; from inside it
    raises ERROR_BAD_STATE (0.12.2 hung there) and the callback stays."""
    refused, messages = [], []

    def inside(level, text):
        messages.append(text)
        try:
            gk.set_log_callback(None)
        except gk.GloveKitError as e:
            refused.append(e.result)

    gk.set_log_callback(inside, gk.LogLevel.INFO)
    try:
        with gk.open(FAST_RIGHT):
            pass
        with gk.open(FAST_RIGHT):
            pass
    finally:
        gk.set_log_callback(None)
    assert len(messages) >= 2 and refused == [gk.Result.ERROR_BAD_STATE] * len(messages)


def test_uri_is_what_was_opened_and_auto_falls_back_to_the_simulator(tmp_path, monkeypatch):
    with gk.open(FAST_RIGHT) as device:
        assert device.uri == FAST_RIGHT == device.requested_uri
    # A private socket nobody listens on (never the user's real service socket).
    monkeypatch.setenv("GLOVEKIT_SERVICE_SOCKET", str(tmp_path / "nobody.sock"))
    messages = []
    gk.set_log_callback(lambda level, text: messages.append((level, text)), gk.LogLevel.INFO)
    try:
        with gk.open("auto://?realtime=0&side=right") as device:
            assert device.requested_uri == "auto://?realtime=0&side=right"
            assert device.uri == "sim://?realtime=0&side=right"
            assert device.sides == [gk.Side.RIGHT]
    finally:
        gk.set_log_callback(None)
    assert any("auto://: no GloveKit service at " + str(tmp_path / "nobody.sock") in text
               for _, text in messages), messages


def test_pose_at_a_requested_time():
    """Device.pose_at (gk_device_get_pose_at): a frame's own pose, one between frames, one
    predicted, and the refusals past the prediction limit and before the history."""
    with gk.open("sim://?realtime=0&side=right&seed=4") as device:
        with pytest.raises(gk.GloveKitError) as refused:
            device.pose_at(gk.Side.RIGHT, gk.now_ns())
        assert refused.value.result == gk.Result.ERROR_BAD_STATE
        assert device.calibrate(gk.CalibrationKind.POSE, timeout_s=60).ok
        first = device.wait_pose(gk.Side.RIGHT, timeout_s=10)
        device.wait_pose(gk.Side.RIGHT, after_index=first.index + 10, timeout_s=10)
        device.stop()
        latest = device.latest_pose(gk.Side.RIGHT)
        pose, velocity = device.pose_at(gk.Side.RIGHT, latest.t_ns)
        assert pose.index == latest.index
        assert not pose.flags & (gk.PoseFlag.INTERPOLATED | gk.PoseFlag.PREDICTED)
        np.testing.assert_array_equal(pose.positions_m, latest.positions_m)
        assert velocity.valid.all() and velocity.linear_m_s.shape == (gk.JOINT_COUNT, 3)
        # The frame before the newest (realtime=0 squeezes the frames' host times together), and
        # halfway between the two.
        _, velocity = device.pose_at(gk.Side.RIGHT, latest.t_ns - 1)
        mid = (velocity.frame_t_ns[0] + latest.t_ns) // 2
        pose, velocity = device.pose_at(gk.Side.RIGHT, mid)
        assert pose.flags & gk.PoseFlag.INTERPOLATED and pose.t_ns == mid
        assert velocity.frame_t_ns[0] < pose.t_ns < velocity.frame_t_ns[1]
        pose, velocity = device.pose_at(gk.Side.RIGHT, latest.t_ns + 20_000_000)
        assert pose.flags & gk.PoseFlag.PREDICTED and velocity.prediction_ns == 20_000_000
        too_far = latest.t_ns + capi.GK_POSE_PREDICTION_LIMIT_NS + 1
        with pytest.raises(gk.GloveKitError) as refused:
            device.pose_at(gk.Side.RIGHT, too_far)
        assert refused.value.result == gk.Result.ERROR_TIMEOUT
        with pytest.raises(gk.GloveKitError) as refused:
            device.pose_at(gk.Side.RIGHT, latest.t_ns - 5_000_000_000)
        assert refused.value.result == gk.Result.ERROR_NOT_FOUND
