# SPDX-License-Identifier: Apache-2.0
"""The simulator's truth API and the offline orientation filter."""

import ctypes

import numpy as np

from . import capi
from ._core import (Closing, GloveKitError, call, check, encode, init_keep_level,
                    last_error_message, shutdown, struct_dtype)
from .capi import FilterFlag, Result, Side

_TRUTH_DTYPE = struct_dtype(capi.gk_sim_truth)
_BUFFER_BYTES = 1024  # "1024 always suffice" (gk_sim_hello, gk_sim_next_frame)


class SimTruth:
    """Ground truth of one side in one simulated frame (gk_sim_truth).

    Per unit (capi.Segment): ``q_world_from_imu``, ``q_body_from_imu`` (18, 4); the error-free
    calibrated samples ``accel_m_s2``, ``gyro_rad_s``, ``mag_uT`` (18, 3). Per joint
    (capi.Joint): ``positions_m`` (28, 3), ``orientations`` (28, 4), in the body frame.
    ``joint_angles_rad`` (27,)."""

    __slots__ = ("side", "t_s", "device_time_us", "sequence", "q_world_from_imu",
                 "q_body_from_imu", "accel_m_s2", "gyro_rad_s", "mag_uT", "positions_m",
                 "orientations", "joint_angles_rad")

    def __init__(self, struct):
        rec = np.frombuffer(bytes(struct), dtype=_TRUTH_DTYPE)[0]
        self.side = Side(int(rec["side"]))
        self.t_s = float(rec["t_s"])
        self.device_time_us = int(rec["device_time_us"])
        self.sequence = int(rec["sequence"])
        units = rec["units"]
        self.q_world_from_imu = np.array(units["q_world_from_imu"])
        self.q_body_from_imu = np.array(units["q_body_from_imu"])
        self.accel_m_s2 = np.array(units["sample"]["accel_m_s2"])
        self.gyro_rad_s = np.array(units["sample"]["gyro_rad_s"])
        self.mag_uT = np.array(units["sample"]["mag_uT"])
        self.positions_m = np.array(rec["joints"]["position_m"])
        self.orientations = np.array(rec["joints"]["orientation"])
        self.joint_angles_rad = np.array(rec["joint_angles_rad"])


class Simulator(Closing):
    """gk_sim: the simulated glove's wire bytes and ground truth, frame by frame. A second
    simulator (or a ``sim://`` device) with the same URI produces the same frames, so the
    truth of a device's frame with index k is the k-th next_frame() here."""

    def __init__(self, uri="sim://"):
        self._handle = ctypes.POINTER(capi.gk_sim)()
        r = capi.lib().gk_sim_open(ctypes.byref(self._handle), encode(uri))
        if r != Result.OK:
            raise GloveKitError(r, last_error_message(), "gk_sim_open")
        self.uri = uri
        self._buffer = (ctypes.c_uint8 * _BUFFER_BYTES)()
        self._truth = capi.gk_sim_truth.new()

    def close(self):
        if self._handle:
            capi.lib().gk_sim_close(self._handle)
            self._handle = ctypes.POINTER(capi.gk_sim)()

    def _live(self):
        if not self._handle:
            raise GloveKitError(Result.ERROR_BAD_STATE, "the simulator is closed", "Simulator")
        return self._handle

    def hello(self, side):
        """The device-info packet's wire bytes (the glove's hello)."""
        n = ctypes.c_uint32(0)
        call("gk_sim_hello", self._live(), int(side), self._buffer, _BUFFER_BYTES,
             ctypes.byref(n))
        return bytes(self._buffer[:n.value])

    def next_frame(self, side, truth=True):
        """Advances @p side by one frame: (wire bytes, SimTruth or None)."""
        n = ctypes.c_uint32(0)
        out = None
        if truth:
            self._truth.struct_size = ctypes.sizeof(capi.gk_sim_truth)
            out = ctypes.byref(self._truth)
        call("gk_sim_next_frame", self._live(), int(side), self._buffer, _BUFFER_BYTES,
             ctypes.byref(n), out)
        return bytes(self._buffer[:n.value]), (SimTruth(self._truth) if truth else None)

    def truths(self, side, count):
        """The truth of the side's next @p count frames, as a list of SimTruth."""
        return [self.next_frame(side)[1] for _ in range(count)]


def _vec3(name, v):
    a = np.ascontiguousarray(v, dtype=np.float64).reshape(-1)
    if a.shape != (3,):
        raise ValueError(f"{name} must have 3 elements, got shape {np.shape(v)}")
    return a


class OrientationFilter(Closing):
    """The engine's per-unit quaternion EKF (paper eqs. 10-22) for offline use: gyro, accel and
    optionally mag in (unit axes, SI), q_world_from_imu out (w, x, y, z), world = ENU."""

    def __init__(self, use_magnetometer=True, mag_delay_s=0.0):
        init_keep_level()
        self._handle = ctypes.POINTER(capi.gk_orientation_filter)()
        options = capi.gk_filter_options.new(use_magnetometer=1 if use_magnetometer else 0,
                                             mag_delay_s=float(mag_delay_s))
        r = capi.lib().gk_orientation_filter_create(ctypes.byref(self._handle),
                                                    ctypes.byref(options))
        if r != Result.OK:
            err = GloveKitError(r, last_error_message(), "gk_orientation_filter_create")
            shutdown()
            raise err
        self._q = (ctypes.c_double * 4)()
        self._flags = ctypes.c_uint32(0)

    def close(self):
        if self._handle:
            capi.lib().gk_orientation_filter_destroy(self._handle)
            self._handle = ctypes.POINTER(capi.gk_orientation_filter)()
            shutdown()

    def update(self, gyro_rad_s, accel_m_s2, mag_uT, dt_s):
        """One sample (mag_uT None: a 6D step); returns (q_world_from_imu (4,), FilterFlag)."""
        if not self._handle:
            raise GloveKitError(Result.ERROR_BAD_STATE, "the filter is closed",
                                "OrientationFilter")
        dptr = ctypes.POINTER(ctypes.c_double)
        g = _vec3("gyro_rad_s", gyro_rad_s)
        a = _vec3("accel_m_s2", accel_m_s2)
        m = None if mag_uT is None else _vec3("mag_uT", mag_uT)
        check(capi.lib().gk_orientation_filter_update(
            self._handle, self._q, ctypes.byref(self._flags), g.ctypes.data_as(dptr),
            a.ctypes.data_as(dptr), None if m is None else m.ctypes.data_as(dptr),
            float(dt_s)), "gk_orientation_filter_update")
        return np.array(self._q[:]), FilterFlag(self._flags.value)

    def run(self, gyro_rad_s, accel_m_s2, mag_uT, dt_s):
        """A whole recording: arrays (n, 3) (mag_uT may be None), dt_s a scalar or (n,);
        returns (q_world_from_imu (n, 4), flags (n,) uint32)."""
        gyro = np.asarray(gyro_rad_s, dtype=float)
        n = gyro.shape[0]
        accel = np.asarray(accel_m_s2, dtype=float).reshape(n, 3)
        mag = None if mag_uT is None else np.asarray(mag_uT, dtype=float).reshape(n, 3)
        dts = np.broadcast_to(np.asarray(dt_s, dtype=float), (n,))
        q = np.empty((n, 4))
        flags = np.empty(n, dtype=np.uint32)
        for i in range(n):
            q[i], f = self.update(gyro[i], accel[i], None if mag is None else mag[i], dts[i])
            flags[i] = int(f)
        return q, flags
