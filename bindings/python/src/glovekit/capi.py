# SPDX-License-Identifier: Apache-2.0
"""The ctypes layer: every declaration of sdk/include/glovekit/glovekit.h and firmware.h.

Written by hand, one to one with the header (names are the C names), and checked against the
description the build generates from the header (bindings/abi/gk_abi.py -> glovekit-abi.json) by
``glovekit.abi_check``: a function, struct field, offset, size, enum value or constant that
differs fails the binding's tests. The idiomatic API (``glovekit.open()`` and friends) is built
on this module; use it directly only for what the idiomatic layer does not cover.

Enums travel as 32-bit ints (every C enum is pinned to 32 bits by its ``_MAX_ENUM`` member);
their values are the ``enum.IntEnum`` classes below. Structs that carry ``struct_size`` get it
set by ``new()``, the equivalent of the header's ``_INIT`` macros.
"""

import ctypes
import enum
import sys
from ctypes import (CFUNCTYPE, POINTER, c_char, c_char_p, c_double, c_float, c_int32, c_int64,
                    c_uint8, c_uint32, c_uint64, c_void_p)

from ._loader import load_library

# --- Constants (#define) -------------------------------------------------------------------------

GK_VERSION_MAJOR = 0
GK_VERSION_MINOR = 12
GK_VERSION_PATCH = 3
GK_UNITS_PER_SIDE = 18
GK_URI_CAPACITY = 512
GK_SERIAL_CAPACITY = 32
GK_HAND_JOINT_COUNT = 26
GK_FINGER_COUNT = 4
GK_JOINT_COUNT = 28
GK_DOF_COUNT = 27
GK_PATH_CAPACITY = 1024
GK_POSE_PREDICTION_LIMIT_NS = 50000000
GK_POSE_HISTORY_FRAMES = 128
GK_POSE_INTERPOLATION_GAP_NS = 100000000
GK_DIGIT_COUNT = 5
# glovekit/firmware.h: 0 where the library has no gk_firmware_* functions (the Windows build).
GK_HAS_FIRMWARE_UPDATE = 0 if sys.platform == "win32" else 1

#: Every integer constant of the header, by its C name (what the drift check compares).
CONSTANTS = {name: value for name, value in globals().items() if name.startswith("GK_")}


def make_version(major, minor, patch):
    """GK_MAKE_VERSION(): a packed version, comparable with < and >."""
    return ((major & 0x3FF) << 22) | ((minor & 0x3FF) << 12) | (patch & 0xFFF)


def version_parts(version):
    """(major, minor, patch) of a packed version (GK_VERSION_MAJOR_OF() and friends)."""
    return version >> 22, (version >> 12) & 0x3FF, version & 0xFFF


GK_VERSION = make_version(GK_VERSION_MAJOR, GK_VERSION_MINOR, GK_VERSION_PATCH)

# --- Enums ---------------------------------------------------------------------------------------


class Result(enum.IntEnum):
    OK = 0
    ERROR_UNKNOWN = -1
    ERROR_INVALID_ARGUMENT = -2
    ERROR_NOT_INITIALIZED = -3
    ERROR_NOT_FOUND = -4
    ERROR_IO = -5
    ERROR_TIMEOUT = -6
    ERROR_BUFFER_TOO_SMALL = -7
    ERROR_BAD_STATE = -8
    ERROR_PROTOCOL = -9
    ERROR_CORRUPT_DATA = -10
    ERROR_OUT_OF_MEMORY = -11
    ERROR_DISCONNECTED = -12
    ERROR_PERMISSION_DENIED = -13
    ERROR_VERSION_MISMATCH = -14
    ERROR_CALIBRATION_FAILED = -15
    RESULT_MAX_ENUM = 0x7FFFFFFF


class LogLevel(enum.IntEnum):
    TRACE = 0
    DEBUG = 1
    INFO = 2
    WARNING = 3
    ERROR = 4
    OFF = 5
    MAX_ENUM = 0x7FFFFFFF


class Side(enum.IntEnum):
    LEFT = 0
    RIGHT = 1
    MAX_ENUM = 0x7FFFFFFF


class Segment(enum.IntEnum):
    UPPER_ARM = 0
    FOREARM = 1
    HAND = 2
    THUMB_METACARPAL = 3
    THUMB_PROXIMAL = 4
    THUMB_DISTAL = 5
    INDEX_PROXIMAL = 6
    INDEX_INTERMEDIATE = 7
    INDEX_DISTAL = 8
    MIDDLE_PROXIMAL = 9
    MIDDLE_INTERMEDIATE = 10
    MIDDLE_DISTAL = 11
    RING_PROXIMAL = 12
    RING_INTERMEDIATE = 13
    RING_DISTAL = 14
    LITTLE_PROXIMAL = 15
    LITTLE_INTERMEDIATE = 16
    LITTLE_DISTAL = 17
    MAX_ENUM = 0x7FFFFFFF


class UnitFlag(enum.IntFlag):
    ACCEL_SATURATED = 1 << 0
    GYRO_SATURATED = 1 << 1
    MAG_SATURATED = 1 << 2
    MISSING = 1 << 3
    STALE = 1 << 4
    UNCALIBRATED = 1 << 5
    ORIENTATION_VALID = 1 << 6
    MAG_DISTURBED = 1 << 7
    AT_REST = 1 << 8
    NO_SENSOR_DATA = 1 << 9
    MAX_ENUM = 0x7FFFFFFF


class LinkState(enum.IntEnum):
    CONNECTED = 0
    STREAMING = 1
    DISCONNECTED = 2
    RECONNECTING = 3
    ENDED = 4
    WRONG_GLOVE = 5
    MAX_ENUM = 0x7FFFFFFF


class Joint(enum.IntEnum):
    PALM = 0
    WRIST = 1
    THUMB_METACARPAL = 2
    THUMB_PROXIMAL = 3
    THUMB_DISTAL = 4
    THUMB_TIP = 5
    INDEX_METACARPAL = 6
    INDEX_PROXIMAL = 7
    INDEX_INTERMEDIATE = 8
    INDEX_DISTAL = 9
    INDEX_TIP = 10
    MIDDLE_METACARPAL = 11
    MIDDLE_PROXIMAL = 12
    MIDDLE_INTERMEDIATE = 13
    MIDDLE_DISTAL = 14
    MIDDLE_TIP = 15
    RING_METACARPAL = 16
    RING_PROXIMAL = 17
    RING_INTERMEDIATE = 18
    RING_DISTAL = 19
    RING_TIP = 20
    LITTLE_METACARPAL = 21
    LITTLE_PROXIMAL = 22
    LITTLE_INTERMEDIATE = 23
    LITTLE_DISTAL = 24
    LITTLE_TIP = 25
    SHOULDER = 26
    ELBOW = 27
    MAX_ENUM = 0x7FFFFFFF


class PoseFlag(enum.IntFlag):
    ALL_VALID = 1 << 0
    MAG_DISTURBED = 1 << 1
    INTERPOLATED = 1 << 2
    PREDICTED = 1 << 3
    MAX_ENUM = 0x7FFFFFFF


class AngleConvention(enum.IntEnum):
    """What joint angles are measured from (docs/joint-angles.md)."""
    FORWARD = 0
    ANATOMICAL = 1
    MAX_ENUM = 0x7FFFFFFF


class CalibrationKind(enum.IntEnum):
    NONE = 0
    SENSORS = 1
    GYRO_BIAS = 2
    POSE = 3
    KIND_MAX_ENUM = 0x7FFFFFFF


class CalibrationFlag(enum.IntFlag):
    AUTO_FINISH = 1 << 0
    FACTORY = 1 << 1
    MAX_ENUM = 0x7FFFFFFF


class CalibrationSource(enum.IntEnum):
    FACTORY = 0
    HOST_FILE = 1
    DEVICE = 2
    SESSION = 3
    DEVICE_FACTORY = 4
    MAX_ENUM = 0x7FFFFFFF


class FilterFlag(enum.IntFlag):
    VALID = 1 << 0
    HEADING_VALID = 1 << 1
    BAD_INPUT = 1 << 2
    MAG_DISTURBED = 1 << 3
    AT_REST = 1 << 4
    MAX_ENUM = 0x7FFFFFFF


class FirmwareFailure(enum.IntEnum):
    NONE = 0
    MALFORMED = 1
    HASH = 2
    SIGNATURE = 3
    WRONG_HARDWARE = 4
    DOWNGRADE = 5
    DEVICE = 6
    NO_BOOTLOADER = 7
    TRANSFER = 8
    VERIFY = 9
    IO = 10
    MAX_ENUM = 0x7FFFFFFF


class FirmwarePhase(enum.IntEnum):
    CHECK = 0
    REBOOT = 1
    ERASE = 2
    DOWNLOAD = 3
    VERIFY = 4
    LEAVE = 5
    MAX_ENUM = 0x7FFFFFFF


class LimitMode(enum.IntEnum):
    """What the joint limits do (gk_limit_mode, docs/joint-angles.md "Limits and modes")."""
    CLAMP = 0
    MEASURE = 1
    MAX_ENUM = 0x7FFFFFFF


class GestureFlag(enum.IntFlag):
    """gk_gesture_flag (docs/gestures.md); bits 0-5 are XrHandTrackingAimFlagsFB's."""
    COMPUTED = 1 << 0
    AIM_VALID = 1 << 1
    INDEX_PINCHING = 1 << 2
    MIDDLE_PINCHING = 1 << 3
    RING_PINCHING = 1 << 4
    LITTLE_PINCHING = 1 << 5
    GRABBING = 1 << 16
    MAX_ENUM = 0x7FFFFFFF


class GestureEventKind(enum.IntEnum):
    PINCH_BEGIN = 0
    PINCH_END = 1
    GRAB_BEGIN = 2
    GRAB_END = 3
    KIND_MAX_ENUM = 0x7FFFFFFF


#: C enum name -> (Python class, prefix that makes a member's C name). The drift check walks this.
ENUMS = {
    "gk_result": (Result, "GK_"),
    "gk_log_level": (LogLevel, "GK_LOG_LEVEL_"),
    "gk_side": (Side, "GK_SIDE_"),
    "gk_segment": (Segment, "GK_SEGMENT_"),
    "gk_unit_flag": (UnitFlag, "GK_UNIT_FLAG_"),
    "gk_link_state": (LinkState, "GK_LINK_STATE_"),
    "gk_joint": (Joint, "GK_JOINT_"),
    "gk_pose_flag": (PoseFlag, "GK_POSE_FLAG_"),
    "gk_angle_convention": (AngleConvention, "GK_ANGLE_CONVENTION_"),
    "gk_calibration_kind": (CalibrationKind, "GK_CALIBRATION_"),
    "gk_calibration_flag": (CalibrationFlag, "GK_CALIBRATION_FLAG_"),
    "gk_calibration_source": (CalibrationSource, "GK_CALIBRATION_SOURCE_"),
    "gk_filter_flag": (FilterFlag, "GK_FILTER_FLAG_"),
    "gk_firmware_failure": (FirmwareFailure, "GK_FIRMWARE_FAILURE_"),
    "gk_firmware_phase": (FirmwarePhase, "GK_FIRMWARE_PHASE_"),
    "gk_limit_mode": (LimitMode, "GK_LIMIT_MODE_"),
    "gk_gesture_flag": (GestureFlag, "GK_GESTURE_FLAG_"),
    "gk_gesture_event_kind": (GestureEventKind, "GK_GESTURE_EVENT_"),
}


def enum_members(python_enum, prefix):
    """C name -> value of every member, aliases included (IntFlag hides none: all are distinct)."""
    return {prefix + name: int(member) for name, member in python_enum.__members__.items()}


# The C type of every enum: a 32-bit int (the header pins each to 32 bits; gk_result is negative).
gk_result = c_int32
gk_log_level = c_int32
gk_side = c_int32
gk_segment = c_int32
gk_unit_flag = c_int32
gk_link_state = c_int32
gk_joint = c_int32
gk_pose_flag = c_int32
gk_angle_convention = c_int32
gk_calibration_kind = c_int32
gk_calibration_flag = c_int32
gk_calibration_source = c_int32
gk_filter_flag = c_int32
gk_firmware_failure = c_int32
gk_firmware_phase = c_int32
gk_limit_mode = c_int32
gk_gesture_flag = c_int32
gk_gesture_event_kind = c_int32

# --- Opaque handles ------------------------------------------------------------------------------


class gk_device(ctypes.Structure):
    """Opaque: only ever behind a pointer."""


class gk_sim(ctypes.Structure):
    """Opaque: only ever behind a pointer."""


class gk_orientation_filter(ctypes.Structure):
    """Opaque: only ever behind a pointer."""


class gk_gesture_tracker(ctypes.Structure):
    """Opaque: only ever behind a pointer."""


OPAQUE = {"gk_device": gk_device, "gk_sim": gk_sim,
          "gk_orientation_filter": gk_orientation_filter,
          "gk_gesture_tracker": gk_gesture_tracker}

# --- Structs -------------------------------------------------------------------------------------


class _SizedStruct(ctypes.Structure):
    """A struct whose first member is struct_size."""

    @classmethod
    def new(cls, **values):
        s = cls(**values)
        s.struct_size = ctypes.sizeof(cls)
        return s


class gk_init_options(_SizedStruct):
    _fields_ = [("struct_size", c_uint32), ("log_level", gk_log_level)]


class gk_unit_sample(ctypes.Structure):
    _fields_ = [("accel_m_s2", c_float * 3), ("gyro_rad_s", c_float * 3), ("mag_uT", c_float * 3),
                ("flags", c_uint32), ("q_world_from_imu", c_float * 4)]


class gk_frame(_SizedStruct):
    _fields_ = [("struct_size", c_uint32), ("side", gk_side), ("index", c_uint64),
                ("sequence", c_uint32), ("unit_count", c_uint32), ("device_time_us", c_int64),
                ("t_ns", c_int64), ("received_ns", c_int64),
                ("units", gk_unit_sample * GK_UNITS_PER_SIDE)]


class gk_device_info(_SizedStruct):
    _fields_ = [("struct_size", c_uint32), ("uri", c_char * GK_URI_CAPACITY),
                ("name", c_char * 64), ("serial", c_char * GK_SERIAL_CAPACITY)]


class gk_glove_info(_SizedStruct):
    _fields_ = [("struct_size", c_uint32), ("side", gk_side),
                ("serial", c_char * GK_SERIAL_CAPACITY), ("firmware_version", c_uint32),
                ("hardware_id", c_uint32), ("protocol_version", c_uint32),
                ("unit_count", c_uint32), ("rate_hz", c_float), ("gyro_range_rad_s", c_float),
                ("accel_range_m_s2", c_float)]


class gk_stats(_SizedStruct):
    _fields_ = [("struct_size", c_uint32), ("side", gk_side), ("frames", c_uint64),
                ("bytes", c_uint64), ("crc_errors", c_uint64), ("framing_errors", c_uint64),
                ("bytes_skipped", c_uint64), ("gaps", c_uint64), ("frames_lost", c_uint64),
                ("disconnects", c_uint64), ("rate_hz", c_double),
                ("unit_flags", c_uint32 * GK_UNITS_PER_SIDE)]


class gk_joint_pose(ctypes.Structure):
    _fields_ = [("position_m", c_float * 3), ("orientation", c_float * 4), ("radius_m", c_float),
                ("valid", c_uint32)]


class gk_body_measurements(_SizedStruct):
    _fields_ = [("struct_size", c_uint32), ("hand_length_m", c_float),
                ("hand_width_m", c_float), ("forearm_length_m", c_float),
                ("upper_arm_length_m", c_float), ("shoulder_width_m", c_float)]

    @classmethod
    def new(cls, **values):
        """GK_BODY_MEASUREMENTS_INIT (an average adult), with any field overridden."""
        defaults = dict(hand_length_m=0.185, hand_width_m=0.085, forearm_length_m=0.265,
                        upper_arm_length_m=0.300, shoulder_width_m=0.360)
        defaults.update(values)
        return super().new(**defaults)


class gk_hand_geometry(_SizedStruct):
    _fields_ = [("struct_size", c_uint32),
                ("finger_metacarpal_base_m", (c_float * 3) * GK_FINGER_COUNT),
                ("finger_mcp_m", (c_float * 3) * GK_FINGER_COUNT),
                ("finger_phalanx_length_m", (c_float * 3) * GK_FINGER_COUNT),
                ("thumb_cmc_m", c_float * 3), ("thumb_length_m", c_float * 3),
                ("joint_radius_m", c_float * GK_HAND_JOINT_COUNT)]


class gk_hand_pose(_SizedStruct):
    _fields_ = [("struct_size", c_uint32), ("side", gk_side), ("index", c_uint64),
                ("t_ns", c_int64), ("device_time_us", c_int64), ("flags", c_uint32),
                ("measured_units", c_uint32), ("dof_valid", c_uint32),
                ("dof_at_limit", c_uint32), ("joint_angles_rad", c_float * GK_DOF_COUNT),
                ("joints", gk_joint_pose * GK_JOINT_COUNT), ("dof_beyond_limit", c_uint32)]


class gk_joint_velocity(ctypes.Structure):
    _fields_ = [("linear_m_s", c_float * 3), ("angular_rad_s", c_float * 3), ("valid", c_uint32)]


class gk_hand_velocity(_SizedStruct):
    _fields_ = [("struct_size", c_uint32), ("side", gk_side), ("t_ns", c_int64),
                ("frame_t_ns", c_int64 * 2), ("prediction_ns", c_int64),
                ("joints", gk_joint_velocity * GK_JOINT_COUNT)]


class gk_calibration_unit_status(ctypes.Structure):
    _fields_ = [("progress", c_float), ("done", c_uint32)]


class gk_calibration_status(_SizedStruct):
    _fields_ = [("struct_size", c_uint32), ("kind", gk_calibration_kind), ("side", gk_side),
                ("step", c_uint32), ("progress", c_float), ("still_s", c_float),
                ("done", c_uint32), ("frames", c_uint64),
                ("units", gk_calibration_unit_status * GK_UNITS_PER_SIDE),
                ("reason", c_char * 128)]


class gk_calibration_unit_result(ctypes.Structure):
    _fields_ = [("accepted", c_uint32), ("residual", c_float), ("reason", c_char * 96)]


class gk_calibration_report(_SizedStruct):
    _fields_ = [("struct_size", c_uint32), ("kind", gk_calibration_kind), ("ok", c_uint32),
                ("heading_rad", c_float), ("message", c_char * 512),
                ("side_present", c_uint32 * 2),
                ("units", (gk_calibration_unit_result * GK_UNITS_PER_SIDE) * 2)]


class gk_calibration_unit_detail(_SizedStruct):
    _fields_ = [("struct_size", c_uint32), ("side", gk_side), ("segment", gk_segment),
                ("kind", gk_calibration_kind), ("progress", c_float), ("done", c_uint32),
                ("samples", c_uint32), ("accel_coverage", c_float), ("mag_coverage", c_float),
                ("rest_samples", c_uint32), ("result_kind", gk_calibration_kind),
                ("accepted", c_uint32), ("accel_residual", c_float), ("mag_residual", c_float),
                ("result_accel_coverage", c_float), ("result_mag_coverage", c_float),
                ("gyro_bias_rad_s", c_float * 3), ("gyro_bias_std_rad_s", c_float),
                ("reason", c_char * 96)]


class gk_calibration_info(_SizedStruct):
    _fields_ = [("struct_size", c_uint32), ("side", gk_side),
                ("source", gk_calibration_source), ("calibrated_units", c_uint32),
                ("pose_source", gk_calibration_source), ("has_pose", c_uint32),
                ("unsaved", c_uint32), ("created_utc", c_char * 24),
                ("path", c_char * GK_PATH_CAPACITY), ("device_copy", c_uint32),
                ("message", c_char * 512)]


class gk_sim_unit_truth(ctypes.Structure):
    _fields_ = [("q_world_from_imu", c_float * 4), ("q_body_from_imu", c_float * 4),
                ("sample", gk_unit_sample)]


class gk_sim_truth(_SizedStruct):
    _fields_ = [("struct_size", c_uint32), ("side", gk_side), ("t_s", c_double),
                ("device_time_us", c_int64), ("sequence", c_uint32),
                ("units", gk_sim_unit_truth * GK_UNITS_PER_SIDE),
                ("joints", gk_joint_pose * GK_JOINT_COUNT),
                ("joint_angles_rad", c_float * GK_DOF_COUNT)]


class gk_filter_options(_SizedStruct):
    _fields_ = [("struct_size", c_uint32), ("use_magnetometer", c_int32),
                ("mag_delay_s", c_float)]

    @classmethod
    def new(cls, **values):
        """GK_FILTER_OPTIONS_INIT: 9D, no magnetometer delay."""
        defaults = dict(use_magnetometer=1, mag_delay_s=0.0)
        defaults.update(values)
        return super().new(**defaults)


class gk_firmware_info(_SizedStruct):
    _fields_ = [("struct_size", c_uint32), ("format_version", c_uint32),
                ("hardware_id", c_uint32), ("firmware_version", c_uint32),
                ("load_address", c_uint32), ("payload_length", c_uint32),
                ("payload_sha256", c_uint8 * 32), ("key_id", c_uint8 * 8),
                ("signature_checked", c_int32), ("failure", c_int32)]


class gk_gesture_params(_SizedStruct):
    _fields_ = [("struct_size", c_uint32), ("pinch_closed_gap_m", c_float),
                ("pinch_open_gap_m", c_float), ("pinch_begin_strength", c_float),
                ("pinch_end_strength", c_float), ("grab_open_curl", c_float),
                ("grab_closed_curl", c_float), ("grab_begin_strength", c_float),
                ("grab_end_strength", c_float),
                ("finger_curl_full_rad", (c_float * 3) * GK_FINGER_COUNT),
                ("thumb_curl_full_rad", c_float * 2), ("finger_splay_full_rad", c_float),
                ("thumb_splay_zero_rad", c_float), ("thumb_splay_full_rad", c_float)]

    @classmethod
    def new(cls, **values):
        """GK_GESTURE_PARAMS_INIT: the defaults of docs/gestures.md."""
        s = super().new()
        for name, value in (("pinch_closed_gap_m", 0.010), ("pinch_open_gap_m", 0.045),
                            ("pinch_begin_strength", 0.85), ("pinch_end_strength", 0.60),
                            ("grab_open_curl", 0.30), ("grab_closed_curl", 0.70),
                            ("grab_begin_strength", 0.85), ("grab_end_strength", 0.50),
                            ("finger_splay_full_rad", 0.35), ("thumb_splay_zero_rad", 0.20),
                            ("thumb_splay_full_rad", 0.90)):
            setattr(s, name, value)
        for f in range(GK_FINGER_COUNT):
            s.finger_curl_full_rad[f][0] = 1.57
            s.finger_curl_full_rad[f][1] = 1.75
            s.finger_curl_full_rad[f][2] = 1.22
        s.thumb_curl_full_rad[0] = 1.0
        s.thumb_curl_full_rad[1] = 1.3
        for name, value in values.items():
            setattr(s, name, value)
        return s


class gk_hand_gestures(_SizedStruct):
    _fields_ = [("struct_size", c_uint32), ("side", gk_side), ("index", c_uint64),
                ("t_ns", c_int64), ("flags", c_uint32),
                ("pinch_strength", c_float * GK_FINGER_COUNT),
                ("pinch_gap_m", c_float * GK_FINGER_COUNT), ("pinch_valid", c_uint32),
                ("grab_strength", c_float), ("curl", c_float * GK_DIGIT_COUNT),
                ("splay", c_float * GK_DIGIT_COUNT), ("digit_valid", c_uint32),
                ("aim", gk_joint_pose)]


class gk_gesture_event(_SizedStruct):
    _fields_ = [("struct_size", c_uint32), ("kind", gk_gesture_event_kind), ("side", gk_side),
                ("finger", c_uint32), ("index", c_uint64), ("t_ns", c_int64),
                ("strength", c_float)]


# --- Callbacks -----------------------------------------------------------------------------------

gk_log_callback = CFUNCTYPE(None, gk_log_level, c_char_p, c_void_p)
gk_frame_callback = CFUNCTYPE(None, POINTER(gk_device), POINTER(gk_frame), c_void_p)
gk_link_callback = CFUNCTYPE(None, POINTER(gk_device), gk_side, gk_link_state, c_char_p,
                             c_void_p)
gk_pose_callback = CFUNCTYPE(None, POINTER(gk_device), POINTER(gk_hand_pose), c_void_p)
gk_firmware_progress_callback = CFUNCTYPE(None, gk_firmware_phase, c_uint64, c_uint64, c_void_p)
gk_gesture_callback = CFUNCTYPE(None, POINTER(gk_gesture_tracker), POINTER(gk_gesture_event),
                                c_void_p)

CALLBACKS = {
    "gk_log_callback": gk_log_callback,
    "gk_frame_callback": gk_frame_callback,
    "gk_link_callback": gk_link_callback,
    "gk_pose_callback": gk_pose_callback,
    "gk_firmware_progress_callback": gk_firmware_progress_callback,
    "gk_gesture_callback": gk_gesture_callback,
}


class gk_firmware_update_options(_SizedStruct):
    _fields_ = [("struct_size", c_uint32), ("device_uri", c_char_p),
                ("public_key_path", c_char_p), ("allow_downgrade", c_int32),
                ("has_expected_hardware_id", c_int32), ("expected_hardware_id", c_uint32),
                ("bootloader_wait_ms", c_uint32), ("progress", gk_firmware_progress_callback),
                ("progress_payload", c_void_p)]


class gk_firmware_report(_SizedStruct):
    _fields_ = [("struct_size", c_uint32), ("failure", c_int32), ("device_touched", c_int32),
                ("has_glove", c_int32), ("glove_hardware_id", c_uint32),
                ("glove_firmware_version", c_uint32), ("image_firmware_version", c_uint32)]


STRUCTS = {name: cls for name, cls in globals().items()
           if name.startswith("gk_") and isinstance(cls, type)
           and issubclass(cls, ctypes.Structure) and name not in OPAQUE}

# --- Functions -----------------------------------------------------------------------------------

_dev = POINTER(gk_device)
_sim = POINTER(gk_sim)
_filt = POINTER(gk_orientation_filter)
_gest = POINTER(gk_gesture_tracker)

#: name -> (restype, [(parameter name, argtype), ...]), in the header's order.
FUNCTIONS = {
    # version, results, logging, lifetime
    "gk_version": (c_uint32, []),
    "gk_version_string": (c_char_p, []),
    "gk_result_string": (c_char_p, [("result", gk_result)]),
    "gk_last_error_message": (c_char_p, []),
    "gk_set_log_callback": (gk_result, [("callback", gk_log_callback),
                                        ("min_level", gk_log_level), ("payload", c_void_p)]),
    "gk_init": (gk_result, [("options", POINTER(gk_init_options))]),
    "gk_shutdown": (gk_result, []),
    "gk_is_initialized": (c_int32, []),
    # devices and raw frames
    "gk_segment_name": (c_char_p, [("segment", gk_segment)]),
    "gk_now_ns": (c_int64, []),
    "gk_enumerate_devices": (gk_result, [("infos", POINTER(gk_device_info)),
                                         ("capacity", c_uint32),
                                         ("count", POINTER(c_uint32))]),
    "gk_device_open": (gk_result, [("out_device", POINTER(_dev)), ("uri", c_char_p)]),
    "gk_device_get_uri": (gk_result, [("device", _dev), ("buffer", c_char_p),
                                      ("capacity", c_uint32), ("out_length", POINTER(c_uint32))]),
    "gk_device_close": (gk_result, [("device", _dev)]),
    "gk_device_start": (gk_result, [("device", _dev)]),
    "gk_device_stop": (gk_result, [("device", _dev)]),
    "gk_device_has_side": (c_int32, [("device", _dev), ("side", gk_side)]),
    "gk_device_get_glove_info": (gk_result, [("device", _dev), ("side", gk_side),
                                             ("out_info", POINTER(gk_glove_info))]),
    "gk_device_get_latest_frame": (gk_result, [("device", _dev), ("side", gk_side),
                                               ("out_frame", POINTER(gk_frame))]),
    "gk_device_wait_frame": (gk_result, [("device", _dev), ("side", gk_side),
                                         ("after_index", c_uint64), ("timeout_ns", c_int64),
                                         ("out_frame", POINTER(gk_frame))]),
    "gk_device_set_frame_callback": (gk_result, [("device", _dev),
                                                 ("callback", gk_frame_callback),
                                                 ("payload", c_void_p)]),
    "gk_device_get_stats": (gk_result, [("device", _dev), ("side", gk_side),
                                        ("out_stats", POINTER(gk_stats))]),
    "gk_link_state_string": (c_char_p, [("state", gk_link_state)]),
    "gk_device_get_link_state": (gk_result, [("device", _dev), ("side", gk_side),
                                             ("out_state", POINTER(gk_link_state))]),
    "gk_device_set_link_callback": (gk_result, [("device", _dev),
                                                ("callback", gk_link_callback),
                                                ("payload", c_void_p)]),
    "gk_device_record_start": (gk_result, [("device", _dev), ("path", c_char_p)]),
    "gk_device_record_stop": (gk_result, [("device", _dev)]),
    "gk_device_push_samples": (gk_result, [("device", _dev), ("side", gk_side),
                                           ("device_time_us", c_int64),
                                           ("units", POINTER(gk_unit_sample)),
                                           ("unit_count", c_uint32)]),
    # joints
    "gk_joint_name": (c_char_p, [("joint", gk_joint)]),
    "gk_dof_name": (c_char_p, [("dof", c_uint32)]),
    "gk_joint_parent": (c_int32, [("joint", gk_joint)]),
    "gk_dof_name_in": (c_char_p, [("convention", gk_angle_convention), ("dof", c_uint32)]),
    "gk_typical_range": (gk_result, [("convention", gk_angle_convention), ("dof", c_uint32),
                                     ("out_lower_rad", POINTER(c_float)),
                                     ("out_upper_rad", POINTER(c_float))]),
    # poses
    "gk_device_set_body_measurements": (gk_result, [
        ("device", _dev), ("measurements", POINTER(gk_body_measurements))]),
    "gk_device_get_body_measurements": (gk_result, [
        ("device", _dev), ("out_measurements", POINTER(gk_body_measurements))]),
    "gk_device_set_limit_mode": (gk_result, [("device", _dev), ("mode", gk_limit_mode)]),
    "gk_device_get_limit_mode": (gk_result, [("device", _dev),
                                             ("out_mode", POINTER(gk_limit_mode))]),
    "gk_device_set_joint_limit": (gk_result, [("device", _dev),
                                              ("convention", gk_angle_convention),
                                              ("dof", c_uint32), ("lower_rad", c_float),
                                              ("upper_rad", c_float)]),
    "gk_device_get_joint_limit": (gk_result, [("device", _dev),
                                              ("convention", gk_angle_convention),
                                              ("dof", c_uint32),
                                              ("out_lower_rad", POINTER(c_float)),
                                              ("out_upper_rad", POINTER(c_float))]),
    "gk_hand_geometry_from_measurements": (gk_result, [
        ("measurements", POINTER(gk_body_measurements)),
        ("out_geometry", POINTER(gk_hand_geometry))]),
    "gk_device_set_hand_geometry": (gk_result, [
        ("device", _dev), ("side", gk_side), ("geometry", POINTER(gk_hand_geometry))]),
    "gk_device_get_hand_geometry": (gk_result, [
        ("device", _dev), ("side", gk_side), ("out_geometry", POINTER(gk_hand_geometry))]),
    "gk_device_get_latest_pose": (gk_result, [("device", _dev), ("side", gk_side),
                                              ("out_pose", POINTER(gk_hand_pose))]),
    "gk_device_get_pose_at": (gk_result, [("device", _dev), ("side", gk_side),
                                          ("t_ns", c_int64), ("out_pose", POINTER(gk_hand_pose)),
                                          ("out_velocity", POINTER(gk_hand_velocity))]),
    "gk_device_wait_pose": (gk_result, [("device", _dev), ("side", gk_side),
                                        ("after_index", c_uint64), ("timeout_ns", c_int64),
                                        ("out_pose", POINTER(gk_hand_pose))]),
    "gk_device_set_pose_callback": (gk_result, [("device", _dev),
                                                ("callback", gk_pose_callback),
                                                ("payload", c_void_p)]),
    "gk_device_recenter": (gk_result, [("device", _dev), ("timeout_ns", c_int64),
                                       ("out_heading_change_rad", POINTER(c_float))]),
    "gk_device_set_angle_convention": (gk_result, [("device", _dev),
                                                   ("convention", gk_angle_convention)]),
    "gk_device_get_angle_convention": (gk_result, [
        ("device", _dev), ("out_convention", POINTER(gk_angle_convention))]),
    "gk_joint_angles_from_joints": (gk_result, [
        ("side", gk_side), ("convention", gk_angle_convention),
        ("joints", POINTER(gk_joint_pose)), ("out_joint_angles_rad", POINTER(c_float)),
        ("out_dof_valid", POINTER(c_uint32))]),
    # calibration
    "gk_calibration_start": (gk_result, [("device", _dev), ("kind", gk_calibration_kind),
                                         ("flags", c_uint32)]),
    "gk_calibration_get_status": (gk_result, [("device", _dev), ("side", gk_side),
                                              ("out_status", POINTER(gk_calibration_status))]),
    "gk_calibration_finish": (gk_result, [("device", _dev),
                                          ("out_report", POINTER(gk_calibration_report))]),
    "gk_calibration_cancel": (gk_result, [("device", _dev)]),
    "gk_calibration_get_report": (gk_result, [("device", _dev),
                                              ("out_report", POINTER(gk_calibration_report))]),
    "gk_calibration_get_unit_detail": (gk_result, [
        ("device", _dev), ("side", gk_side), ("segment", gk_segment),
        ("out_detail", POINTER(gk_calibration_unit_detail))]),
    "gk_calibration_get_info": (gk_result, [("device", _dev), ("side", gk_side),
                                            ("out_info", POINTER(gk_calibration_info))]),
    "gk_calibration_save": (gk_result, [("device", _dev), ("directory", c_char_p)]),
    "gk_calibration_load": (gk_result, [("device", _dev), ("directory", c_char_p)]),
    "gk_calibration_reset": (gk_result, [("device", _dev), ("directory", c_char_p)]),
    # gestures (docs/gestures.md)
    "gk_gesture_tracker_create": (gk_result, [("out_tracker", POINTER(_gest)),
                                              ("params", POINTER(gk_gesture_params))]),
    "gk_gesture_tracker_destroy": (gk_result, [("tracker", _gest)]),
    "gk_gesture_tracker_set_params": (gk_result, [("tracker", _gest),
                                                  ("params", POINTER(gk_gesture_params))]),
    "gk_gesture_tracker_get_params": (gk_result, [("tracker", _gest),
                                                  ("out_params", POINTER(gk_gesture_params))]),
    "gk_gesture_tracker_set_callback": (gk_result, [("tracker", _gest),
                                                    ("callback", gk_gesture_callback),
                                                    ("payload", c_void_p)]),
    "gk_gesture_tracker_update": (gk_result, [("tracker", _gest),
                                              ("out_gestures", POINTER(gk_hand_gestures)),
                                              ("pose", POINTER(gk_hand_pose))]),
    "gk_gesture_tracker_reset": (gk_result, [("tracker", _gest)]),
    # simulator
    "gk_sim_open": (gk_result, [("out_sim", POINTER(_sim)), ("uri", c_char_p)]),
    "gk_sim_close": (gk_result, [("sim", _sim)]),
    "gk_sim_hello": (gk_result, [("sim", _sim), ("side", gk_side),
                                 ("buffer", POINTER(c_uint8)), ("capacity", c_uint32),
                                 ("out_length", POINTER(c_uint32))]),
    "gk_sim_next_frame": (gk_result, [("sim", _sim), ("side", gk_side),
                                      ("buffer", POINTER(c_uint8)), ("capacity", c_uint32),
                                      ("out_length", POINTER(c_uint32)),
                                      ("out_truth", POINTER(gk_sim_truth))]),
    # orientation filter
    "gk_orientation_filter_create": (gk_result, [("out_filter", POINTER(_filt)),
                                                 ("options", POINTER(gk_filter_options))]),
    "gk_orientation_filter_destroy": (gk_result, [("filter", _filt)]),
    "gk_orientation_filter_update": (gk_result, [
        ("filter", _filt), ("q_world_from_imu", POINTER(c_double)),
        ("out_flags", POINTER(c_uint32)), ("gyro_rad_s", POINTER(c_double)),
        ("accel_m_s2", POINTER(c_double)), ("mag_uT", POINTER(c_double)), ("dt_s", c_double)]),
    # firmware (firmware.h)
    "gk_firmware_keygen": (gk_result, [("secret_key_path", c_char_p),
                                       ("public_key_path", c_char_p)]),
    "gk_firmware_pack": (gk_result, [("out_path", c_char_p), ("bin_path", c_char_p),
                                     ("firmware_version", c_uint32), ("hardware_id", c_uint32),
                                     ("load_address", c_uint32),
                                     ("secret_key_path", c_char_p)]),
    "gk_firmware_verify": (gk_result, [("info", POINTER(gk_firmware_info)),
                                       ("image_path", c_char_p),
                                       ("public_key_path", c_char_p)]),
    "gk_firmware_write_dfu": (gk_result, [("dfu_path", c_char_p), ("image_path", c_char_p),
                                          ("public_key_path", c_char_p)]),
    "gk_firmware_update": (gk_result, [("report", POINTER(gk_firmware_report)),
                                       ("image_path", c_char_p),
                                       ("options", POINTER(gk_firmware_update_options))]),
    "gk_firmware_failure_string": (c_char_p, [("failure", c_int32)]),
}

#: The functions declared only where GK_HAS_FIRMWARE_UPDATE is 1.
FIRMWARE_FUNCTIONS = tuple(name for name in FUNCTIONS if name.startswith("gk_firmware_"))

_lib = None


def lib():
    """The loaded library with the prototype of every function in FUNCTIONS set (loaded once)."""
    global _lib
    if _lib is None:
        loaded = load_library()
        # Where GK_HAS_FIRMWARE_UPDATE is 0 the header does not declare the firmware functions
        # and the library lacks them: the rest of the binding works, glovekit.firmware says why.
        optional = () if GK_HAS_FIRMWARE_UPDATE else FIRMWARE_FUNCTIONS
        missing = [name for name in FUNCTIONS
                   if not hasattr(loaded, name) and name not in optional]
        if missing:
            raise OSError(f"{loaded._name} is not a GloveKit {GK_VERSION_MAJOR}.{GK_VERSION_MINOR}"
                          f" library: it lacks {', '.join(missing)}")
        for name, (restype, params) in FUNCTIONS.items():
            if not hasattr(loaded, name):
                continue  # an optional one (above)
            fn = getattr(loaded, name)
            fn.restype = restype
            fn.argtypes = [t for _, t in params]
        _lib = loaded
    return _lib
