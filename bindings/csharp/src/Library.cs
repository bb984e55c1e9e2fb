// SPDX-License-Identifier: Apache-2.0
// The library's lifetime, version, clock, names and log messages.
using System;
using System.Threading;
using GloveKit.Interop;

namespace GloveKit {
  /// <summary>One gk_init() undone by Dispose() (calls nest, each scope counts once).</summary>
  public sealed class LibraryScope : IDisposable {
    private int disposed_;
    internal LibraryScope() {}
    /// <summary>gk_shutdown(), once; a second Dispose does nothing.</summary>
    public void Dispose() {
      if (Interlocked.Exchange(ref disposed_, 1) == 0) GloveKitException.Check(Native.gk_shutdown());
    }
  }

  /// <summary>A log message of the library (see <see cref="Library.SetLogHandler"/>).</summary>
  public delegate void LogHandler(LogLevel level, string message);

  /// <summary>Library-wide calls: initialisation, version, clock, names, logging.</summary>
  public static class Library {
    /// <summary>gk_init(): needed before devices are opened. Dispose the scope to undo it.</summary>
    public static LibraryScope Initialize(LogLevel logLevel = LogLevel.Warning) {
      var options = InitOptions.Create(logLevel);
      GloveKitException.Check(Native.gk_init(ref options));
      return new LibraryScope();
    }

    public static bool IsInitialized { get { return Native.gk_is_initialized() != 0; } }
    /// <summary>The loaded library's packed version (GK_MAKE_VERSION).</summary>
    public static uint Version { get { return Native.gk_version(); } }
    /// <summary>The loaded library's version, "MAJOR.MINOR.PATCH".</summary>
    public static string VersionString { get { return Utf8.Decode(Native.gk_version_string()); } }
    /// <summary>The version this binding was written for, packed like <see cref="Version"/>.</summary>
    public static uint BindingVersion {
      get { return MakeVersion(Constants.VersionMajor, Constants.VersionMinor, Constants.VersionPatch); }
    }
    /// <summary>Whether the loaded library can serve this binding: same major version, not older.</summary>
    public static bool IsCompatible { get { return (Version >> 22) == (BindingVersion >> 22) && Version >= BindingVersion; } }

    public static uint MakeVersion(int major, int minor, int patch) {
      return ((uint)major << 22) | ((uint)minor << 12) | (uint)patch;
    }
    /// <summary>A packed version as text, e.g. firmware versions of <see cref="GloveInfo"/>.</summary>
    public static string VersionText(uint packed) {
      return string.Format("{0}.{1}.{2}", packed >> 22, (packed >> 12) & 0x3FF, packed & 0xFFF);
    }

    /// <summary>The host's monotonic clock, ns: the time base of every TNs.</summary>
    public static long NowNs { get { return Native.gk_now_ns(); } }
    public static string SegmentName(Segment segment) { return Utf8.Decode(Native.gk_segment_name(segment)); }
    public static string JointName(Joint joint) { return Utf8.Decode(Native.gk_joint_name(joint)); }
    public static string DofName(int dof) { return Utf8.Decode(Native.gk_dof_name((uint)dof)); }
    /// <summary>The name of joint angle <paramref name="dof"/> in <paramref name="convention"/>
    /// (docs/joint-angles.md).</summary>
    public static string DofName(int dof, AngleConvention convention) {
      return Utf8.Decode(Native.gk_dof_name_in(convention, (uint)dof));
    }
    /// <summary>The typical adult active range of motion of <paramref name="dof"/>, radians.</summary>
    public static void TypicalRange(int dof, AngleConvention convention, out float lowerRad, out float upperRad) {
      GloveKitException.Check(Native.gk_typical_range(convention, (uint)dof, out lowerRad, out upperRad));
    }
    /// <summary>The parent joint towards the shoulder, or null for the shoulder (the root).</summary>
    public static Joint? JointParent(Joint joint) {
      int p = Native.gk_joint_parent(joint);
      return p < 0 ? (Joint?)null : (Joint)p;
    }
    public static string LinkStateName(LinkState state) { return Utf8.Decode(Native.gk_link_state_string(state)); }
    public static string LastErrorMessage { get { return Utf8.Decode(Native.gk_last_error_message()); } }

    // The one static delegate the library keeps a pointer to: never collected.
    private static readonly LogCallback LogTrampolineDelegate = LogTrampoline;
    private static volatile LogHandler logHandler_;
    private static readonly object LogLock = new object();

    /// <summary>Sends the library's log messages of <paramref name="minLevel"/> and above to
    /// <paramref name="handler"/> (null: back to standard error). The handler runs on library
    /// threads, one call at a time; exceptions it throws are dropped (they cannot cross into C).</summary>
    public static void SetLogHandler(LogHandler handler, LogLevel minLevel = LogLevel.Warning) {
      // From a log handler: the library refuses (it would wait for that handler), and LogLock may
      // be held by another thread's SetLogHandler that waits for it; checked before both.
      if (inLogHandler_) {
        throw new GloveKitException(Result.ErrorBadState,
                                    "Library.SetLogHandler: from a log handler, which it would wait "
                                        + "for; call it from another thread (docs/threading.md)");
      }
      lock (LogLock) {
        LogHandler previous = logHandler_;
        logHandler_ = handler;
        Result r = Native.gk_set_log_callback(handler == null ? null : LogTrampolineDelegate, minLevel,
                                              IntPtr.Zero);
        if (r != Result.Ok) logHandler_ = previous;  // the library kept the previous one
        GloveKitException.Check(r);
      }
    }

    [ThreadStatic] private static bool inLogHandler_;

    [AOT.MonoPInvokeCallback(typeof(LogCallback))]
    private static void LogTrampoline(LogLevel level, IntPtr message, IntPtr payload) {
      inLogHandler_ = true;
      try {
        LogHandler h = logHandler_;
        if (h != null) h(level, Utf8.Decode(message));
      } catch (Exception) {
        // Nothing may unwind into the library's thread.
      } finally {
        inLogHandler_ = false;
      }
    }
  }
}
