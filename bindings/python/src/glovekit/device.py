# SPDX-License-Identifier: Apache-2.0
"""The idiomatic device API: glovekit.open(uri) -> Device, frames and poses as numpy arrays."""

import contextlib
import ctypes
import dataclasses
import threading
import time

import numpy as np

from . import capi
from ._core import (CalibrationFailed, Closing, GloveKitError, _text, angle_convention, call, check,
                    encode, init_keep_level, last_error_message, shutdown, struct_dtype)
from .capi import (CalibrationFlag, CalibrationKind, CalibrationSource, LinkState, Result, Side)

_FRAME_DTYPE = struct_dtype(capi.gk_frame)
_POSE_DTYPE = struct_dtype(capi.gk_hand_pose)
_UNIT_DTYPE = struct_dtype(capi.gk_unit_sample)
_VELOCITY_DTYPE = struct_dtype(capi.gk_hand_velocity)

_NS_PER_S = 1_000_000_000


def _timeout_ns(timeout_s):
    return max(0, int(round(timeout_s * _NS_PER_S)))


class Frame:
    """One side's sample frame (gk_frame), copied out of the library.

    Arrays are indexed by capi.Segment: ``accel_m_s2``, ``gyro_rad_s``, ``mag_uT`` (18, 3),
    ``flags`` (18,) uint32 of capi.UnitFlag bits, ``q_world_from_imu`` (18, 4) as (w, x, y, z),
    world = East-North-Up (valid where flags has ORIENTATION_VALID)."""

    __slots__ = ("side", "index", "sequence", "unit_count", "device_time_us", "t_ns",
                 "received_ns", "accel_m_s2", "gyro_rad_s", "mag_uT", "flags",
                 "q_world_from_imu")

    def __init__(self, struct):
        rec = np.frombuffer(bytes(struct), dtype=_FRAME_DTYPE)[0]
        self.side = Side(int(rec["side"]))
        self.index = int(rec["index"])
        self.sequence = int(rec["sequence"])
        self.unit_count = int(rec["unit_count"])
        self.device_time_us = int(rec["device_time_us"])
        self.t_ns = int(rec["t_ns"])
        self.received_ns = int(rec["received_ns"])
        units = rec["units"]
        self.accel_m_s2 = np.array(units["accel_m_s2"])
        self.gyro_rad_s = np.array(units["gyro_rad_s"])
        self.mag_uT = np.array(units["mag_uT"])
        self.flags = np.array(units["flags"])
        self.q_world_from_imu = np.array(units["q_world_from_imu"])

    def has_flag(self, flag):
        """Per unit, whether @p flag (a capi.UnitFlag) is set: (18,) bool."""
        return (self.flags & int(flag)) != 0

    def __repr__(self):
        return (f"Frame(side={self.side.name}, index={self.index}, "
                f"device_time_us={self.device_time_us})")


class Pose:
    """The solved pose of one side (gk_hand_pose), in the body frame, metres.

    Indexed by capi.Joint: ``positions_m`` (28, 3), ``orientations`` (28, 4) of
    q_body_from_joint as (w, x, y, z), ``radii_m`` (28,), ``valid`` (28,) bool;
    ``joint_angles_rad`` (27,) in the device's Device.angle_convention, named by
    glovekit.dof_names(convention) (docs/joint-angles.md)."""

    __slots__ = ("side", "index", "t_ns", "device_time_us", "flags", "measured_units",
                 "dof_valid", "dof_at_limit", "joint_angles_rad", "positions_m", "orientations",
                 "radii_m", "valid", "dof_beyond_limit")

    def __init__(self, struct):
        rec = np.frombuffer(bytes(struct), dtype=_POSE_DTYPE)[0]
        self.side = Side(int(rec["side"]))
        self.index = int(rec["index"])
        self.t_ns = int(rec["t_ns"])
        self.device_time_us = int(rec["device_time_us"])
        self.flags = int(rec["flags"])
        self.measured_units = int(rec["measured_units"])
        self.dof_valid = int(rec["dof_valid"])
        self.dof_at_limit = int(rec["dof_at_limit"])
        #: Bit d: angle d is outside its joint limit (in LimitMode.CLAMP: was clamped).
        self.dof_beyond_limit = int(rec["dof_beyond_limit"])
        self.joint_angles_rad = np.array(rec["joint_angles_rad"])
        joints = rec["joints"]
        self.positions_m = np.array(joints["position_m"])
        self.orientations = np.array(joints["orientation"])
        self.radii_m = np.array(joints["radius_m"])
        self.valid = np.array(joints["valid"]) != 0

    def position(self, joint):
        return self.positions_m[int(joint)]

    def __repr__(self):
        return f"Pose(side={self.side.name}, index={self.index})"


class HandVelocity:
    """The joint velocities of a pose from Device.pose_at() (gk_hand_velocity), body frame, as
    XrHandJointVelocityEXT carries them: ``linear_m_s`` (28, 3), ``angular_rad_s`` (28, 3),
    ``valid`` (28,) bool, indexed by capi.Joint; ``frame_t_ns`` the older and newer solved frame
    the pose came from, ``prediction_ns`` how far past the newest it was predicted (0: not)."""

    __slots__ = ("side", "t_ns", "frame_t_ns", "prediction_ns", "linear_m_s", "angular_rad_s",
                 "valid")

    def __init__(self, struct):
        rec = np.frombuffer(bytes(struct), dtype=_VELOCITY_DTYPE)[0]
        self.side = Side(int(rec["side"]))
        self.t_ns = int(rec["t_ns"])
        self.frame_t_ns = (int(rec["frame_t_ns"][0]), int(rec["frame_t_ns"][1]))
        self.prediction_ns = int(rec["prediction_ns"])
        joints = rec["joints"]
        self.linear_m_s = np.array(joints["linear_m_s"])
        self.angular_rad_s = np.array(joints["angular_rad_s"])
        self.valid = np.array(joints["valid"]) != 0

    def __repr__(self):
        return f"HandVelocity(side={self.side.name}, t_ns={self.t_ns})"


class FrameRecords:
    """Frames kept by Device.on_frame_records()."""

    def __init__(self):
        self._chunks = []  # list.append is atomic: the stream threads append, we read

    def __len__(self):
        return len(self._chunks)

    def records(self):
        """The frames so far as a numpy structured array with gk_frame's layout."""
        return np.frombuffer(b"".join(list(self._chunks)), dtype=_FRAME_DTYPE).copy()

    def frames(self):
        """The frames so far as Frame objects."""
        return [Frame(capi.gk_frame.from_buffer_copy(c)) for c in list(self._chunks)]


@dataclasses.dataclass
class DeviceInfo:
    uri: str
    name: str
    serial: str


@dataclasses.dataclass
class GloveInfo:
    side: Side
    serial: str
    firmware_version: int
    hardware_id: int
    protocol_version: int
    unit_count: int
    rate_hz: float
    gyro_range_rad_s: float
    accel_range_m_s2: float


@dataclasses.dataclass
class Stats:
    side: Side
    frames: int
    bytes: int
    crc_errors: int
    framing_errors: int
    bytes_skipped: int
    gaps: int
    frames_lost: int
    disconnects: int
    rate_hz: float
    unit_flags: np.ndarray


@dataclasses.dataclass
class BodyMeasurements:
    hand_length_m: float = 0.185
    hand_width_m: float = 0.085
    forearm_length_m: float = 0.265
    upper_arm_length_m: float = 0.300
    shoulder_width_m: float = 0.360


_GEOMETRY_FIELDS = (("finger_metacarpal_base_m", (4, 3)), ("finger_mcp_m", (4, 3)),
                    ("finger_phalanx_length_m", (4, 3)), ("thumb_cmc_m", (3,)),
                    ("thumb_length_m", (3,)), ("joint_radius_m", (26,)))


@dataclasses.dataclass
class HandGeometry:
    """Every length of one hand of the model, metres (docs/body-model.md; C gk_hand_geometry).

    Points are in the hand frame of the RIGHT hand, also for the left side: origin the wrist
    joint centre, -Z towards the middle fingertip, +Y out of the back of the hand, +X towards the
    little finger. Finger rows: index, middle, ring, little; phalanx columns: proximal,
    intermediate, distal; thumb lengths: metacarpal, proximal, distal; joint radii by gk.Joint.
    """
    finger_metacarpal_base_m: np.ndarray  # (4, 3)
    finger_mcp_m: np.ndarray              # (4, 3)
    finger_phalanx_length_m: np.ndarray   # (4, 3)
    thumb_cmc_m: np.ndarray               # (3,)
    thumb_length_m: np.ndarray            # (3,)
    joint_radius_m: np.ndarray            # (26,)

    @classmethod
    def from_measurements(cls, measurements=None):
        """The model's default geometry for `measurements` (default: BodyMeasurements())."""
        m = capi.gk_body_measurements.new(
            **dataclasses.asdict(measurements or BodyMeasurements()))
        g = capi.gk_hand_geometry.new()
        call("gk_hand_geometry_from_measurements", ctypes.byref(m), ctypes.byref(g))
        return cls._from_c(g)

    @classmethod
    def _from_c(cls, g):
        return cls(**{name: np.ctypeslib.as_array(getattr(g, name)).astype(np.float64).reshape(shape)
                      for name, shape in _GEOMETRY_FIELDS})

    def _to_c(self):
        g = capi.gk_hand_geometry.new()
        for name, shape in _GEOMETRY_FIELDS:
            value = np.asarray(getattr(self, name), dtype=np.float64)
            if value.shape != shape:
                raise ValueError(f"HandGeometry.{name} must have shape {shape}, got {value.shape}")
            np.ctypeslib.as_array(getattr(g, name))[...] = value.astype(np.float32)
        return g


@dataclasses.dataclass
class CalibrationStatus:
    kind: CalibrationKind
    side: Side
    step: int
    progress: float
    still_s: float
    done: bool
    frames: int
    unit_progress: np.ndarray  # (18,) 0..1
    unit_done: np.ndarray      # (18,) bool
    reason: str = ""           # why the side waits: the unit that moves and how fast, ...


@dataclasses.dataclass
class UnitResult:
    accepted: bool
    residual: float
    reason: str


@dataclasses.dataclass
class CalibrationReport:
    kind: CalibrationKind
    ok: bool
    heading_rad: float
    message: str
    side_present: tuple
    units: dict  # {Side: [UnitResult] * 18} for the sides present

    @classmethod
    def from_struct(cls, r):
        units = {}
        for s in (Side.LEFT, Side.RIGHT):
            if r.side_present[s]:
                units[s] = [UnitResult(bool(u.accepted), float(u.residual), _text(u.reason))
                            for u in r.units[s]]
        return cls(CalibrationKind(r.kind), bool(r.ok), float(r.heading_rad), _text(r.message),
                   (bool(r.side_present[0]), bool(r.side_present[1])), units)


@dataclasses.dataclass
class UnitDetail:
    side: Side
    segment: capi.Segment
    kind: CalibrationKind
    progress: float
    done: bool
    samples: int
    accel_coverage: float
    mag_coverage: float
    rest_samples: int
    result_kind: CalibrationKind
    accepted: bool
    accel_residual: float
    mag_residual: float
    result_accel_coverage: float
    result_mag_coverage: float
    gyro_bias_rad_s: np.ndarray
    gyro_bias_std_rad_s: float
    reason: str


@dataclasses.dataclass
class CalibrationInfo:
    side: Side
    source: CalibrationSource
    calibrated_units: int
    pose_source: CalibrationSource
    has_pose: bool
    unsaved: bool
    created_utc: str
    path: str
    device_copy: bool
    message: str


def enumerate_devices():
    """The devices that can be opened (gk_enumerate_devices(), two-call idiom)."""
    with _initialised():
        lib = capi.lib()
        count = ctypes.c_uint32(0)
        check(lib.gk_enumerate_devices(None, 0, ctypes.byref(count)), "gk_enumerate_devices")
        while True:
            n = count.value
            infos = (capi.gk_device_info * max(n, 1))()
            for i in infos:
                i.struct_size = ctypes.sizeof(capi.gk_device_info)
            r = lib.gk_enumerate_devices(infos, n, ctypes.byref(count))
            if r == Result.ERROR_BUFFER_TOO_SMALL:
                continue  # a device appeared between the two calls
            check(r, "gk_enumerate_devices")
            return [DeviceInfo(_text(i.uri), _text(i.name), _text(i.serial))
                    for i in infos[:count.value]]


@contextlib.contextmanager
def _initialised():
    init_keep_level()
    try:
        yield
    finally:
        shutdown()


def open(uri="auto://"):  # noqa: A001 - the natural name: glovekit.open(uri)
    """Opens a device by URI (gk_device_open()); use it as a context manager. The default,
    ``auto://``, is the local GloveKit service when one runs, else the simulator; ``uri`` on the
    device says which was opened."""
    return Device(uri)


class Device(Closing):
    """An open device (one or two gloves). Holds one gk_init() from open to close.

    Callbacks (on_frame, on_pose, on_link) run on the library's stream threads; an exception
    they raise is kept in ``callback_errors`` (it cannot cross into C) and re-raised by stop()
    and close()."""

    def __init__(self, uri="auto://"):
        init_keep_level()
        self._handle = ctypes.POINTER(capi.gk_device)()
        r = capi.lib().gk_device_open(ctypes.byref(self._handle), encode(uri))
        if r != Result.OK:
            err = GloveKitError(r, last_error_message(), "gk_device_open")
            shutdown()
            raise err
        self.requested_uri = uri
        self.uri = self._opened_uri()  # gk_device_get_uri(): auto:// resolved
        self._callbacks = {}  # kind -> the CFUNCTYPE object the library holds
        self._lock = threading.Lock()
        self.callback_errors = []

    # --- lifetime -------------------------------------------------------------------------------

    @property
    def handle(self):
        if not self._handle:
            raise GloveKitError(Result.ERROR_BAD_STATE, "the device is closed", "Device")
        return self._handle

    @property
    def closed(self):
        return not self._handle

    def close(self):
        """Stops streaming and frees the device. From one of this device's own callbacks it
        raises GloveKitError (ERROR_BAD_STATE) and the device stays open (closing waits for the
        running callback: docs/threading.md)."""
        if self._handle:
            r = capi.lib().gk_device_close(self._handle)  # stops streaming: no callback after it
            if r != Result.OK:
                # Refused (from a callback): the device still calls the callbacks kept here.
                raise GloveKitError(r, last_error_message(), "gk_device_close")
            self._handle = ctypes.POINTER(capi.gk_device)()
            self._callbacks.clear()
            shutdown()
        self._raise_callback_errors()

    def start(self):
        call("gk_device_start", self.handle)
        return self

    def stop(self):
        call("gk_device_stop", self.handle)
        self._raise_callback_errors()

    def _raise_callback_errors(self):
        if self.callback_errors:
            first = self.callback_errors[0]
            self.callback_errors = []
            raise first

    # --- identity and state ---------------------------------------------------------------------

    def _opened_uri(self):
        length = ctypes.c_uint32(0)
        r = capi.lib().gk_device_get_uri(self.handle, None, 0, ctypes.byref(length))
        if r not in (Result.OK, Result.ERROR_BUFFER_TOO_SMALL):
            raise GloveKitError(r, last_error_message(), "gk_device_get_uri")
        buffer = ctypes.create_string_buffer(length.value + 1)
        call("gk_device_get_uri", self.handle, buffer, len(buffer), ctypes.byref(length))
        return buffer.value.decode("utf-8")

    def has_side(self, side):
        return bool(capi.lib().gk_device_has_side(self.handle, int(side)))

    @property
    def sides(self):
        return [s for s in (Side.LEFT, Side.RIGHT) if self.has_side(s)]

    def glove_info(self, side):
        i = capi.gk_glove_info.new()
        call("gk_device_get_glove_info", self.handle, int(side), ctypes.byref(i))
        return GloveInfo(Side(i.side), _text(i.serial), i.firmware_version, i.hardware_id,
                         i.protocol_version, i.unit_count, i.rate_hz, i.gyro_range_rad_s,
                         i.accel_range_m_s2)

    def stats(self, side):
        s = capi.gk_stats.new()
        call("gk_device_get_stats", self.handle, int(side), ctypes.byref(s))
        return Stats(Side(s.side), s.frames, s.bytes, s.crc_errors, s.framing_errors,
                     s.bytes_skipped, s.gaps, s.frames_lost, s.disconnects, s.rate_hz,
                     np.array(s.unit_flags, dtype=np.uint32))

    def link_state(self, side):
        state = capi.gk_link_state()
        call("gk_device_get_link_state", self.handle, int(side), ctypes.byref(state))
        return LinkState(state.value)

    # --- frames ---------------------------------------------------------------------------------

    def latest_frame(self, side):
        f = capi.gk_frame.new()
        call("gk_device_get_latest_frame", self.handle, int(side), ctypes.byref(f))
        return Frame(f)

    def wait_frame(self, side, after_index=0, timeout_s=2.0):
        """The first frame with index > after_index; GloveKitError TIMEOUT / DISCONNECTED."""
        f = capi.gk_frame.new()
        call("gk_device_wait_frame", self.handle, int(side), int(after_index),
             _timeout_ns(timeout_s), ctypes.byref(f))
        return Frame(f)

    def frame_records(self, side, until, timeout_s=2.0):
        """Like frames(), but fast: the frames as one numpy structured array with the layout of
        gk_frame (fields ``index``, ``device_time_us``, ``units['accel_m_s2']``, ...), taken until
        ``until(records_so_far: int, last_index: int)`` returns True or the stream ends. The
        per-frame work is one copy, so a stream faster than real time is sampled densely."""
        lib = capi.lib()
        f = capi.gk_frame.new()
        handle, s, t_ns = self.handle, int(side), _timeout_ns(timeout_s)
        chunks, after = [], 0
        while not until(len(chunks), after):
            r = lib.gk_device_wait_frame(handle, s, after, t_ns, ctypes.byref(f))
            if r == Result.ERROR_DISCONNECTED:
                break
            check(r, "gk_device_wait_frame")
            after = f.index
            chunks.append(bytes(f))
        return np.frombuffer(b"".join(chunks), dtype=_FRAME_DTYPE).copy()

    def frames(self, side, count=None, timeout_s=2.0, after_index=0):
        """Iterates over the side's frames as they arrive (each newer than the last, the first
        newer than @p after_index), until @p count frames or the end of the stream (a
        recording's end, a stop). A frame that arrives while the program is busy elsewhere may
        be skipped: use on_frame() for every frame."""
        after, n = int(after_index), 0
        while count is None or n < count:
            try:
                frame = self.wait_frame(side, after, timeout_s)
            except GloveKitError as e:
                if e.result == Result.ERROR_DISCONNECTED:
                    return
                raise
            after = frame.index
            n += 1
            yield frame

    def _set_callback(self, kind, c_function, cb_type, trampoline):
        if trampoline is None:
            call(c_function, self.handle, cb_type(), None)
            self._callbacks.pop(kind, None)
            return
        cb = cb_type(trampoline)
        call(c_function, self.handle, cb, None)
        # The library stopped calling the previous one when the setter returned.
        self._callbacks[kind] = cb

    def _guard(self, fn):
        def run(*args):
            try:
                fn(*args)
            except BaseException as e:  # noqa: BLE001 - kept and re-raised by stop()/close()
                with self._lock:
                    self.callback_errors.append(e)
        return run

    def on_frame(self, callback):
        """Calls ``callback(frame: Frame)`` for every frame of both sides (None: no callback)."""
        if callback is None:
            return self._set_callback("frame", "gk_device_set_frame_callback",
                                      capi.gk_frame_callback, None)
        guarded = self._guard(callback)
        return self._set_callback("frame", "gk_device_set_frame_callback",
                                  capi.gk_frame_callback,
                                  lambda _d, frame, _p: guarded(Frame(frame.contents)))

    def on_frame_records(self, side=None):
        """Keeps every frame (of @p side, or of both sides) from the frame callback, as fast
        as a Python callback can: one copy per frame. Returns a FrameRecords whose records()
        is one numpy structured array with gk_frame's layout (``index``, ``device_time_us``,
        ``units['accel_m_s2']``, ...). Replaces any frame callback."""
        store = FrameRecords()
        size = ctypes.sizeof(capi.gk_frame)
        chunks = store._chunks
        want = None if side is None else int(side)

        def keep(_device, frame, _payload):
            if want is None or frame.contents.side == want:
                chunks.append(ctypes.string_at(frame, size))

        self._set_callback("frame", "gk_device_set_frame_callback", capi.gk_frame_callback,
                           keep)
        return store

    def on_pose(self, callback):
        """Calls ``callback(pose: Pose)`` for every solved pose (None: no callback)."""
        if callback is None:
            return self._set_callback("pose", "gk_device_set_pose_callback",
                                      capi.gk_pose_callback, None)
        guarded = self._guard(callback)
        return self._set_callback("pose", "gk_device_set_pose_callback", capi.gk_pose_callback,
                                  lambda _d, pose, _p: guarded(Pose(pose.contents)))

    def on_link(self, callback):
        """Calls ``callback(side: Side, state: LinkState, message: str)`` on every link change."""
        if callback is None:
            return self._set_callback("link", "gk_device_set_link_callback",
                                      capi.gk_link_callback, None)
        guarded = self._guard(callback)
        return self._set_callback(
            "link", "gk_device_set_link_callback", capi.gk_link_callback,
            lambda _d, side, state, message, _p: guarded(Side(side), LinkState(state),
                                                         _text(message)))

    # --- recording and feeding ------------------------------------------------------------------

    def record_start(self, path):
        call("gk_device_record_start", self.handle, encode(path))

    def record_stop(self):
        call("gk_device_record_stop", self.handle)

    @contextlib.contextmanager
    def recording(self, path):
        """``with device.recording("take.gkrec"): ...`` records the raw stream of the block."""
        self.record_start(path)
        try:
            yield path
        finally:
            self.record_stop()

    def push_samples(self, side, device_time_us, accel_m_s2, gyro_rad_s, mag_uT, flags=None):
        """Runs one frame of calibrated samples through the engine (``feed://`` devices):
        arrays of shape (n, 3) for n = 1..18 units in capi.Segment order."""
        accel = np.asarray(accel_m_s2, dtype=np.float32).reshape(-1, 3)
        n = accel.shape[0]
        gyro = np.asarray(gyro_rad_s, dtype=np.float32).reshape(n, 3)
        mag = np.asarray(mag_uT, dtype=np.float32).reshape(n, 3)
        fl = np.zeros(n, np.uint32) if flags is None else np.asarray(flags, np.uint32).reshape(n)
        units = np.zeros(n, dtype=_UNIT_DTYPE)
        units["accel_m_s2"], units["gyro_rad_s"], units["mag_uT"], units["flags"] = (
            accel, gyro, mag, fl)
        buf = (capi.gk_unit_sample * n).from_buffer_copy(units.tobytes())
        call("gk_device_push_samples", self.handle, int(side), int(device_time_us), buf, n)

    # --- poses ----------------------------------------------------------------------------------

    @property
    def body_measurements(self):
        m = capi.gk_body_measurements.new()
        call("gk_device_get_body_measurements", self.handle, ctypes.byref(m))
        return BodyMeasurements(m.hand_length_m, m.hand_width_m, m.forearm_length_m,
                                m.upper_arm_length_m, m.shoulder_width_m)

    @body_measurements.setter
    def body_measurements(self, value):
        m = capi.gk_body_measurements.new(**dataclasses.asdict(value))
        call("gk_device_set_body_measurements", self.handle, ctypes.byref(m))

    @property
    def angle_convention(self):
        """The convention of the poses' joint angles (gk_device_set_angle_convention), a
        capi.AngleConvention; set it to one, its value or its name ("forward", "anatomical")."""
        c = capi.gk_angle_convention(0)
        call("gk_device_get_angle_convention", self.handle, ctypes.byref(c))
        return capi.AngleConvention(c.value)

    @angle_convention.setter
    def angle_convention(self, value):
        call("gk_device_set_angle_convention", self.handle, int(angle_convention(value)))

    @property
    def limit_mode(self):
        """What the joint limits do (gk_device_set_limit_mode), a capi.LimitMode; set it to one,
        its value or its name ("clamp", "measure")."""
        m = capi.gk_limit_mode(0)
        call("gk_device_get_limit_mode", self.handle, ctypes.byref(m))
        return capi.LimitMode(m.value)

    @limit_mode.setter
    def limit_mode(self, value):
        if isinstance(value, str):
            try:
                value = capi.LimitMode[value.upper()]
            except KeyError:
                raise ValueError(f"limit mode {value!r} is not 'clamp' or 'measure'") from None
        call("gk_device_set_limit_mode", self.handle, int(value))

    @staticmethod
    def _dof_index(dof):
        if isinstance(dof, str):
            from ._core import dof_names
            names = dof_names()
            if dof not in names:
                raise ValueError(f"{dof!r} is not a joint angle name (glovekit.dof_names())")
            return names.index(dof)
        return int(dof)

    def joint_limit(self, dof, convention=capi.AngleConvention.FORWARD):
        """The limit (lower_rad, upper_rad) of joint angle @p dof (index or forward name) in
        @p convention (gk_device_get_joint_limit)."""
        lo, hi = ctypes.c_float(0.0), ctypes.c_float(0.0)
        call("gk_device_get_joint_limit", self.handle, int(convention), self._dof_index(dof),
             ctypes.byref(lo), ctypes.byref(hi))
        return lo.value, hi.value

    def set_joint_limit(self, dof, lower_rad, upper_rad,
                        convention=capi.AngleConvention.FORWARD):
        """Sets the limit of joint angle @p dof (index or forward name) in @p convention, rad,
        both sides (gk_device_set_joint_limit); a bad one raises GloveKitError naming the DOF."""
        call("gk_device_set_joint_limit", self.handle, int(convention), self._dof_index(dof),
             float(lower_rad), float(upper_rad))

    def hand_geometry(self, side):
        """The gk.HandGeometry in use on `side` (gk_device_get_hand_geometry)."""
        g = capi.gk_hand_geometry.new()
        call("gk_device_get_hand_geometry", self.handle, int(side), ctypes.byref(g))
        return HandGeometry._from_c(g)

    def set_hand_geometry(self, side, geometry):
        """Sets every length of `side`'s hand (gk_device_set_hand_geometry); setting
        body_measurements later replaces it by HandGeometry.from_measurements()."""
        g = geometry._to_c()
        call("gk_device_set_hand_geometry", self.handle, int(side), ctypes.byref(g))

    def latest_pose(self, side):
        p = capi.gk_hand_pose.new()
        call("gk_device_get_latest_pose", self.handle, int(side), ctypes.byref(p))
        return Pose(p)

    def pose_at(self, side, t_ns):
        """The pose of `side` at `t_ns` on the glovekit.now_ns() clock (gk_device_get_pose_at):
        a frame's own, interpolated between frames (PoseFlag.INTERPOLATED) or predicted up to
        GK_POSE_PREDICTION_LIMIT_NS past the newest (PoseFlag.PREDICTED); returns
        (Pose, HandVelocity). Raises GloveKitError: ERROR_TIMEOUT beyond the prediction limit (the
        stream is late or stopped), ERROR_NOT_FOUND before the history kept (docs/pose.md)."""
        p = capi.gk_hand_pose.new()
        v = capi.gk_hand_velocity.new()
        call("gk_device_get_pose_at", self.handle, int(side), int(t_ns), ctypes.byref(p),
             ctypes.byref(v))
        return Pose(p), HandVelocity(v)

    def wait_pose(self, side, after_index=0, timeout_s=2.0):
        p = capi.gk_hand_pose.new()
        call("gk_device_wait_pose", self.handle, int(side), int(after_index),
             _timeout_ns(timeout_s), ctypes.byref(p))
        return Pose(p)

    def poses(self, side, count=None, timeout_s=2.0, after_index=0):
        """Iterates over solved poses (each newer than @p after_index) as frames() does."""
        after, n = int(after_index), 0
        while count is None or n < count:
            try:
                pose = self.wait_pose(side, after, timeout_s)
            except GloveKitError as e:
                if e.result == Result.ERROR_DISCONNECTED:
                    return
                raise
            after = pose.index
            n += 1
            yield pose

    # --- calibration ----------------------------------------------------------------------------

    def calibration_start(self, kind, auto_finish=False):
        flags = int(CalibrationFlag.AUTO_FINISH) if auto_finish else 0
        call("gk_calibration_start", self.handle, int(kind), flags)

    def calibration_status(self, side):
        s = capi.gk_calibration_status.new()
        call("gk_calibration_get_status", self.handle, int(side), ctypes.byref(s))
        return CalibrationStatus(CalibrationKind(s.kind), Side(s.side), s.step, s.progress,
                                 s.still_s, bool(s.done), s.frames,
                                 np.array([u.progress for u in s.units]),
                                 np.array([bool(u.done) for u in s.units]),
                                 s.reason.decode("utf-8", "replace"))

    def calibration_finish(self):
        """Solves and applies the running run; CalibrationFailed (with .report) if refused."""
        r = capi.gk_calibration_report.new()
        result = capi.lib().gk_calibration_finish(self.handle, ctypes.byref(r))
        if result == Result.ERROR_CALIBRATION_FAILED:
            raise CalibrationFailed(result, last_error_message(), "gk_calibration_finish",
                                    CalibrationReport.from_struct(r))
        check(result, "gk_calibration_finish")
        return CalibrationReport.from_struct(r)

    def recenter(self, timeout_s=3.0):
        """gk_device_recenter(): re-centre from one still pose (docs/calibration.md "Re-centre").

        The user faces the new forward direction, arms hanging, palms facing the thighs, and keeps
        still for about 1 s from the call, which blocks for that second (at most ``timeout_s``).
        Returns how far the direction the user faces turned, clockwise seen from above, radians.
        Raises GloveKitError: ERROR_BAD_STATE without a pose calibration or before start();
        ERROR_CALIBRATION_FAILED naming the unit that moved (nothing changed); ERROR_TIMEOUT.
        """
        change = ctypes.c_float(0.0)
        call("gk_device_recenter", self.handle, _timeout_ns(timeout_s), ctypes.byref(change))
        return float(change.value)

    def calibration_cancel(self):
        call("gk_calibration_cancel", self.handle)

    def calibration_report(self):
        r = capi.gk_calibration_report.new()
        call("gk_calibration_get_report", self.handle, ctypes.byref(r))
        return CalibrationReport.from_struct(r)

    def calibration_unit_detail(self, side, segment):
        d = capi.gk_calibration_unit_detail.new()
        call("gk_calibration_get_unit_detail", self.handle, int(side), int(segment),
             ctypes.byref(d))
        return UnitDetail(Side(d.side), capi.Segment(d.segment), CalibrationKind(d.kind),
                          d.progress, bool(d.done), d.samples, d.accel_coverage,
                          d.mag_coverage, d.rest_samples, CalibrationKind(d.result_kind),
                          bool(d.accepted), d.accel_residual, d.mag_residual,
                          d.result_accel_coverage, d.result_mag_coverage,
                          np.array(d.gyro_bias_rad_s, dtype=float), d.gyro_bias_std_rad_s,
                          _text(d.reason))

    def calibration_info(self, side):
        i = capi.gk_calibration_info.new()
        call("gk_calibration_get_info", self.handle, int(side), ctypes.byref(i))
        return CalibrationInfo(Side(i.side), CalibrationSource(i.source), i.calibrated_units,
                               CalibrationSource(i.pose_source), bool(i.has_pose),
                               bool(i.unsaved), _text(i.created_utc), _text(i.path),
                               bool(i.device_copy), _text(i.message))

    def calibration_save(self, directory=None):
        call("gk_calibration_save", self.handle, encode(directory))

    def calibration_load(self, directory=None):
        call("gk_calibration_load", self.handle, encode(directory))

    def calibration_reset(self, directory=None):
        call("gk_calibration_reset", self.handle, encode(directory))

    def calibrate(self, kind, progress=None, timeout_s=120.0, poll_s=0.02):
        """Runs one calibration to its end: starts @p kind (also streaming, if not started),
        calls ``progress(status_by_side: dict[Side, CalibrationStatus])`` while the user
        follows the steps, and finishes once every glove is done. Returns the
        CalibrationReport; CalibrationFailed if refused, GloveKitError TIMEOUT if the gloves are
        not done within @p timeout_s (the run is cancelled then)."""
        self.calibration_start(kind)
        try:
            self.start()
        except GloveKitError as e:
            if e.result != Result.ERROR_BAD_STATE:  # already streaming is fine
                self.calibration_cancel()
                raise
        deadline = time.monotonic() + timeout_s
        sides = self.sides
        while True:
            status = {s: self.calibration_status(s) for s in sides}
            if progress is not None:
                progress(status)
            if all(st.done for st in status.values()):
                return self.calibration_finish()
            if time.monotonic() > deadline:
                self.calibration_cancel()
                raise GloveKitError(Result.ERROR_TIMEOUT,
                                    f"calibration {CalibrationKind(kind).name} not done after "
                                    f"{timeout_s} s", "Device.calibrate")
            time.sleep(poll_s)
