// SPDX-License-Identifier: Apache-2.0
// An open device (one or two gloves): streaming, frames, poses, link state, calibration and
// recording, with the C callbacks raised as .NET events.
//
// Callbacks: the library calls three static trampolines (marked MonoPInvokeCallback, so IL2CPP
// compiles native entry points for them; instance delegates would not survive IL2CPP) with a
// payload that is a weak GCHandle of the Device. The handle is freed only after gk_device_close()
// has returned, when no callback can be running or start (DeviceHandle.ReleaseHandle), so a
// trampoline never reads a freed handle. The events are raised on the library's stream threads.
using System;
using System.Collections.Generic;
using System.Runtime.InteropServices;
using System.Threading;
using System.Threading.Tasks;
using GloveKit.Interop;

namespace GloveKit {
  /// <summary>A sample frame, raised by <see cref="Device.FrameReceived"/>.</summary>
  public sealed class FrameEventArgs : EventArgs {
    public FrameEventArgs(Frame frame) { Frame = frame; }
    public Frame Frame { get; private set; }
  }

  /// <summary>A solved pose, raised by <see cref="Device.PoseReceived"/>.</summary>
  public sealed class PoseEventArgs : EventArgs {
    public PoseEventArgs(HandPose pose) { Pose = pose; }
    public HandPose Pose { get; private set; }
  }

  /// <summary>A glove's link changed state, raised by <see cref="Device.LinkStateChanged"/>.</summary>
  public sealed class LinkStateEventArgs : EventArgs {
    public LinkStateEventArgs(Side side, LinkState state, string message) {
      Side = side;
      State = state;
      Message = message;
    }
    public Side Side { get; private set; }
    public LinkState State { get; private set; }
    /// <summary>What happened, for humans (the OS reason of a hang-up, ...).</summary>
    public string Message { get; private set; }
  }

  /// <summary>An open device. Dispose it (twice is harmless) to stop its streams and free it; its
  /// events are raised on the library's stream threads: keep handlers short, and do not call
  /// Stop(), Dispose() or subscribe/unsubscribe events from inside one (the library waits for a
  /// running callback before it changes callbacks, so that would wait for itself).</summary>
  public sealed class Device : IDisposable {
    private readonly DeviceHandle handle_;
    private readonly object callbackLock_ = new object();
    private EventHandler<FrameEventArgs> frameReceived_;
    private EventHandler<PoseEventArgs> poseReceived_;
    private EventHandler<LinkStateEventArgs> linkStateChanged_;

    // Static delegates: the library keeps their function pointers; static fields are never
    // collected, and IL2CPP needs static methods.
    private static readonly FrameCallback FrameTrampolineDelegate = FrameTrampoline;
    private static readonly PoseCallback PoseTrampolineDelegate = PoseTrampoline;
    private static readonly LinkCallback LinkTrampolineDelegate = LinkTrampoline;

    private Device(DeviceHandle handle, string uri) {
      handle_ = handle;
      RequestedUri = uri;
      Uri = OpenedUri(handle);
      handle_.Payload = GCHandle.ToIntPtr(GCHandle.Alloc(this, GCHandleType.Weak));
    }

    /// <summary>gk_device_open(): opens a device by URI ("auto://", "sim://?realtime=0", "replay://PATH",
    /// "serial://...", "feed://") and reads each glove's hello. Needs <see cref="Library.Initialize"/>.</summary>
    /// <exception cref="ArgumentNullException">uri is null.</exception>
    /// <exception cref="GloveKitException">A malformed URI (ErrorInvalidArgument, the message
    /// names the parameter), a missing port or file, a glove that did not say hello...</exception>
    public static Device Open(string uri) {
      if (uri == null) throw new ArgumentNullException("uri");
      DeviceHandle h;
      Result r = Native.gk_device_open(out h, Utf8.Encode(uri));
      if (r != Result.Ok) {
        var e = GloveKitException.FromLast(r);
        if (h != null) h.SetHandleAsInvalid();
        throw e;
      }
      return new Device(h, uri);
    }

    /// <summary>gk_enumerate_devices(): the devices that can be opened now.</summary>
    public static DeviceInfo[] Enumerate() {
      uint count;
      GloveKitException.Check(Native.gk_enumerate_devices(null, 0, out count));
      while (true) {
        var infos = new DeviceInfo[count];
        for (int i = 0; i < infos.Length; ++i) infos[i] = DeviceInfo.Create();
        uint found;
        Result r = Native.gk_enumerate_devices(infos, count, out found);
        if (r == Result.ErrorBufferTooSmall) {  // a device appeared between the two calls
          count = found;
          continue;
        }
        GloveKitException.Check(r);
        if (found < count) Array.Resize(ref infos, (int)found);
        return infos;
      }
    }

    /// <summary>gk_device_get_uri(): the URI the device was opened with; for "auto://" the one it
    /// resolved to ("service://?socket=PATH" or "sim://...").</summary>
    public string Uri { get; private set; }
    /// <summary>The URI given to <see cref="Open"/> (e.g. "auto://").</summary>
    public string RequestedUri { get; private set; }

    private static string OpenedUri(DeviceHandle handle) {
      uint length;
      Result r = Native.gk_device_get_uri(handle, null, 0, out length);
      if (r != Result.Ok && r != Result.ErrorBufferTooSmall) GloveKitException.Check(r);
      var buffer = new byte[length + 1];
      GloveKitException.Check(Native.gk_device_get_uri(handle, buffer, (uint)buffer.Length, out length));
      return System.Text.Encoding.UTF8.GetString(buffer, 0, (int)length);
    }
    /// <summary>The P/Invoke handle, for calls of <see cref="Native"/> the API does not wrap.</summary>
    public DeviceHandle Handle { get { return H; } }
    public bool IsDisposed { get { return handle_.IsClosed; } }

    /// <summary>Stops streaming and frees the device; a second call does nothing. From a handler
    /// of this device's events it throws <see cref="GloveKitException"/>
    /// (<see cref="Result.ErrorBadState"/>) and the device stays open: closing waits for the
    /// running handler (docs/threading.md), so dispose it from another thread.</summary>
    public void Dispose() {
      if (InHandler()) {
        throw new GloveKitException(Result.ErrorBadState,
                                    "Device.Dispose: from a handler of this device's events, "
                                        + "which closing would wait for; dispose it from another thread");
      }
      handle_.Dispose();
    }

    // The devices whose handlers run on this thread, innermost first (a handler of one device may
    // push to a feed:// device, whose handlers then run inside it).
    [ThreadStatic] private static List<Device> handlersRunning_;

    private bool InHandler() {
      return handlersRunning_ != null && handlersRunning_.Contains(this);
    }

    private static void EnterHandler(Device d) {
      if (handlersRunning_ == null) handlersRunning_ = new List<Device>(2);
      handlersRunning_.Add(d);
    }

    private static void LeaveHandler() { handlersRunning_.RemoveAt(handlersRunning_.Count - 1); }

    private DeviceHandle H {
      get {
        if (handle_.IsClosed) throw new ObjectDisposedException("GloveKit.Device", "the device was disposed");
        return handle_;
      }
    }

    // --- streaming and frames ---

    public void Start() { GloveKitException.Check(Native.gk_device_start(H)); }
    public void Stop() { GloveKitException.Check(Native.gk_device_stop(H)); }
    public bool HasSide(Side side) { return Native.gk_device_has_side(H, side) != 0; }

    /// <summary>The sides this device has, left first.</summary>
    public Side[] Sides {
      get {
        var sides = new List<Side>(2);
        foreach (Side s in new[] { Side.Left, Side.Right }) {
          if (HasSide(s)) sides.Add(s);
        }
        return sides.ToArray();
      }
    }

    public GloveInfo GetGloveInfo(Side side) {
      var info = GloveInfo.Create();
      GloveKitException.Check(Native.gk_device_get_glove_info(H, side, ref info));
      return info;
    }

    /// <summary>True for GK_OK, false for ErrorTimeout (nothing yet, or the wait ended);
    /// GloveKitException for any other result.</summary>
    private static bool GotOrTimedOut(Result r) {
      if (r == Result.ErrorTimeout) return false;
      GloveKitException.Check(r);
      return true;
    }

    /// <summary>The end of every TryFill*Frame: when the library wrote a frame into the thread's
    /// buffer <paramref name="b"/> (<paramref name="got"/>), copies it into
    /// <paramref name="frame"/>, reusing its arrays (nothing allocated); unchanged otherwise.
    /// </summary>
    private static bool FillFrame(bool got, PoseBuffer b, ref Frame frame) {
      if (!got) return false;
      b.CopyFrame(b.Frame, ref frame);
      return true;
    }

    /// <summary>As <see cref="FillFrame"/>, for the TryFill*Pose calls.</summary>
    private static bool FillPose(bool got, PoseBuffer b, ref HandPose pose) {
      if (!got) return false;
      b.CopyPose(b.Pose, ref pose);
      return true;
    }

    /// <summary>The latest frame of a side; false if none has arrived yet. Allocates a new
    /// frame: per frame, use <see cref="TryFillLatestFrame"/>.</summary>
    public bool TryGetLatestFrame(Side side, out Frame frame) {
      frame = Frame.Create();
      return TryFillLatestFrame(side, ref frame);
    }

    /// <summary>As <see cref="TryGetLatestFrame"/>, into <paramref name="frame"/>: its arrays are
    /// reused (created on the first call when it is default), so a call allocates nothing. A
    /// copy of the struct shares its arrays. Unchanged when false.</summary>
    public bool TryFillLatestFrame(Side side, ref Frame frame) {
      PoseBuffer b = PoseBuffer.ForThisThread();
      return FillFrame(GotOrTimedOut(Native.gk_device_get_latest_frame(H, side, b.Frame)), b, ref frame);
    }

    /// <summary>Waits for a frame newer than <paramref name="afterIndex"/> (0: any); false on
    /// timeout. Throws GloveKitException(ErrorDisconnected) when no frame is coming (the stream
    /// ended, the device was stopped, or the link is down).</summary>
    public bool TryWaitFrame(Side side, ulong afterIndex, TimeSpan timeout, out Frame frame) {
      frame = Frame.Create();
      return TryFillNextFrame(side, afterIndex, timeout, ref frame);
    }

    /// <summary>As <see cref="TryWaitFrame"/>, into <paramref name="frame"/>, reusing its arrays
    /// as <see cref="TryFillLatestFrame"/> does: a call allocates nothing.</summary>
    public bool TryFillNextFrame(Side side, ulong afterIndex, TimeSpan timeout, ref Frame frame) {
      PoseBuffer b = PoseBuffer.ForThisThread();
      return FillFrame(GotOrTimedOut(Native.gk_device_wait_frame(H, side, afterIndex, ToNs(timeout), b.Frame)), b,
                       ref frame);
    }

    /// <summary>As <see cref="TryWaitFrame"/>, a timeout throwing GloveKitException(ErrorTimeout).</summary>
    public Frame WaitFrame(Side side, ulong afterIndex, TimeSpan timeout) {
      Frame frame;
      // The timeout's message is still the calling thread's last error: nothing ran since.
      if (!TryWaitFrame(side, afterIndex, timeout, out frame)) throw GloveKitException.FromLast(Result.ErrorTimeout);
      return frame;
    }

    public Stats GetStats(Side side) {
      var stats = Stats.Create();
      GloveKitException.Check(Native.gk_device_get_stats(H, side, ref stats));
      return stats;
    }

    public LinkState GetLinkState(Side side) {
      LinkState state;
      GloveKitException.Check(Native.gk_device_get_link_state(H, side, out state));
      return state;
    }

    /// <summary>Records the raw byte stream of every side into a .gkrec file (replaced).</summary>
    public void StartRecording(string path) {
      if (path == null) throw new ArgumentNullException("path");
      GloveKitException.Check(Native.gk_device_record_start(H, Utf8.Encode(path)));
    }
    public void StopRecording() { GloveKitException.Check(Native.gk_device_record_stop(H)); }

    /// <summary>gk_device_push_samples() for a started feed:// device: one frame of a side's
    /// calibrated samples, indexed by <see cref="Segment"/> (1..18 units).</summary>
    public void PushSamples(Side side, long deviceTimeUs, UnitSample[] units) {
      if (units == null) throw new ArgumentNullException("units");
      GloveKitException.Check(Native.gk_device_push_samples(H, side, deviceTimeUs, units, (uint)units.Length));
    }

    // --- poses ---

    /// <summary>The user's body measurements the model is scaled from.</summary>
    public BodyMeasurements BodyMeasurements {
      get {
        var m = BodyMeasurements.Create();
        GloveKitException.Check(Native.gk_device_get_body_measurements(H, ref m));
        return m;
      }
      set {
        value.StructSize = Sizes.Of<BodyMeasurements>();
        GloveKitException.Check(Native.gk_device_set_body_measurements(H, ref value));
      }
    }

    /// <summary>The convention of the poses' joint angles (HandPose joint angles, docs/joint-angles.md);
    /// Forward unless set.</summary>
    public AngleConvention AngleConvention {
      get {
        GloveKitException.Check(Native.gk_device_get_angle_convention(H, out AngleConvention c));
        return c;
      }
      set { GloveKitException.Check(Native.gk_device_set_angle_convention(H, value)); }
    }

    /// <summary>Every length of <paramref name="side"/>'s hand in use
    /// (gk_device_get_hand_geometry).</summary>
    public HandGeometry GetHandGeometry(Side side) {
      var g = HandGeometry.Create();
      GloveKitException.Check(Native.gk_device_get_hand_geometry(H, side, ref g));
      return g;
    }

    /// <summary>Sets every length of <paramref name="side"/>'s hand; setting BodyMeasurements
    /// afterwards replaces it by HandGeometry.FromMeasurements (gk_device_set_hand_geometry).
    /// </summary>
    public void SetHandGeometry(Side side, HandGeometry geometry) {
      geometry.StructSize = Sizes.Of<HandGeometry>();
      GloveKitException.Check(Native.gk_device_set_hand_geometry(H, side, ref geometry));
    }

    /// <summary>The latest solved pose; false if none was solved since the pose calibration.
    /// Throws ErrorBadState before a pose calibration. Allocates a new pose: per frame, use
    /// <see cref="TryFillLatestPose"/>.</summary>
    public bool TryGetLatestPose(Side side, out HandPose pose) {
      pose = HandPose.Create();
      return TryFillLatestPose(side, ref pose);
    }

    /// <summary>As <see cref="TryGetLatestPose"/>, into <paramref name="pose"/>: its arrays are
    /// reused (created on the first call when it is default), so a call allocates nothing. Keep
    /// one HandPose per use; a copy of the struct shares its arrays, which the next call
    /// overwrites. Unchanged when false.</summary>
    public bool TryFillLatestPose(Side side, ref HandPose pose) {
      PoseBuffer b = PoseBuffer.ForThisThread();
      return FillPose(GotOrTimedOut(Native.gk_device_get_latest_pose(H, side, b.Pose)), b, ref pose);
    }

    /// <summary>The pose at <paramref name="tNs"/> on the Library.NowNs clock, e.g. a frame's
    /// display time (gk_device_get_pose_at, docs/pose.md): a solved frame's own, interpolated
    /// between frames (<see cref="PoseFlags.Interpolated"/>) or predicted up to
    /// Constants.PosePredictionLimitNs past the newest (<see cref="PoseFlags.Predicted"/>), with
    /// every joint's velocity. False when no pose is known for that time: too far ahead (the
    /// stream is late or stopped), before the history kept, or no frame solved yet. Throws
    /// ErrorBadState before a pose calibration. Allocates a new pose and velocity (about 7 KB):
    /// every frame, use <see cref="TryFillPoseAt(Side, long, ref HandPose, ref HandVelocity)"/>.
    /// </summary>
    public bool TryGetPoseAt(Side side, long tNs, out HandPose pose, out HandVelocity velocity) {
      pose = HandPose.Create();
      velocity = HandVelocity.Create();
      return TryFillPoseAt(side, tNs, ref pose, ref velocity);
    }

    /// <summary>As <see cref="TryGetPoseAt"/>, into <paramref name="pose"/> and
    /// <paramref name="velocity"/>: their arrays are reused (created on the first call when they
    /// are default), so a call allocates nothing; for a per-frame caller. Keep one pair per use
    /// (a copy of the struct shares its arrays, which the next call overwrites). Both unchanged
    /// when false.</summary>
    public bool TryFillPoseAt(Side side, long tNs, ref HandPose pose, ref HandVelocity velocity) {
      PoseBuffer b = PoseBuffer.ForThisThread();
      if (!FillPose(PoseAtResult(side, Native.gk_device_get_pose_at(H, side, tNs, b.Pose, b.Velocity)), b, ref pose))
        return false;
      b.CopyVelocity(b.Velocity, ref velocity);
      return true;
    }

    /// <summary>As <see cref="TryFillPoseAt(Side, long, ref HandPose, ref HandVelocity)"/>
    /// without the velocities (the library skips them).</summary>
    public bool TryFillPoseAt(Side side, long tNs, ref HandPose pose) {
      PoseBuffer b = PoseBuffer.ForThisThread();
      return FillPose(PoseAtResult(side, Native.gk_device_get_pose_at(H, side, tNs, b.Pose, IntPtr.Zero)), b, ref pose);
    }

    private bool PoseAtResult(Side side, Result r) {
      if (r == Result.ErrorTimeout || r == Result.ErrorNotFound) {
        // NOT_FOUND is also a missing side: that is the caller's error, not a time without a pose.
        if (r == Result.ErrorNotFound && !HasSide(side)) GloveKitException.Check(r);
        return false;
      }
      GloveKitException.Check(r);
      return true;
    }

    /// <summary>Waits for a pose newer than <paramref name="afterIndex"/>; false on timeout.</summary>
    public bool TryWaitPose(Side side, ulong afterIndex, TimeSpan timeout, out HandPose pose) {
      pose = HandPose.Create();
      return TryFillNextPose(side, afterIndex, timeout, ref pose);
    }

    /// <summary>As <see cref="TryWaitPose"/>, into <paramref name="pose"/>, reusing its arrays as
    /// <see cref="TryFillLatestPose"/> does: a call allocates nothing. Unchanged when false.</summary>
    public bool TryFillNextPose(Side side, ulong afterIndex, TimeSpan timeout, ref HandPose pose) {
      PoseBuffer b = PoseBuffer.ForThisThread();
      return FillPose(GotOrTimedOut(Native.gk_device_wait_pose(H, side, afterIndex, ToNs(timeout), b.Pose)), b,
                      ref pose);
    }

    /// <summary>As <see cref="TryWaitPose"/>, a timeout throwing GloveKitException(ErrorTimeout).</summary>
    public HandPose WaitPose(Side side, ulong afterIndex, TimeSpan timeout) {
      HandPose pose;
      // As WaitFrame: the timeout's message is the calling thread's last error.
      if (!TryWaitPose(side, afterIndex, timeout, out pose)) throw GloveKitException.FromLast(Result.ErrorTimeout);
      return pose;
    }

    /// <summary>gk_device_recenter(): re-centre from one still pose (docs/calibration.md
    /// "Re-centre"). The user faces the new forward direction, arms hanging, palms facing the
    /// thighs, and keeps still for about 1 s from the call, which blocks for that second (at most
    /// <paramref name="timeout"/>, default 3 s). Returns how far the direction the user faces
    /// turned, clockwise seen from above, in radians.</summary>
    /// <exception cref="GloveKitException">ErrorBadState without a pose calibration or before
    /// Start(); ErrorCalibrationFailed (the message names the unit that moved), nothing changed;
    /// ErrorTimeout.</exception>
    public float Recenter(TimeSpan? timeout = null) {
      float headingChangeRad;
      GloveKitException.Check(Native.gk_device_recenter(H, ToNs(timeout ?? TimeSpan.FromSeconds(3)),
                                                        out headingChangeRad));
      return headingChangeRad;
    }

    // --- calibration ---

    /// <summary>Starts a calibration run on every glove (before Start(): it begins with the first frame).</summary>
    public void StartCalibration(CalibrationKind kind, CalibrationFlags flags = 0) {
      GloveKitException.Check(Native.gk_calibration_start(H, kind, (uint)flags));
    }

    public CalibrationStatus GetCalibrationStatus(Side side) {
      var status = CalibrationStatus.Create();
      GloveKitException.Check(Native.gk_calibration_get_status(H, side, ref status));
      return status;
    }

    /// <summary>Solves the running run and applies it.</summary>
    /// <exception cref="CalibrationFailedException">Refused; its Report says why; nothing changed
    /// and the run starts over.</exception>
    public CalibrationReport FinishCalibration() {
      var report = CalibrationReport.Create();
      Result r = Native.gk_calibration_finish(H, ref report);
      if (r == Result.ErrorCalibrationFailed) throw new CalibrationFailedException(Library.LastErrorMessage, report);
      GloveKitException.Check(r);
      return report;
    }

    public void CancelCalibration() { GloveKitException.Check(Native.gk_calibration_cancel(H)); }

    /// <summary>The report of the last finished attempt; false if none finished since the open.</summary>
    public bool TryGetCalibrationReport(out CalibrationReport report) {
      report = CalibrationReport.Create();
      Result r = Native.gk_calibration_get_report(H, ref report);
      if (r == Result.ErrorNotFound) return false;
      GloveKitException.Check(r);
      return true;
    }

    public CalibrationUnitDetail GetCalibrationUnitDetail(Side side, Segment segment) {
      var detail = CalibrationUnitDetail.Create();
      GloveKitException.Check(Native.gk_calibration_get_unit_detail(H, side, segment, ref detail));
      return detail;
    }

    public CalibrationInfo GetCalibrationInfo(Side side) {
      var info = CalibrationInfo.Create();
      GloveKitException.Check(Native.gk_calibration_get_info(H, side, ref info));
      return info;
    }

    /// <summary>Stores the active calibration (directory null: the default, GLOVEKIT_CONFIG_DIR...).</summary>
    public void SaveCalibration(string directory = null) {
      GloveKitException.Check(Native.gk_calibration_save(H, Utf8.Encode(directory)));
    }

    /// <summary>Loads the stored calibration of every glove; false when some glove has none.</summary>
    public bool LoadCalibration(string directory = null) {
      Result r = Native.gk_calibration_load(H, Utf8.Encode(directory));
      if (r == Result.ErrorNotFound) return false;
      GloveKitException.Check(r);
      return true;
    }

    /// <summary>Back to factory calibration; stored copies become .bak.</summary>
    public void ResetCalibration(string directory = null) {
      GloveKitException.Check(Native.gk_calibration_reset(H, Utf8.Encode(directory)));
    }

    /// <summary>A whole calibration run: starts <paramref name="kind"/>, reports every present
    /// side's status to <paramref name="progress"/> about every 10 ms while the user follows the
    /// instructions, and finishes once every side is done. A device that is not streaming yet is
    /// started right after the run (so the run sees the first frame).</summary>
    /// <exception cref="CalibrationFailedException">The result was refused.</exception>
    /// <exception cref="GloveKitException">ErrorTimeout when the sides were not done within
    /// <paramref name="timeout"/> (the run is cancelled); anything gk_calibration_start() refuses.</exception>
    /// <exception cref="OperationCanceledException">Cancelled through the token (the run is cancelled).</exception>
    public CalibrationReport Calibrate(CalibrationKind kind, TimeSpan timeout,
                                       IProgress<CalibrationStatus> progress = null,
                                       CancellationToken cancellation = default(CancellationToken)) {
      Side[] sides = Sides;
      StartCalibration(kind);
      // A run started before the streams begins with their first frame; start them if needed.
      if (sides.Length > 0 && GetLinkState(sides[0]) == LinkState.Connected) {
        try {
          Start();
        } catch (Exception) {
          Native.gk_calibration_cancel(H);
          throw;
        }
      }
      DateTime until = DateTime.UtcNow + timeout;
      try {
        while (true) {
          bool all = true;
          foreach (Side s in sides) {
            CalibrationStatus st = GetCalibrationStatus(s);
            if (progress != null) progress.Report(st);
            all = all && st.Done == 1;
          }
          if (all) break;
          cancellation.ThrowIfCancellationRequested();
          if (DateTime.UtcNow > until) {
            throw new GloveKitException(Result.ErrorTimeout,
                                        string.Format("calibration {0} not done within {1} s", kind,
                                                      timeout.TotalSeconds));
          }
          Thread.Sleep(10);
        }
      } catch (Exception) {
        if (!handle_.IsClosed) Native.gk_calibration_cancel(handle_);  // disposed: nothing to cancel
        throw;
      }
      return FinishCalibration();
    }

    /// <summary><see cref="Calibrate"/> on a worker thread.</summary>
    public Task<CalibrationReport> CalibrateAsync(CalibrationKind kind, TimeSpan timeout,
                                                  IProgress<CalibrationStatus> progress = null,
                                                  CancellationToken cancellation = default(CancellationToken)) {
      return Task.Run(() => Calibrate(kind, timeout, progress, cancellation));
    }

    // --- events ---

    /// <summary>Every sample frame of both sides, on the side's stream thread.</summary>
    public event EventHandler<FrameEventArgs> FrameReceived {
      add { Subscribe(ref frameReceived_, value, () => Native.gk_device_set_frame_callback(H, FrameTrampolineDelegate, handle_.Payload)); }
      remove { Unsubscribe(ref frameReceived_, value, () => Native.gk_device_set_frame_callback(H, null, IntPtr.Zero)); }
    }

    /// <summary>Every solved pose (after a pose calibration), on the side's stream thread.</summary>
    public event EventHandler<PoseEventArgs> PoseReceived {
      add { Subscribe(ref poseReceived_, value, () => Native.gk_device_set_pose_callback(H, PoseTrampolineDelegate, handle_.Payload)); }
      remove { Unsubscribe(ref poseReceived_, value, () => Native.gk_device_set_pose_callback(H, null, IntPtr.Zero)); }
    }

    /// <summary>Every change of a glove's link state (streaming, disconnected, ended...).</summary>
    public event EventHandler<LinkStateEventArgs> LinkStateChanged {
      add { Subscribe(ref linkStateChanged_, value, () => Native.gk_device_set_link_callback(H, LinkTrampolineDelegate, handle_.Payload)); }
      remove { Unsubscribe(ref linkStateChanged_, value, () => Native.gk_device_set_link_callback(H, null, IntPtr.Zero)); }
    }

    /// <summary>An event handler threw: the exception cannot cross into the library's thread, so
    /// it is reported here (on the same thread) and the stream goes on.</summary>
    public event EventHandler<UnhandledExceptionEventArgs> HandlerFailed;

    // The native callback is installed with the first handler and removed with the last, so
    // frames are only marshalled for someone.
    private void Subscribe<T>(ref EventHandler<T> field, EventHandler<T> value, Func<Result> install)
        where T : EventArgs {
      lock (callbackLock_) {
        bool first = field == null;
        field += value;
        if (first && field != null) {
          Result r = install();
          if (r != Result.Ok) {
            field -= value;
            throw GloveKitException.FromLast(r);
          }
        }
      }
    }

    private void Unsubscribe<T>(ref EventHandler<T> field, EventHandler<T> value, Func<Result> remove)
        where T : EventArgs {
      lock (callbackLock_) {
        if (field == null) return;
        field -= value;
        if (field == null && !handle_.IsClosed) GloveKitException.Check(remove());
      }
    }

    private static Device FromPayload(IntPtr payload) {
      if (payload == IntPtr.Zero) return null;
      return GCHandle.FromIntPtr(payload).Target as Device;
    }

    private void ReportHandlerFailure(Exception e) {
      try {
        var h = HandlerFailed;
        if (h != null) h(this, new UnhandledExceptionEventArgs(e, false));
      } catch (Exception) {
        // Nothing may unwind into the library's thread.
      }
    }

    [AOT.MonoPInvokeCallback(typeof(FrameCallback))]
    private static void FrameTrampoline(IntPtr device, IntPtr frame, IntPtr payload) {
      Device d = FromPayload(payload);
      if (d == null) return;
      var h = d.frameReceived_;
      if (h == null) return;
      EnterHandler(d);  // HandlerFailed's handlers too run inside the library's callback
      try {
        // A new Frame per event (a handler may keep it), decoded without the marshaller's copies.
        var f = Frame.Create();
        PoseBuffer.ForThisThread().CopyFrame(frame, ref f);
        h(d, new FrameEventArgs(f));
      } catch (Exception e) {
        d.ReportHandlerFailure(e);
      } finally {
        LeaveHandler();
      }
    }

    [AOT.MonoPInvokeCallback(typeof(PoseCallback))]
    private static void PoseTrampoline(IntPtr device, IntPtr pose, IntPtr payload) {
      Device d = FromPayload(payload);
      if (d == null) return;
      var h = d.poseReceived_;
      if (h == null) return;
      EnterHandler(d);
      try {
        var p = HandPose.Create();
        PoseBuffer.ForThisThread().CopyPose(pose, ref p);
        h(d, new PoseEventArgs(p));
      } catch (Exception e) {
        d.ReportHandlerFailure(e);
      } finally {
        LeaveHandler();
      }
    }

    [AOT.MonoPInvokeCallback(typeof(LinkCallback))]
    private static void LinkTrampoline(IntPtr device, Side side, LinkState state, IntPtr message, IntPtr payload) {
      Device d = FromPayload(payload);
      if (d == null) return;
      var h = d.linkStateChanged_;
      if (h == null) return;
      EnterHandler(d);
      try {
        h(d, new LinkStateEventArgs(side, state, Utf8.Decode(message)));
      } catch (Exception e) {
        d.ReportHandlerFailure(e);
      } finally {
        LeaveHandler();
      }
    }

    internal static long ToNs(TimeSpan t) {
      if (t < TimeSpan.Zero) throw new ArgumentOutOfRangeException("timeout", "a timeout cannot be negative");
      return t.Ticks * 100;
    }
  }
}
