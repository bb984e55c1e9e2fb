# SPDX-License-Identifier: Apache-2.0
"""Errors, library lifetime, names and small helpers shared by the idiomatic layer."""

import ctypes
import threading

import numpy as np

from . import capi
from .capi import LogLevel, Result


class GloveKitError(Exception):
    """A GloveKit call failed: ``result`` is the gk_result, ``message`` what
    gk_last_error_message() said on the failing thread, ``function`` the C function."""

    def __init__(self, result, message, function):
        try:
            self.result = Result(result)
        except ValueError:
            self.result = result
        self.message = message
        self.function = function
        name = self.result.name if isinstance(self.result, Result) else str(result)
        super().__init__(f"{function}: GK_{name}" + (f": {message}" if message else ""))


class CalibrationFailed(GloveKitError):
    """gk_calibration_finish() refused the run; ``report`` says which unit and why."""

    def __init__(self, result, message, function, report):
        super().__init__(result, message, function)
        self.report = report


def _text(raw):
    return raw.decode("utf-8", "replace") if raw is not None else ""


def last_error_message():
    """gk_last_error_message() of the calling thread."""
    return _text(capi.lib().gk_last_error_message())


def check(result, function):
    """Raises GloveKitError unless @p result is GK_OK; returns it otherwise."""
    if result != Result.OK:
        raise GloveKitError(result, last_error_message(), function)
    return result


def call(name, *args):
    """Calls the C function @p name and raises on a failed gk_result."""
    return check(getattr(capi.lib(), name)(*args), name)


def encode(text):
    if text is None:
        return None
    if isinstance(text, bytes):
        return text
    return str(text).encode("utf-8")


# --- Version -------------------------------------------------------------------------------------

def version():
    """The loaded library's packed version (gk_version())."""
    return int(capi.lib().gk_version())


def version_string():
    return _text(capi.lib().gk_version_string())


def check_version():
    """Raises GloveKitError (VERSION_MISMATCH) if the loaded library cannot run this binding:
    another major version, or older than the header the binding was written from."""
    loaded = version()
    major, minor, patch = capi.version_parts(loaded)
    if major != capi.GK_VERSION_MAJOR or loaded < capi.GK_VERSION:
        raise GloveKitError(Result.ERROR_VERSION_MISMATCH,
                            f"the library is {major}.{minor}.{patch}, this binding needs "
                            f"{capi.GK_VERSION_MAJOR}.{capi.GK_VERSION_MINOR}.x or newer",
                            "gk_version")


def result_string(result):
    return _text(capi.lib().gk_result_string(int(result)))


# --- Library lifetime ----------------------------------------------------------------------------

def init(log_level=LogLevel.WARNING):
    """gk_init(): one more user of the library (calls nest). Devices opened by glovekit.open()
    do this themselves."""
    check_version()
    options = capi.gk_init_options.new(log_level=int(log_level))
    call("gk_init", ctypes.byref(options))


def init_keep_level():
    """gk_init(NULL): one more user, keeping the current log level."""
    check_version()
    call("gk_init", None)


def shutdown():
    call("gk_shutdown")


def is_initialized():
    return bool(capi.lib().gk_is_initialized())


class Closing:
    """The ``with`` block and the finaliser of a class that owns a library handle in
    ``self._handle`` (a NULL ctypes pointer once closed) and frees it in ``close()``: leaving the
    block closes it, and so does garbage collection of a live one."""

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False

    def __del__(self):
        try:
            if getattr(self, "_handle", None):
                self.close()
        except Exception:  # noqa: BLE001 - nothing to report to at interpreter exit
            pass


class Library:
    """``with glovekit.Library(): ...`` holds one gk_init() for the block."""

    def __init__(self, log_level=None):
        self._level = log_level

    def __enter__(self):
        if self._level is None:
            init_keep_level()
        else:
            init(self._level)
        return self

    def __exit__(self, *exc):
        shutdown()
        return False


# --- Logging -------------------------------------------------------------------------------------

_log_lock = threading.Lock()
_log_callback = None  # the CFUNCTYPE object the library holds: kept alive here
_log_thread = threading.local()  # .inside: this thread runs the log callback


def set_log_callback(callback, min_level=LogLevel.WARNING):
    """Sends the library's log messages of ``min_level`` and above to
    ``callback(level: LogLevel, message: str)``; None sends them to standard error again (at
    ``min_level``). Called on library threads, under the library's logger lock: the callback
    cannot call set_log_callback() (it raises GloveKitError ERROR_BAD_STATE there)."""
    global _log_callback
    if getattr(_log_thread, "inside", False):
        # Checked before _log_lock: a set_log_callback() on another thread may hold it while it
        # waits for this very callback to return.
        raise GloveKitError(Result.ERROR_BAD_STATE,
                            "set_log_callback: called from the log callback, which it would wait "
                            "for (docs/threading.md)", "gk_set_log_callback")
    with _log_lock:
        if callback is None:
            call("gk_set_log_callback", capi.gk_log_callback(), int(min_level), None)
            _log_callback = None
            return

        def trampoline(level, message, _payload):
            _log_thread.inside = True
            try:
                callback(LogLevel(level), _text(message))
            except Exception:  # noqa: BLE001 - an exception must not cross into C
                pass
            finally:
                _log_thread.inside = False

        cb = capi.gk_log_callback(trampoline)
        call("gk_set_log_callback", cb, int(min_level), None)
        _log_callback = cb  # only replaced once the library no longer calls the previous one


# --- Names ---------------------------------------------------------------------------------------

def segment_name(segment):
    return _text(capi.lib().gk_segment_name(int(segment)))


def joint_name(joint):
    return _text(capi.lib().gk_joint_name(int(joint)))


def angle_convention(value):
    """A capi.AngleConvention from itself, its value or its name ("forward", "anatomical")."""
    if isinstance(value, str):
        try:
            return capi.AngleConvention[value.upper()]
        except KeyError:
            raise ValueError(f"unknown angle convention {value!r}: expected 'forward' or "
                             "'anatomical'") from None
    return capi.AngleConvention(value)


def dof_name(dof, convention=None):
    """The name of joint angle @p dof; in @p convention (docs/joint-angles.md) when given, else
    the forward convention's (gk_dof_name)."""
    if convention is None:
        return _text(capi.lib().gk_dof_name(int(dof)))
    return _text(capi.lib().gk_dof_name_in(int(angle_convention(convention)), int(dof)))


def dof_names(convention=None):
    """The names of the GK_DOF_COUNT joint angles, in gk_hand_pose::joint_angles_rad order, in
    @p convention (default: forward)."""
    return [dof_name(i, convention) for i in range(capi.GK_DOF_COUNT)]


def typical_range(dof, convention=capi.AngleConvention.FORWARD):
    """(lower_rad, upper_rad): the typical adult active range of motion of joint angle @p dof in
    @p convention (gk_typical_range; the sources are cited in docs/joint-angles.md)."""
    lo, hi = ctypes.c_float(0.0), ctypes.c_float(0.0)
    call("gk_typical_range", int(angle_convention(convention)), int(dof), ctypes.byref(lo),
         ctypes.byref(hi))
    return float(lo.value), float(hi.value)


def joint_parent(joint):
    """The parent joint (a capi.Joint), or None for the shoulder (the root)."""
    p = int(capi.lib().gk_joint_parent(int(joint)))
    return None if p < 0 else capi.Joint(p)


def link_state_string(state):
    return _text(capi.lib().gk_link_state_string(int(state)))


def now_ns():
    """gk_now_ns(): the host clock that every t_ns is on."""
    return int(capi.lib().gk_now_ns())


# --- Arrays from ctypes --------------------------------------------------------------------------

def struct_dtype(cls):
    """A numpy structured dtype with the layout of ctypes struct @p cls (offsets from ctypes)."""
    names, formats, offsets = [], [], []
    for name, ctype in cls._fields_:
        names.append(name)
        offsets.append(getattr(cls, name).offset)
        formats.append(_dtype_of(ctype))
    return np.dtype({"names": names, "formats": formats, "offsets": offsets,
                     "itemsize": ctypes.sizeof(cls)})


def _dtype_of(ctype):
    if hasattr(ctype, "_length_"):
        inner = _dtype_of(ctype._type_)
        return np.dtype((inner, (ctype._length_,)))
    if isinstance(ctype, type) and issubclass(ctype, ctypes.Structure):
        return struct_dtype(ctype)
    if ctype is ctypes.c_char:
        return np.dtype("S1")
    return np.dtype(ctype)


def as_numpy(ctypes_array, dtype):
    """A copy of a ctypes array of structs as a numpy structured array."""
    return np.frombuffer(bytes(memoryview(ctypes_array).cast("B")), dtype=dtype).copy()


def quaternion_to_euler(q):
    """Roll, pitch, yaw (rad) of (w, x, y, z) quaternions, shape (..., 4) -> (..., 3):
    intrinsic Z-Y'-X'' (yaw about the world's up axis, then pitch, then roll)."""
    q = np.asarray(q, dtype=float)
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    roll = np.arctan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    pitch = np.arcsin(np.clip(2.0 * (w * y - z * x), -1.0, 1.0))
    yaw = np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return np.stack([roll, pitch, yaw], axis=-1)


def quaternion_angle(q_a, q_b):
    """The rotation angle (rad) between two sets of unit quaternions, shape (..., 4)."""
    d = np.abs(np.sum(np.asarray(q_a, float) * np.asarray(q_b, float), axis=-1))
    return 2.0 * np.arccos(np.clip(d, -1.0, 1.0))
