// SPDX-License-Identifier: Apache-2.0
// The C API's structs, laid out as the C compiler lays them out (LayoutKind.Sequential with the
// platform's natural alignment, which is what the C99 header uses). Field names are the C names in
// PascalCase, one part per `_` (struct_size -> StructSize, mag_uT -> MagUT); C arrays are
// ByValArray (a two-dimensional C array is flattened row by row), C char arrays ByValTStr strings.
// tests/AbiTests.cs checks every struct's Marshal.SizeOf and every field's Marshal.OffsetOf
// against the C compiler's sizeof/offsetof (bindings/abi/gk_abi.py).
//
// Structs that carry `struct_size` must be made with their Create() method: it sets the size and
// allocates the arrays the marshaller copies (a null ByValArray cannot be passed in).
using System;
using System.Runtime.InteropServices;

namespace GloveKit {
  internal static class Sizes {
    internal static uint Of<T>() { return (uint)Marshal.SizeOf(typeof(T)); }
  }

  /// <summary>Options of <see cref="Library.Initialize"/> (C <c>gk_init_options</c>).</summary>
  [CName("gk_init_options")]
  [StructLayout(LayoutKind.Sequential)]
  public struct InitOptions {
    public uint StructSize;
    /// <summary>Lowest log level delivered.</summary>
    public LogLevel LogLevel;

    public static InitOptions Create(LogLevel level = LogLevel.Warning) {
      return new InitOptions { StructSize = Sizes.Of<InitOptions>(), LogLevel = level };
    }
  }

  /// <summary>One unit's calibrated sample in the unit's own axes (C <c>gk_unit_sample</c>).</summary>
  [CName("gk_unit_sample")]
  [StructLayout(LayoutKind.Sequential)]
  public struct UnitSample {
    /// <summary>Specific force, m/s^2 (+9.81 on the axis pointing up at rest).</summary>
    [MarshalAs(UnmanagedType.ByValArray, SizeConst = 3)] public float[] AccelMS2;
    /// <summary>Angular rate, rad/s.</summary>
    [MarshalAs(UnmanagedType.ByValArray, SizeConst = 3)] public float[] GyroRadS;
    /// <summary>Magnetic field, microtesla, in the accelerometer axes.</summary>
    [MarshalAs(UnmanagedType.ByValArray, SizeConst = 3)] public float[] MagUT;
    /// <summary>Bitwise OR of <see cref="UnitFlags"/>.</summary>
    public uint Flags;
    /// <summary>(w, x, y, z) of q_world_from_imu, world East-North-Up; valid with
    /// <see cref="UnitFlags.OrientationValid"/>.</summary>
    [MarshalAs(UnmanagedType.ByValArray, SizeConst = 4)] public float[] QWorldFromImu;

    public static UnitSample Create() {
      return new UnitSample { AccelMS2 = new float[3], GyroRadS = new float[3], MagUT = new float[3],
                              QWorldFromImu = new float[4] };
    }
    public UnitFlags UnitFlags { get { return (UnitFlags)Flags; } }
  }

  /// <summary>One side's sample frame (C <c>gk_frame</c>).</summary>
  [CName("gk_frame")]
  [StructLayout(LayoutKind.Sequential)]
  public struct Frame {
    public uint StructSize;
    public Side Side;
    /// <summary>Frames received on this side since start; 1 for the first.</summary>
    public ulong Index;
    public uint Sequence;
    public uint UnitCount;
    public long DeviceTimeUs;
    /// <summary>Sample time on the host clock (<see cref="Library.NowNs"/>).</summary>
    public long TNs;
    public long ReceivedNs;
    /// <summary>Indexed by <see cref="Segment"/>.</summary>
    [MarshalAs(UnmanagedType.ByValArray, SizeConst = Constants.UnitsPerSide)]
    public UnitSample[] Units;

    public static Frame Create() {
      var f = new Frame { StructSize = Sizes.Of<Frame>(), Units = new UnitSample[Constants.UnitsPerSide] };
      for (int i = 0; i < f.Units.Length; ++i) f.Units[i] = UnitSample.Create();
      return f;
    }
  }

  /// <summary>What <see cref="Device.Enumerate"/> found (C <c>gk_device_info</c>).</summary>
  [CName("gk_device_info")]
  [StructLayout(LayoutKind.Sequential, CharSet = CharSet.Ansi)]
  public struct DeviceInfo {
    public uint StructSize;
    [MarshalAs(UnmanagedType.ByValTStr, SizeConst = Constants.UriCapacity)] public string Uri;
    [MarshalAs(UnmanagedType.ByValTStr, SizeConst = 64)] public string Name;
    [MarshalAs(UnmanagedType.ByValTStr, SizeConst = Constants.SerialCapacity)] public string Serial;

    public static DeviceInfo Create() {
      return new DeviceInfo { StructSize = Sizes.Of<DeviceInfo>(), Uri = "", Name = "", Serial = "" };
    }
  }

  /// <summary>Identity and configuration of one glove (C <c>gk_glove_info</c>).</summary>
  [CName("gk_glove_info")]
  [StructLayout(LayoutKind.Sequential, CharSet = CharSet.Ansi)]
  public struct GloveInfo {
    public uint StructSize;
    public Side Side;
    [MarshalAs(UnmanagedType.ByValTStr, SizeConst = Constants.SerialCapacity)] public string Serial;
    /// <summary>Packed as GK_MAKE_VERSION (<see cref="Library.VersionText"/>).</summary>
    public uint FirmwareVersion;
    public uint HardwareId;
    public uint ProtocolVersion;
    public uint UnitCount;
    public float RateHz;
    public float GyroRangeRadS;
    public float AccelRangeMS2;

    public static GloveInfo Create() { return new GloveInfo { StructSize = Sizes.Of<GloveInfo>(), Serial = "" }; }
  }

  /// <summary>Streaming statistics of one side (C <c>gk_stats</c>).</summary>
  [CName("gk_stats")]
  [StructLayout(LayoutKind.Sequential)]
  public struct Stats {
    public uint StructSize;
    public Side Side;
    public ulong Frames;
    public ulong Bytes;
    public ulong CrcErrors;
    public ulong FramingErrors;
    public ulong BytesSkipped;
    public ulong Gaps;
    public ulong FramesLost;
    public ulong Disconnects;
    public double RateHz;
    [MarshalAs(UnmanagedType.ByValArray, SizeConst = Constants.UnitsPerSide)] public uint[] UnitFlags;

    public static Stats Create() {
      return new Stats { StructSize = Sizes.Of<Stats>(), UnitFlags = new uint[Constants.UnitsPerSide] };
    }
  }

  /// <summary>The pose of one joint in the body frame (C <c>gk_joint_pose</c>): +X right, +Y up,
  /// -Z forward, metres, right-handed.</summary>
  [CName("gk_joint_pose")]
  [StructLayout(LayoutKind.Sequential)]
  public struct JointPose {
    [MarshalAs(UnmanagedType.ByValArray, SizeConst = 3)] public float[] PositionM;
    /// <summary>q_body_from_joint as (w, x, y, z).</summary>
    [MarshalAs(UnmanagedType.ByValArray, SizeConst = 4)] public float[] Orientation;
    public float RadiusM;
    public uint Valid;

    public static JointPose Create() { return new JointPose { PositionM = new float[3], Orientation = new float[4] }; }
  }

  /// <summary>Body measurements the arm-hand model is scaled from, metres
  /// (C <c>gk_body_measurements</c>).</summary>
  [CName("gk_body_measurements")]
  [StructLayout(LayoutKind.Sequential)]
  public struct BodyMeasurements {
    public uint StructSize;
    public float HandLengthM;
    public float HandWidthM;
    public float ForearmLengthM;
    public float UpperArmLengthM;
    public float ShoulderWidthM;

    /// <summary>An average adult, as GK_BODY_MEASUREMENTS_INIT.</summary>
    public static BodyMeasurements Create() {
      return new BodyMeasurements { StructSize = Sizes.Of<BodyMeasurements>(), HandLengthM = 0.185f,
                                    HandWidthM = 0.085f, ForearmLengthM = 0.265f,
                                    UpperArmLengthM = 0.300f, ShoulderWidthM = 0.360f };
    }
  }

  /// <summary>Every length of one hand of the model, metres (C <c>gk_hand_geometry</c>,
  /// docs/body-model.md). Points in the right hand's hand frame, also for the left side; the
  /// per-finger arrays are flattened row by row (index, middle, ring, little; x, y, z or
  /// proximal, intermediate, distal): element [3 * finger + k].</summary>
  [CName("gk_hand_geometry")]
  [StructLayout(LayoutKind.Sequential)]
  public struct HandGeometry {
    public uint StructSize;
    [MarshalAs(UnmanagedType.ByValArray, SizeConst = 12)] public float[] FingerMetacarpalBaseM;
    [MarshalAs(UnmanagedType.ByValArray, SizeConst = 12)] public float[] FingerMcpM;
    [MarshalAs(UnmanagedType.ByValArray, SizeConst = 12)] public float[] FingerPhalanxLengthM;
    [MarshalAs(UnmanagedType.ByValArray, SizeConst = 3)] public float[] ThumbCmcM;
    [MarshalAs(UnmanagedType.ByValArray, SizeConst = 3)] public float[] ThumbLengthM;
    [MarshalAs(UnmanagedType.ByValArray, SizeConst = Constants.HandJointCount)]
    public float[] JointRadiusM;

    /// <summary>An empty geometry with its size and arrays set, to be filled by the library.</summary>
    public static HandGeometry Create() {
      return new HandGeometry { StructSize = Sizes.Of<HandGeometry>(), FingerMetacarpalBaseM = new float[12],
                                FingerMcpM = new float[12], FingerPhalanxLengthM = new float[12],
                                ThumbCmcM = new float[3], ThumbLengthM = new float[3],
                                JointRadiusM = new float[Constants.HandJointCount] };
    }

    /// <summary>The model's default geometry for <paramref name="m"/>
    /// (gk_hand_geometry_from_measurements).</summary>
    public static HandGeometry FromMeasurements(BodyMeasurements m) {
      m.StructSize = Sizes.Of<BodyMeasurements>();
      var g = Create();
      GloveKitException.Check(Interop.Native.gk_hand_geometry_from_measurements(ref m, ref g));
      return g;
    }
  }

  /// <summary>The solved pose of one side for one frame (C <c>gk_hand_pose</c>).</summary>
  [CName("gk_hand_pose")]
  [StructLayout(LayoutKind.Sequential)]
  public struct HandPose {
    public uint StructSize;
    public Side Side;
    public ulong Index;
    public long TNs;
    public long DeviceTimeUs;
    /// <summary>Bitwise OR of <see cref="PoseFlags"/>.</summary>
    public uint Flags;
    public uint MeasuredUnits;
    public uint DofValid;
    public uint DofAtLimit;
    [MarshalAs(UnmanagedType.ByValArray, SizeConst = Constants.DofCount)] public float[] JointAnglesRad;
    /// <summary>Indexed by <see cref="Joint"/>, in the body frame.</summary>
    [MarshalAs(UnmanagedType.ByValArray, SizeConst = Constants.JointCount)] public JointPose[] Joints;
    /// <summary>Bit d: angle d is outside its joint limit (clamped in <see cref="LimitMode.Clamp"/>).
    /// Since 0.9.0.</summary>
    public uint DofBeyondLimit;

    public static HandPose Create() {
      var p = new HandPose { StructSize = Sizes.Of<HandPose>(), JointAnglesRad = new float[Constants.DofCount],
                             Joints = new JointPose[Constants.JointCount] };
      for (int i = 0; i < p.Joints.Length; ++i) p.Joints[i] = JointPose.Create();
      return p;
    }
    public PoseFlags PoseFlags { get { return (PoseFlags)Flags; } }
  }

  /// <summary>The motion of one joint in the body frame, as XrHandJointVelocityEXT carries it
  /// (C <c>gk_joint_velocity</c>). Since 0.12.0.</summary>
  [CName("gk_joint_velocity")]
  [StructLayout(LayoutKind.Sequential)]
  public struct JointVelocity {
    /// <summary>Velocity of the joint centre, m/s.</summary>
    [MarshalAs(UnmanagedType.ByValArray, SizeConst = 3)] public float[] LinearMS;
    /// <summary>Angular velocity of the joint frame, body frame axes, rad/s.</summary>
    [MarshalAs(UnmanagedType.ByValArray, SizeConst = 3)] public float[] AngularRadS;
    public uint Valid;

    public static JointVelocity Create() { return new JointVelocity { LinearMS = new float[3], AngularRadS = new float[3] }; }
  }

  /// <summary>The joint velocities of a pose from Device.TryGetPoseAt, and the frames it came from
  /// (C <c>gk_hand_velocity</c>). Since 0.12.0.</summary>
  [CName("gk_hand_velocity")]
  [StructLayout(LayoutKind.Sequential)]
  public struct HandVelocity {
    public uint StructSize;
    public Side Side;
    /// <summary>The time asked for, ns (Library.NowNs clock).</summary>
    public long TNs;
    /// <summary>Sample times of the older and the newer solved frame used.</summary>
    [MarshalAs(UnmanagedType.ByValArray, SizeConst = 2)] public long[] FrameTNs;
    /// <summary>How far past the newest frame the pose was predicted, ns; 0 when not.</summary>
    public long PredictionNs;
    /// <summary>Indexed by <see cref="Joint"/>, in the body frame.</summary>
    [MarshalAs(UnmanagedType.ByValArray, SizeConst = Constants.JointCount)] public JointVelocity[] Joints;

    public static HandVelocity Create() {
      var v = new HandVelocity { StructSize = Sizes.Of<HandVelocity>(), FrameTNs = new long[2],
                                 Joints = new JointVelocity[Constants.JointCount] };
      for (int i = 0; i < v.Joints.Length; ++i) v.Joints[i] = JointVelocity.Create();
      return v;
    }
  }

  /// <summary>Live progress of one unit (C <c>gk_calibration_unit_status</c>).</summary>
  [CName("gk_calibration_unit_status")]
  [StructLayout(LayoutKind.Sequential)]
  public struct CalibrationUnitStatus {
    public float Progress;
    public uint Done;
  }

  /// <summary>Live progress of the running calibration on one side
  /// (C <c>gk_calibration_status</c>).</summary>
  [CName("gk_calibration_status")]
  [StructLayout(LayoutKind.Sequential, CharSet = CharSet.Ansi)]
  public struct CalibrationStatus {
    public uint StructSize;
    public CalibrationKind Kind;
    public Side Side;
    /// <summary>Pose: 0 hold the N-pose, 1 hold the forward pose, 2 both found.</summary>
    public uint Step;
    public float Progress;
    public float StillS;
    public uint Done;
    public ulong Frames;
    [MarshalAs(UnmanagedType.ByValArray, SizeConst = Constants.UnitsPerSide)]
    public CalibrationUnitStatus[] Units;
    /// <summary>Why the side waits, in words: the unit that moves and how fast, or how long the
    /// hold has lasted (C <c>reason</c>, since 0.8.0).</summary>
    [MarshalAs(UnmanagedType.ByValTStr, SizeConst = 128)] public string Reason;

    public static CalibrationStatus Create() {
      return new CalibrationStatus { StructSize = Sizes.Of<CalibrationStatus>(),
                                     Units = new CalibrationUnitStatus[Constants.UnitsPerSide] };
    }
  }

  /// <summary>Result of one unit (C <c>gk_calibration_unit_result</c>).</summary>
  [CName("gk_calibration_unit_result")]
  [StructLayout(LayoutKind.Sequential, CharSet = CharSet.Ansi)]
  public struct CalibrationUnitResult {
    public uint Accepted;
    public float Residual;
    [MarshalAs(UnmanagedType.ByValTStr, SizeConst = 96)] public string Reason;
  }

  /// <summary>Result of a finished calibration run (C <c>gk_calibration_report</c>).</summary>
  [CName("gk_calibration_report")]
  [StructLayout(LayoutKind.Sequential, CharSet = CharSet.Ansi)]
  public struct CalibrationReport {
    public uint StructSize;
    public CalibrationKind Kind;
    public uint Ok;
    public float HeadingRad;
    [MarshalAs(UnmanagedType.ByValTStr, SizeConst = 512)] public string Message;
    [MarshalAs(UnmanagedType.ByValArray, SizeConst = 2)] public uint[] SidePresent;
    /// <summary>C <c>units[2][18]</c> flattened: use <see cref="Unit"/>.</summary>
    [MarshalAs(UnmanagedType.ByValArray, SizeConst = 2 * Constants.UnitsPerSide)]
    public CalibrationUnitResult[] Units;

    public static CalibrationReport Create() {
      var r = new CalibrationReport { StructSize = Sizes.Of<CalibrationReport>(), Message = "",
                                      SidePresent = new uint[2],
                                      Units = new CalibrationUnitResult[2 * Constants.UnitsPerSide] };
      for (int i = 0; i < r.Units.Length; ++i) r.Units[i].Reason = "";
      return r;
    }
    /// <summary>The result of one unit, C <c>units[side][segment]</c>.</summary>
    public CalibrationUnitResult Unit(Side side, Segment segment) {
      return Units[(int)side * Constants.UnitsPerSide + (int)segment];
    }
  }

  /// <summary>One unit's calibration in detail (C <c>gk_calibration_unit_detail</c>).</summary>
  [CName("gk_calibration_unit_detail")]
  [StructLayout(LayoutKind.Sequential, CharSet = CharSet.Ansi)]
  public struct CalibrationUnitDetail {
    public uint StructSize;
    public Side Side;
    public Segment Segment;
    public CalibrationKind Kind;
    public float Progress;
    public uint Done;
    public uint Samples;
    public float AccelCoverage;
    public float MagCoverage;
    public uint RestSamples;
    public CalibrationKind ResultKind;
    public uint Accepted;
    public float AccelResidual;
    public float MagResidual;
    public float ResultAccelCoverage;
    public float ResultMagCoverage;
    [MarshalAs(UnmanagedType.ByValArray, SizeConst = 3)] public float[] GyroBiasRadS;
    public float GyroBiasStdRadS;
    [MarshalAs(UnmanagedType.ByValTStr, SizeConst = 96)] public string Reason;

    public static CalibrationUnitDetail Create() {
      return new CalibrationUnitDetail { StructSize = Sizes.Of<CalibrationUnitDetail>(),
                                         GyroBiasRadS = new float[3], Reason = "" };
    }
  }

  /// <summary>Which calibration a glove uses and where it came from
  /// (C <c>gk_calibration_info</c>).</summary>
  [CName("gk_calibration_info")]
  [StructLayout(LayoutKind.Sequential, CharSet = CharSet.Ansi)]
  public struct CalibrationInfo {
    public uint StructSize;
    public Side Side;
    public CalibrationSource Source;
    public uint CalibratedUnits;
    public CalibrationSource PoseSource;
    public uint HasPose;
    public uint Unsaved;
    [MarshalAs(UnmanagedType.ByValTStr, SizeConst = 24)] public string CreatedUtc;
    [MarshalAs(UnmanagedType.ByValTStr, SizeConst = Constants.PathCapacity)] public string Path;
    public uint DeviceCopy;
    [MarshalAs(UnmanagedType.ByValTStr, SizeConst = 512)] public string Message;

    public static CalibrationInfo Create() {
      return new CalibrationInfo { StructSize = Sizes.Of<CalibrationInfo>(), CreatedUtc = "", Path = "",
                                   Message = "" };
    }
  }

  /// <summary>Ground truth of one simulated unit (C <c>gk_sim_unit_truth</c>).</summary>
  [CName("gk_sim_unit_truth")]
  [StructLayout(LayoutKind.Sequential)]
  public struct SimUnitTruth {
    [MarshalAs(UnmanagedType.ByValArray, SizeConst = 4)] public float[] QWorldFromImu;
    [MarshalAs(UnmanagedType.ByValArray, SizeConst = 4)] public float[] QBodyFromImu;
    public UnitSample Sample;
  }

  /// <summary>Ground truth of one side in one simulated frame (C <c>gk_sim_truth</c>).</summary>
  [CName("gk_sim_truth")]
  [StructLayout(LayoutKind.Sequential)]
  public struct SimTruth {
    public uint StructSize;
    public Side Side;
    public double TS;
    public long DeviceTimeUs;
    public uint Sequence;
    [MarshalAs(UnmanagedType.ByValArray, SizeConst = Constants.UnitsPerSide)] public SimUnitTruth[] Units;
    [MarshalAs(UnmanagedType.ByValArray, SizeConst = Constants.JointCount)] public JointPose[] Joints;
    [MarshalAs(UnmanagedType.ByValArray, SizeConst = Constants.DofCount)] public float[] JointAnglesRad;

    public static SimTruth Create() {
      var t = new SimTruth { StructSize = Sizes.Of<SimTruth>(), Units = new SimUnitTruth[Constants.UnitsPerSide],
                             Joints = new JointPose[Constants.JointCount],
                             JointAnglesRad = new float[Constants.DofCount] };
      for (int i = 0; i < t.Units.Length; ++i) {
        t.Units[i].QWorldFromImu = new float[4];
        t.Units[i].QBodyFromImu = new float[4];
        t.Units[i].Sample = UnitSample.Create();
      }
      for (int i = 0; i < t.Joints.Length; ++i) t.Joints[i] = JointPose.Create();
      return t;
    }
  }

  /// <summary>Thresholds of a gesture tracker (C <c>gk_gesture_params</c>, docs/gestures.md).</summary>
  [CName("gk_gesture_params")]
  [StructLayout(LayoutKind.Sequential)]
  public struct GestureParams {
    public uint StructSize;
    public float PinchClosedGapM;
    public float PinchOpenGapM;
    public float PinchBeginStrength;
    public float PinchEndStrength;
    public float GrabOpenCurl;
    public float GrabClosedCurl;
    public float GrabBeginStrength;
    public float GrabEndStrength;
    /// <summary>[finger * 3 + joint]: MCP, PIP, DIP of index .. little, rad.</summary>
    [MarshalAs(UnmanagedType.ByValArray, SizeConst = 12)] public float[] FingerCurlFullRad;
    [MarshalAs(UnmanagedType.ByValArray, SizeConst = 2)] public float[] ThumbCurlFullRad;
    public float FingerSplayFullRad;
    public float ThumbSplayZeroRad;
    public float ThumbSplayFullRad;

    /// <summary>GK_GESTURE_PARAMS_INIT: the defaults of docs/gestures.md.</summary>
    public static GestureParams Create() {
      var p = new GestureParams {
        StructSize = Sizes.Of<GestureParams>(), PinchClosedGapM = 0.010f, PinchOpenGapM = 0.045f,
        PinchBeginStrength = 0.85f, PinchEndStrength = 0.60f, GrabOpenCurl = 0.30f, GrabClosedCurl = 0.70f,
        GrabBeginStrength = 0.85f, GrabEndStrength = 0.50f, FingerCurlFullRad = new float[12],
        ThumbCurlFullRad = new float[] { 1.0f, 1.3f }, FingerSplayFullRad = 0.35f, ThumbSplayZeroRad = 0.20f,
        ThumbSplayFullRad = 0.90f
      };
      for (int f = 0; f < Constants.FingerCount; ++f) {
        p.FingerCurlFullRad[3 * f] = 1.57f;
        p.FingerCurlFullRad[3 * f + 1] = 1.75f;
        p.FingerCurlFullRad[3 * f + 2] = 1.22f;
      }
      return p;
    }
  }

  /// <summary>The gestures of one pose (C <c>gk_hand_gestures</c>, docs/gestures.md).</summary>
  [CName("gk_hand_gestures")]
  [StructLayout(LayoutKind.Sequential)]
  public struct HandGestures {
    public uint StructSize;
    public Side Side;
    public ulong Index;
    public long TNs;
    public uint Flags;
    [MarshalAs(UnmanagedType.ByValArray, SizeConst = Constants.FingerCount)] public float[] PinchStrength;
    [MarshalAs(UnmanagedType.ByValArray, SizeConst = Constants.FingerCount)] public float[] PinchGapM;
    public uint PinchValid;
    public float GrabStrength;
    [MarshalAs(UnmanagedType.ByValArray, SizeConst = Constants.DigitCount)] public float[] Curl;
    [MarshalAs(UnmanagedType.ByValArray, SizeConst = Constants.DigitCount)] public float[] Splay;
    public uint DigitValid;
    public JointPose Aim;

    /// <summary>GK_HAND_GESTURES_INIT: size and arrays set, to be filled by the library.</summary>
    public static HandGestures Create() {
      return new HandGestures {
        StructSize = Sizes.Of<HandGestures>(), PinchStrength = new float[Constants.FingerCount],
        PinchGapM = new float[Constants.FingerCount], Curl = new float[Constants.DigitCount],
        Splay = new float[Constants.DigitCount], Aim = JointPose.Create()
      };
    }
  }

  /// <summary>A pinch or grab that began or ended (C <c>gk_gesture_event</c>).</summary>
  [CName("gk_gesture_event")]
  [StructLayout(LayoutKind.Sequential)]
  public struct GestureEvent {
    public uint StructSize;
    public GestureEventKind Kind;
    public Side Side;
    public uint Finger;
    public ulong Index;
    public long TNs;
    public float Strength;
  }

  /// <summary>Options of <see cref="OrientationFilter"/> (C <c>gk_filter_options</c>).</summary>
  [CName("gk_filter_options")]
  [StructLayout(LayoutKind.Sequential)]
  public struct FilterOptions {
    public uint StructSize;
    /// <summary>1: 9D, heading from the magnetometer (default); 0: 6D.</summary>
    public int UseMagnetometer;
    public float MagDelayS;

    /// <summary>GK_FILTER_OPTIONS_INIT: 9D, no magnetometer delay.</summary>
    public static FilterOptions Create() {
      return new FilterOptions { StructSize = Sizes.Of<FilterOptions>(), UseMagnetometer = 1, MagDelayS = 0f };
    }
  }

  /// <summary>Header of a .gkfw image and the outcome of checking it (C <c>gk_firmware_info</c>).</summary>
  [CName("gk_firmware_info")]
  [StructLayout(LayoutKind.Sequential)]
  public struct FirmwareInfo {
    public uint StructSize;
    public uint FormatVersion;
    public uint HardwareId;
    public uint FirmwareVersion;
    public uint LoadAddress;
    public uint PayloadLength;
    [MarshalAs(UnmanagedType.ByValArray, SizeConst = 32)] public byte[] PayloadSha256;
    [MarshalAs(UnmanagedType.ByValArray, SizeConst = 8)] public byte[] KeyId;
    public int SignatureChecked;
    /// <summary>A <see cref="FirmwareFailure"/>.</summary>
    public int Failure;

    public static FirmwareInfo Create() {
      return new FirmwareInfo { StructSize = Sizes.Of<FirmwareInfo>(), PayloadSha256 = new byte[32], KeyId = new byte[8] };
    }
  }

  /// <summary>Options of <see cref="Firmware.Update"/> (C <c>gk_firmware_update_options</c>).
  /// The strings are UTF-8 buffers the caller pins (<see cref="Firmware.Update"/> does it).</summary>
  [CName("gk_firmware_update_options")]
  [StructLayout(LayoutKind.Sequential)]
  public struct FirmwareUpdateOptions {
    public uint StructSize;
    public IntPtr DeviceUri;
    public IntPtr PublicKeyPath;
    public int AllowDowngrade;
    public int HasExpectedHardwareId;
    public uint ExpectedHardwareId;
    public uint BootloaderWaitMs;
    /// <summary>A <see cref="Interop.FirmwareProgressCallback"/> as a function pointer, or zero.</summary>
    public IntPtr Progress;
    public IntPtr ProgressPayload;

    public static FirmwareUpdateOptions Create() {
      return new FirmwareUpdateOptions { StructSize = Sizes.Of<FirmwareUpdateOptions>() };
    }
  }

  /// <summary>What a firmware update did (C <c>gk_firmware_report</c>).</summary>
  [CName("gk_firmware_report")]
  [StructLayout(LayoutKind.Sequential)]
  public struct FirmwareReport {
    public uint StructSize;
    public int Failure;
    public int DeviceTouched;
    public int HasGlove;
    public uint GloveHardwareId;
    public uint GloveFirmwareVersion;
    public uint ImageFirmwareVersion;

    public static FirmwareReport Create() { return new FirmwareReport { StructSize = Sizes.Of<FirmwareReport>() }; }
  }
}
