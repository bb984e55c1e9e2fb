// SPDX-License-Identifier: Apache-2.0
// The C API's enums, mirrored value for value (sdk/include/glovekit/glovekit.h, firmware.h).
// Member names are the C names without the enum's common prefix, in PascalCase
// (GK_ERROR_INVALID_ARGUMENT -> Result.ErrorInvalidArgument); the `_MAX_ENUM` members that pin
// the C enums to 32 bits are left out: every enum here is 32 bits wide already.
// tests/AbiTests.cs checks every value against the description built from the header.
using System;

namespace GloveKit {
  /// <summary>C <c>gk_angle_convention</c>: what joint angles are measured from
  /// (docs/joint-angles.md).</summary>
  [CName("gk_angle_convention")]
  public enum AngleConvention {
    Forward = 0,
    Anatomical = 1,
  }

  /// <summary>C <c>gk_calibration_flag</c>.</summary>
  [Flags]
  [CName("gk_calibration_flag")]
  public enum CalibrationFlags : uint {
    AutoFinish = 1,
    Factory = 2,
  }

  /// <summary>C <c>gk_calibration_kind</c>.</summary>
  [CName("gk_calibration_kind")]
  public enum CalibrationKind {
    None = 0,
    Sensors = 1,
    GyroBias = 2,
    Pose = 3,
  }

  /// <summary>C <c>gk_calibration_source</c>.</summary>
  [CName("gk_calibration_source")]
  public enum CalibrationSource {
    Factory = 0,
    HostFile = 1,
    Device = 2,
    Session = 3,
    DeviceFactory = 4,
  }

  /// <summary>C <c>gk_filter_flag</c>.</summary>
  [Flags]
  [CName("gk_filter_flag")]
  public enum FilterFlags : uint {
    Valid = 1,
    HeadingValid = 2,
    BadInput = 4,
    MagDisturbed = 8,
    AtRest = 16,
  }

  /// <summary>C <c>gk_gesture_flag</c>; bits 0-5 are XrHandTrackingAimFlagsFB's.</summary>
  [Flags]
  [CName("gk_gesture_flag")]
  public enum GestureFlags : uint {
    Computed = 1,
    AimValid = 2,
    IndexPinching = 4,
    MiddlePinching = 8,
    RingPinching = 16,
    LittlePinching = 32,
    Grabbing = 1u << 16,
  }

  /// <summary>C <c>gk_gesture_event_kind</c>.</summary>
  [CName("gk_gesture_event_kind")]
  public enum GestureEventKind {
    PinchBegin = 0,
    PinchEnd = 1,
    GrabBegin = 2,
    GrabEnd = 3,
  }

  /// <summary>C <c>gk_firmware_failure</c>.</summary>
  [CName("gk_firmware_failure")]
  public enum FirmwareFailure {
    None = 0,
    Malformed = 1,
    Hash = 2,
    Signature = 3,
    WrongHardware = 4,
    Downgrade = 5,
    Device = 6,
    NoBootloader = 7,
    Transfer = 8,
    Verify = 9,
    Io = 10,
  }

  /// <summary>C <c>gk_firmware_phase</c>.</summary>
  [CName("gk_firmware_phase")]
  public enum FirmwarePhase {
    Check = 0,
    Reboot = 1,
    Erase = 2,
    Download = 3,
    Verify = 4,
    Leave = 5,
  }

  /// <summary>C <c>gk_joint</c>.</summary>
  [CName("gk_joint")]
  public enum Joint {
    Palm = 0,
    Wrist = 1,
    ThumbMetacarpal = 2,
    ThumbProximal = 3,
    ThumbDistal = 4,
    ThumbTip = 5,
    IndexMetacarpal = 6,
    IndexProximal = 7,
    IndexIntermediate = 8,
    IndexDistal = 9,
    IndexTip = 10,
    MiddleMetacarpal = 11,
    MiddleProximal = 12,
    MiddleIntermediate = 13,
    MiddleDistal = 14,
    MiddleTip = 15,
    RingMetacarpal = 16,
    RingProximal = 17,
    RingIntermediate = 18,
    RingDistal = 19,
    RingTip = 20,
    LittleMetacarpal = 21,
    LittleProximal = 22,
    LittleIntermediate = 23,
    LittleDistal = 24,
    LittleTip = 25,
    Shoulder = 26,
    Elbow = 27,
  }

  /// <summary>C <c>gk_limit_mode</c>: what the joint limits do (docs/joint-angles.md "Limits and
  /// modes").</summary>
  [CName("gk_limit_mode")]
  public enum LimitMode {
    Clamp = 0,
    Measure = 1,
  }

  /// <summary>C <c>gk_link_state</c>.</summary>
  [CName("gk_link_state")]
  public enum LinkState {
    Connected = 0,
    Streaming = 1,
    Disconnected = 2,
    Reconnecting = 3,
    Ended = 4,
    WrongGlove = 5,
  }

  /// <summary>C <c>gk_log_level</c>.</summary>
  [CName("gk_log_level")]
  public enum LogLevel {
    Trace = 0,
    Debug = 1,
    Info = 2,
    Warning = 3,
    Error = 4,
    Off = 5,
  }

  /// <summary>C <c>gk_pose_flag</c>.</summary>
  [Flags]
  [CName("gk_pose_flag")]
  public enum PoseFlags : uint {
    AllValid = 1,
    MagDisturbed = 2,
    /// <summary>Device.TryGetPoseAt: between two solved frames (slerp per joint). Since 0.12.0.</summary>
    Interpolated = 4,
    /// <summary>Device.TryGetPoseAt: predicted past the newest solved frame. Since 0.12.0.</summary>
    Predicted = 8,
  }

  /// <summary>C <c>gk_result</c>.</summary>
  [CName("gk_result")]
  public enum Result {
    ErrorCalibrationFailed = -15,
    ErrorVersionMismatch = -14,
    ErrorPermissionDenied = -13,
    ErrorDisconnected = -12,
    ErrorOutOfMemory = -11,
    ErrorCorruptData = -10,
    ErrorProtocol = -9,
    ErrorBadState = -8,
    ErrorBufferTooSmall = -7,
    ErrorTimeout = -6,
    ErrorIo = -5,
    ErrorNotFound = -4,
    ErrorNotInitialized = -3,
    ErrorInvalidArgument = -2,
    ErrorUnknown = -1,
    Ok = 0,
  }

  /// <summary>C <c>gk_segment</c>.</summary>
  [CName("gk_segment")]
  public enum Segment {
    UpperArm = 0,
    Forearm = 1,
    Hand = 2,
    ThumbMetacarpal = 3,
    ThumbProximal = 4,
    ThumbDistal = 5,
    IndexProximal = 6,
    IndexIntermediate = 7,
    IndexDistal = 8,
    MiddleProximal = 9,
    MiddleIntermediate = 10,
    MiddleDistal = 11,
    RingProximal = 12,
    RingIntermediate = 13,
    RingDistal = 14,
    LittleProximal = 15,
    LittleIntermediate = 16,
    LittleDistal = 17,
  }

  /// <summary>C <c>gk_side</c>.</summary>
  [CName("gk_side")]
  public enum Side {
    Left = 0,
    Right = 1,
  }

  /// <summary>C <c>gk_unit_flag</c>.</summary>
  [Flags]
  [CName("gk_unit_flag")]
  public enum UnitFlags : uint {
    AccelSaturated = 1,
    GyroSaturated = 2,
    MagSaturated = 4,
    Missing = 8,
    Stale = 16,
    Uncalibrated = 32,
    OrientationValid = 64,
    MagDisturbed = 128,
    AtRest = 256,
    NoSensorData = 512,
  }

}
