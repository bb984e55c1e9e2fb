// SPDX-License-Identifier: Apache-2.0
// The P/Invoke layer: one DllImport per function of glovekit.h and firmware.h, named as in C,
// the callback typedefs as delegates and the opaque handles as SafeHandles. The idiomatic API
// (Device, Simulator, OrientationFilter, Library, Firmware) is built on it; it is public for
// programs that want the C API as it is.
//
// Conventions that keep it right on Mono, .NET and Unity (Mono and IL2CPP):
// - `const char *` results are IntPtr, read with Utf8.Decode: a `string` result would make the
//   marshaller free the library's static storage.
// - `const char *` arguments are NUL-terminated UTF-8 byte arrays (Utf8.Encode), since the C API
//   is UTF-8 on every platform.
// - structs with struct_size are passed `ref` (the library reads struct_size before it writes).
// - optional pointers (NULL allowed) have an IntPtr overload, and so have the per-frame pose and
//   frame functions (src/PoseBuffer.cs: native memory, so that a call allocates nothing).
// tests/AbiTests.cs checks every declaration here against the header's description.
using System;
using System.Runtime.InteropServices;
using Microsoft.Win32.SafeHandles;

namespace GloveKit.Interop {
  /// <summary>C <c>gk_log_callback</c>; <paramref name="message"/> is a UTF-8 `const char *`.</summary>
  [CName("gk_log_callback")]
  [UnmanagedFunctionPointer(CallingConvention.Cdecl)]
  public delegate void LogCallback(LogLevel level, IntPtr message, IntPtr payload);

  /// <summary>C <c>gk_frame_callback</c>; <paramref name="frame"/> points to a gk_frame valid
  /// only during the call.</summary>
  [CName("gk_frame_callback")]
  [UnmanagedFunctionPointer(CallingConvention.Cdecl)]
  public delegate void FrameCallback(IntPtr device, IntPtr frame, IntPtr payload);

  /// <summary>C <c>gk_link_callback</c>.</summary>
  [CName("gk_link_callback")]
  [UnmanagedFunctionPointer(CallingConvention.Cdecl)]
  public delegate void LinkCallback(IntPtr device, Side side, LinkState state, IntPtr message,
                                    IntPtr payload);

  /// <summary>C <c>gk_pose_callback</c>; <paramref name="pose"/> points to a gk_hand_pose.</summary>
  [CName("gk_pose_callback")]
  [UnmanagedFunctionPointer(CallingConvention.Cdecl)]
  public delegate void PoseCallback(IntPtr device, IntPtr pose, IntPtr payload);

  /// <summary>C <c>gk_gesture_callback</c>; <paramref name="gestureEvent"/> points to a
  /// gk_gesture_event valid only during the call.</summary>
  [CName("gk_gesture_callback")]
  [UnmanagedFunctionPointer(CallingConvention.Cdecl)]
  public delegate void GestureCallback(IntPtr tracker, IntPtr gestureEvent, IntPtr payload);

  /// <summary>C <c>gk_firmware_progress_callback</c>.</summary>
  [CName("gk_firmware_progress_callback")]
  [UnmanagedFunctionPointer(CallingConvention.Cdecl)]
  public delegate void FirmwareProgressCallback(FirmwarePhase phase, ulong done, ulong total,
                                                IntPtr payload);

  /// <summary>An open device (C <c>gk_device *</c>); closing it stops its streams first.</summary>
  [CName("gk_device")]
  public sealed class DeviceHandle : SafeHandleZeroOrMinusOneIsInvalid {
    public DeviceHandle() : base(true) {}

    /// <summary>The GCHandle (weak) of the Device that the callbacks' payload names; freed only
    /// after gk_device_close(), when no callback can run any more.</summary>
    internal IntPtr Payload;

    protected override bool ReleaseHandle() {
      Result r = Native.gk_device_close(handle);
      // A refused close (from one of the device's own callbacks, docs/threading.md) leaves the
      // device streaming and calling back with the payload: it must stay valid then.
      if (r == Result.Ok && Payload != IntPtr.Zero) {
        GCHandle.FromIntPtr(Payload).Free();
        Payload = IntPtr.Zero;
      }
      return r == Result.Ok;
    }
  }

  /// <summary>A simulator (C <c>gk_sim *</c>).</summary>
  [CName("gk_sim")]
  public sealed class SimHandle : SafeHandleZeroOrMinusOneIsInvalid {
    public SimHandle() : base(true) {}
    protected override bool ReleaseHandle() { return Native.gk_sim_close(handle) == Result.Ok; }
  }

  /// <summary>An orientation filter (C <c>gk_orientation_filter *</c>).</summary>
  [CName("gk_orientation_filter")]
  public sealed class FilterHandle : SafeHandleZeroOrMinusOneIsInvalid {
    public FilterHandle() : base(true) {}
    protected override bool ReleaseHandle() {
      return Native.gk_orientation_filter_destroy(handle) == Result.Ok;
    }
  }

  /// <summary>A gesture tracker (C <c>gk_gesture_tracker *</c>, docs/gestures.md).</summary>
  [CName("gk_gesture_tracker")]
  public sealed class GestureTrackerHandle : SafeHandleZeroOrMinusOneIsInvalid {
    public GestureTrackerHandle() : base(true) {}
    protected override bool ReleaseHandle() {
      return Native.gk_gesture_tracker_destroy(handle) == Result.Ok;
    }
  }

  /// <summary>Every function of the C API, as declared in C (see the file comment).</summary>
  public static class Native {
    /// <summary>The library's name: libglovekit.so on Linux, glovekit.dll on Windows,
    /// libglovekit.dylib on macOS; Unity loads it from the package's Plugins folder.</summary>
    public const string Library = "glovekit";
    private const CallingConvention Cdecl = CallingConvention.Cdecl;

    // version
    [DllImport(Library, CallingConvention = Cdecl)] public static extern uint gk_version();
    [DllImport(Library, CallingConvention = Cdecl)] public static extern IntPtr gk_version_string();

    // errors
    [DllImport(Library, CallingConvention = Cdecl)] public static extern IntPtr gk_result_string(Result result);
    [DllImport(Library, CallingConvention = Cdecl)] public static extern IntPtr gk_last_error_message();

    // logging
    [DllImport(Library, CallingConvention = Cdecl)]
    public static extern Result gk_set_log_callback(LogCallback callback, LogLevel minLevel, IntPtr payload);

    // library
    [DllImport(Library, CallingConvention = Cdecl)] public static extern Result gk_init(ref InitOptions options);
    [DllImport(Library, CallingConvention = Cdecl)] public static extern Result gk_init(IntPtr options);
    [DllImport(Library, CallingConvention = Cdecl)] public static extern Result gk_shutdown();
    [DllImport(Library, CallingConvention = Cdecl)] public static extern int gk_is_initialized();

    // devices
    [DllImport(Library, CallingConvention = Cdecl)] public static extern IntPtr gk_segment_name(Segment segment);
    [DllImport(Library, CallingConvention = Cdecl)] public static extern long gk_now_ns();
    [DllImport(Library, CallingConvention = Cdecl)]
    public static extern Result gk_enumerate_devices([In, Out] DeviceInfo[] infos, uint capacity, out uint count);
    [DllImport(Library, CallingConvention = Cdecl)]
    public static extern Result gk_device_open(out DeviceHandle device, byte[] uri);
    [DllImport(Library, CallingConvention = Cdecl)]
    public static extern Result gk_device_get_uri(DeviceHandle device, [Out] byte[] buffer, uint capacity,
                                                  out uint length);
    [DllImport(Library, CallingConvention = Cdecl)] public static extern Result gk_device_close(IntPtr device);
    [DllImport(Library, CallingConvention = Cdecl)] public static extern Result gk_device_start(DeviceHandle device);
    [DllImport(Library, CallingConvention = Cdecl)] public static extern Result gk_device_stop(DeviceHandle device);
    [DllImport(Library, CallingConvention = Cdecl)]
    public static extern int gk_device_has_side(DeviceHandle device, Side side);
    [DllImport(Library, CallingConvention = Cdecl)]
    public static extern Result gk_device_get_glove_info(DeviceHandle device, Side side, ref GloveInfo info);
    [DllImport(Library, CallingConvention = Cdecl)]
    public static extern Result gk_device_get_latest_frame(DeviceHandle device, Side side, ref Frame frame);
    [DllImport(Library, CallingConvention = Cdecl)]
    public static extern Result gk_device_wait_frame(DeviceHandle device, Side side, ulong afterIndex,
                                                     long timeoutNs, ref Frame frame);
    // The garbage-free overloads (src/PoseBuffer.cs): the struct in native memory, nothing marshalled.
    [DllImport(Library, CallingConvention = Cdecl)]
    public static extern Result gk_device_get_latest_frame(DeviceHandle device, Side side, IntPtr frame);
    [DllImport(Library, CallingConvention = Cdecl)]
    public static extern Result gk_device_wait_frame(DeviceHandle device, Side side, ulong afterIndex,
                                                     long timeoutNs, IntPtr frame);
    [DllImport(Library, CallingConvention = Cdecl)]
    public static extern Result gk_device_set_frame_callback(DeviceHandle device, FrameCallback callback,
                                                             IntPtr payload);
    [DllImport(Library, CallingConvention = Cdecl)]
    public static extern Result gk_device_get_stats(DeviceHandle device, Side side, ref Stats stats);
    [DllImport(Library, CallingConvention = Cdecl)] public static extern IntPtr gk_link_state_string(LinkState state);
    [DllImport(Library, CallingConvention = Cdecl)]
    public static extern Result gk_device_get_link_state(DeviceHandle device, Side side, out LinkState state);
    [DllImport(Library, CallingConvention = Cdecl)]
    public static extern Result gk_device_set_link_callback(DeviceHandle device, LinkCallback callback,
                                                            IntPtr payload);
    [DllImport(Library, CallingConvention = Cdecl)]
    public static extern Result gk_device_record_start(DeviceHandle device, byte[] path);
    [DllImport(Library, CallingConvention = Cdecl)] public static extern Result gk_device_record_stop(DeviceHandle device);
    [DllImport(Library, CallingConvention = Cdecl)]
    public static extern Result gk_device_push_samples(DeviceHandle device, Side side, long deviceTimeUs,
                                                       [In] UnitSample[] units, uint unitCount);

    // joints
    [DllImport(Library, CallingConvention = Cdecl)] public static extern IntPtr gk_joint_name(Joint joint);
    [DllImport(Library, CallingConvention = Cdecl)] public static extern IntPtr gk_dof_name(uint dof);
    [DllImport(Library, CallingConvention = Cdecl)] public static extern int gk_joint_parent(Joint joint);
    [DllImport(Library, CallingConvention = Cdecl)]
    public static extern IntPtr gk_dof_name_in(AngleConvention convention, uint dof);
    [DllImport(Library, CallingConvention = Cdecl)]
    public static extern Result gk_typical_range(AngleConvention convention, uint dof, out float lowerRad,
                                                 out float upperRad);

    // poses
    [DllImport(Library, CallingConvention = Cdecl)]
    public static extern Result gk_device_set_body_measurements(DeviceHandle device, ref BodyMeasurements m);
    [DllImport(Library, CallingConvention = Cdecl)]
    public static extern Result gk_device_get_body_measurements(DeviceHandle device, ref BodyMeasurements m);
    [DllImport(Library, CallingConvention = Cdecl)]
    public static extern Result gk_device_set_limit_mode(DeviceHandle device, LimitMode mode);
    [DllImport(Library, CallingConvention = Cdecl)]
    public static extern Result gk_device_get_limit_mode(DeviceHandle device, out LimitMode mode);
    [DllImport(Library, CallingConvention = Cdecl)]
    public static extern Result gk_device_set_joint_limit(DeviceHandle device, AngleConvention convention,
                                                          uint dof, float lowerRad, float upperRad);
    [DllImport(Library, CallingConvention = Cdecl)]
    public static extern Result gk_device_get_joint_limit(DeviceHandle device, AngleConvention convention,
                                                          uint dof, out float lowerRad, out float upperRad);
    [DllImport(Library, CallingConvention = Cdecl)]
    public static extern Result gk_hand_geometry_from_measurements(ref BodyMeasurements measurements, ref HandGeometry geometry);
    [DllImport(Library, CallingConvention = Cdecl)]
    public static extern Result gk_device_set_hand_geometry(DeviceHandle device, Side side, ref HandGeometry geometry);
    [DllImport(Library, CallingConvention = Cdecl)]
    public static extern Result gk_device_get_hand_geometry(DeviceHandle device, Side side, ref HandGeometry geometry);
    [DllImport(Library, CallingConvention = Cdecl)]
    public static extern Result gk_device_get_latest_pose(DeviceHandle device, Side side, ref HandPose pose);
    [DllImport(Library, CallingConvention = Cdecl)]
    public static extern Result gk_device_get_pose_at(DeviceHandle device, Side side, long tNs,
                                                      ref HandPose pose, ref HandVelocity velocity);
    [DllImport(Library, CallingConvention = Cdecl)]
    public static extern Result gk_device_wait_pose(DeviceHandle device, Side side, ulong afterIndex,
                                                    long timeoutNs, ref HandPose pose);
    // The garbage-free overloads (src/PoseBuffer.cs): the structs in native memory, nothing marshalled.
    [DllImport(Library, CallingConvention = Cdecl)]
    public static extern Result gk_device_get_latest_pose(DeviceHandle device, Side side, IntPtr pose);
    [DllImport(Library, CallingConvention = Cdecl)]
    public static extern Result gk_device_get_pose_at(DeviceHandle device, Side side, long tNs, IntPtr pose,
                                                      IntPtr velocity);
    [DllImport(Library, CallingConvention = Cdecl)]
    public static extern Result gk_device_wait_pose(DeviceHandle device, Side side, ulong afterIndex,
                                                    long timeoutNs, IntPtr pose);
    [DllImport(Library, CallingConvention = Cdecl)]
    public static extern Result gk_device_set_pose_callback(DeviceHandle device, PoseCallback callback,
                                                            IntPtr payload);
    [DllImport(Library, CallingConvention = Cdecl)]
    public static extern Result gk_device_recenter(DeviceHandle device, long timeoutNs,
                                                   out float headingChangeRad);
    [DllImport(Library, CallingConvention = Cdecl)]
    public static extern Result gk_device_set_angle_convention(DeviceHandle device, AngleConvention convention);
    [DllImport(Library, CallingConvention = Cdecl)]
    public static extern Result gk_device_get_angle_convention(DeviceHandle device,
                                                               out AngleConvention convention);
    [DllImport(Library, CallingConvention = Cdecl)]
    public static extern Result gk_joint_angles_from_joints(Side side, AngleConvention convention,
                                                            [In] JointPose[] joints,
                                                            [Out] float[] jointAnglesRad,
                                                            out uint dofValid);

    // calibration
    [DllImport(Library, CallingConvention = Cdecl)]
    public static extern Result gk_calibration_start(DeviceHandle device, CalibrationKind kind, uint flags);
    [DllImport(Library, CallingConvention = Cdecl)]
    public static extern Result gk_calibration_get_status(DeviceHandle device, Side side,
                                                          ref CalibrationStatus status);
    [DllImport(Library, CallingConvention = Cdecl)]
    public static extern Result gk_calibration_finish(DeviceHandle device, ref CalibrationReport report);
    [DllImport(Library, CallingConvention = Cdecl)]
    public static extern Result gk_calibration_finish(DeviceHandle device, IntPtr report);
    [DllImport(Library, CallingConvention = Cdecl)] public static extern Result gk_calibration_cancel(DeviceHandle device);
    [DllImport(Library, CallingConvention = Cdecl)]
    public static extern Result gk_calibration_get_report(DeviceHandle device, ref CalibrationReport report);
    [DllImport(Library, CallingConvention = Cdecl)]
    public static extern Result gk_calibration_get_unit_detail(DeviceHandle device, Side side, Segment segment,
                                                               ref CalibrationUnitDetail detail);
    [DllImport(Library, CallingConvention = Cdecl)]
    public static extern Result gk_calibration_get_info(DeviceHandle device, Side side, ref CalibrationInfo info);
    [DllImport(Library, CallingConvention = Cdecl)]
    public static extern Result gk_calibration_save(DeviceHandle device, byte[] directory);
    [DllImport(Library, CallingConvention = Cdecl)]
    public static extern Result gk_calibration_load(DeviceHandle device, byte[] directory);
    [DllImport(Library, CallingConvention = Cdecl)]
    public static extern Result gk_calibration_reset(DeviceHandle device, byte[] directory);

    // simulator
    [DllImport(Library, CallingConvention = Cdecl)] public static extern Result gk_sim_open(out SimHandle sim, byte[] uri);
    [DllImport(Library, CallingConvention = Cdecl)] public static extern Result gk_sim_close(IntPtr sim);
    [DllImport(Library, CallingConvention = Cdecl)]
    public static extern Result gk_sim_hello(SimHandle sim, Side side, [Out] byte[] buffer, uint capacity,
                                             out uint length);
    [DllImport(Library, CallingConvention = Cdecl)]
    public static extern Result gk_sim_next_frame(SimHandle sim, Side side, [Out] byte[] buffer, uint capacity,
                                                  out uint length, ref SimTruth truth);
    [DllImport(Library, CallingConvention = Cdecl)]
    public static extern Result gk_sim_next_frame(SimHandle sim, Side side, [Out] byte[] buffer, uint capacity,
                                                  out uint length, IntPtr truth);

    // orientation filter
    [DllImport(Library, CallingConvention = Cdecl)]
    public static extern Result gk_orientation_filter_create(out FilterHandle filter, ref FilterOptions options);
    [DllImport(Library, CallingConvention = Cdecl)]
    public static extern Result gk_orientation_filter_destroy(IntPtr filter);
    [DllImport(Library, CallingConvention = Cdecl)]
    public static extern Result gk_orientation_filter_update(FilterHandle filter, [Out] double[] qWorldFromImu,
                                                             out uint flags, [In] double[] gyroRadS,
                                                             [In] double[] accelMS2, [In] double[] magUT,
                                                             double dtS);

    // gestures (docs/gestures.md)
    [DllImport(Library, CallingConvention = Cdecl)]
    public static extern Result gk_gesture_tracker_create(out GestureTrackerHandle tracker,
                                                          ref GestureParams parameters);
    [DllImport(Library, CallingConvention = Cdecl)]
    public static extern Result gk_gesture_tracker_create(out GestureTrackerHandle tracker, IntPtr parameters);
    [DllImport(Library, CallingConvention = Cdecl)]
    public static extern Result gk_gesture_tracker_destroy(IntPtr tracker);
    [DllImport(Library, CallingConvention = Cdecl)]
    public static extern Result gk_gesture_tracker_set_params(GestureTrackerHandle tracker,
                                                              ref GestureParams parameters);
    [DllImport(Library, CallingConvention = Cdecl)]
    public static extern Result gk_gesture_tracker_get_params(GestureTrackerHandle tracker,
                                                              ref GestureParams parameters);
    [DllImport(Library, CallingConvention = Cdecl)]
    public static extern Result gk_gesture_tracker_set_callback(GestureTrackerHandle tracker,
                                                                GestureCallback callback, IntPtr payload);
    [DllImport(Library, CallingConvention = Cdecl)]
    public static extern Result gk_gesture_tracker_update(GestureTrackerHandle tracker,
                                                          ref HandGestures gestures, ref HandPose pose);
    [DllImport(Library, CallingConvention = Cdecl)]
    public static extern Result gk_gesture_tracker_reset(GestureTrackerHandle tracker);

    // firmware (firmware.h)
    [DllImport(Library, CallingConvention = Cdecl)]
    public static extern Result gk_firmware_keygen(byte[] secretKeyPath, byte[] publicKeyPath);
    [DllImport(Library, CallingConvention = Cdecl)]
    public static extern Result gk_firmware_pack(byte[] outPath, byte[] binPath, uint firmwareVersion,
                                                 uint hardwareId, uint loadAddress, byte[] secretKeyPath);
    [DllImport(Library, CallingConvention = Cdecl)]
    public static extern Result gk_firmware_verify(ref FirmwareInfo info, byte[] imagePath, byte[] publicKeyPath);
    [DllImport(Library, CallingConvention = Cdecl)]
    public static extern Result gk_firmware_write_dfu(byte[] dfuPath, byte[] imagePath, byte[] publicKeyPath);
    [DllImport(Library, CallingConvention = Cdecl)]
    public static extern Result gk_firmware_update(ref FirmwareReport report, byte[] imagePath,
                                                   ref FirmwareUpdateOptions options);
    [DllImport(Library, CallingConvention = Cdecl)] public static extern IntPtr gk_firmware_failure_string(int failure);
  }
}
