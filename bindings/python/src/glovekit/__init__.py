# SPDX-License-Identifier: Apache-2.0
"""GloveKit for Python: the motion-capture glove SDK over ctypes, with numpy arrays.

    import glovekit
    with glovekit.open("sim://?realtime=0&side=right") as device:
        device.start()
        for frame in device.frames(glovekit.Side.RIGHT, count=100):
            print(frame.index, frame.q_world_from_imu[glovekit.Segment.HAND])

The library is found through GLOVEKIT_LIBRARY, then the package directory, then the system
loader (glovekit._loader). ``glovekit.capi`` is the ctypes layer, one to one with the C header;
``glovekit.abi_check`` checks it against the header's description; ``glovekit.plots`` draws the
paper's figures (matplotlib, Agg).
"""

from . import capi
from .angles import (Angles, RomRow, angles_from_poses, joint_angles_from_pose, read_angles,
                     typical_range_deg)
from ._core import (CalibrationFailed, GloveKitError, Library, check_version, dof_name,
                    dof_names, init, is_initialized, joint_name, joint_parent, last_error_message,
                    link_state_string, now_ns, quaternion_angle, quaternion_to_euler,
                    result_string, segment_name, set_log_callback, shutdown, typical_range,
                    version, version_string)
from ._loader import LibraryNotFoundError
from .capi import (AngleConvention, CalibrationFlag, CalibrationKind, CalibrationSource,
                   FilterFlag,
                   FirmwareFailure, FirmwarePhase, Joint, LinkState, LogLevel, PoseFlag, Result,
                   Segment, Side, UnitFlag)
from .device import (BodyMeasurements, CalibrationInfo, CalibrationReport, CalibrationStatus,
                     Device, HandGeometry, HandVelocity, DeviceInfo, Frame, FrameRecords, GloveInfo, Pose, Stats, UnitDetail,
                     UnitResult,
                     enumerate_devices, open)
from .sim import OrientationFilter, SimTruth, Simulator
from . import firmware

__version__ = "0.12.3"


def __getattr__(name):
    """``glovekit.plots`` after a plain ``import glovekit`` (docs/cli.md's one-liner uses it),
    imported on first use so that matplotlib stays optional for everything else."""
    if name == "plots":
        import importlib
        return importlib.import_module(__name__ + ".plots")
    raise AttributeError("module 'glovekit' has no attribute %r" % name)

UNITS_PER_SIDE = capi.GK_UNITS_PER_SIDE
JOINT_COUNT = capi.GK_JOINT_COUNT
DOF_COUNT = capi.GK_DOF_COUNT

__all__ = [
    # errors and library
    "GloveKitError", "CalibrationFailed", "LibraryNotFoundError", "Library", "init", "shutdown",
    "is_initialized", "check_version", "version", "version_string", "result_string",
    "last_error_message", "set_log_callback",
    # names and helpers
    "segment_name", "joint_name", "dof_name", "dof_names", "joint_parent", "link_state_string",
    "now_ns", "quaternion_to_euler", "quaternion_angle", "typical_range",
    # enums
    "Result", "LogLevel", "Side", "Segment", "UnitFlag", "LinkState", "Joint", "PoseFlag",
    "CalibrationKind", "CalibrationFlag", "CalibrationSource", "FilterFlag", "FirmwareFailure",
    "FirmwarePhase", "AngleConvention",
    # devices
    "open", "enumerate_devices", "Device", "DeviceInfo", "GloveInfo", "Stats", "Frame",
    "FrameRecords", "Pose", "HandVelocity",
    "BodyMeasurements", "HandGeometry", "CalibrationStatus", "CalibrationReport", "UnitResult",
    "UnitDetail",
    "CalibrationInfo",
    # simulator, filter, firmware, the ctypes layer
    "Simulator", "SimTruth", "OrientationFilter", "firmware", "capi",
    "UNITS_PER_SIDE", "JOINT_COUNT", "DOF_COUNT",
    # joint angles (docs/formats.md "Angles CSV")
    "Angles", "RomRow", "read_angles", "angles_from_poses", "joint_angles_from_pose",
    "typical_range_deg",
]
