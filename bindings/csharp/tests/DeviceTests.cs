// SPDX-License-Identifier: Apache-2.0
// The idiomatic API against the real libglovekit and its simulated gloves (sim://, realtime=0:
// frames as fast as the engine makes them, so each test takes well under a second or two).
using System;
using System.Collections.Generic;
using System.IO;
using System.Linq;
using System.Threading;
using GloveKit;
using NUnit.Framework;

namespace GloveKit.Tests.Api {
  /// <summary>Calls that need no gk_init(), and gk_init()'s own counting.</summary>
  [TestFixture]
  public class LibraryTests {
    [Test]
    public void VersionNamesAndClockWorkBeforeInitialisation() {
      Assert.IsFalse(Library.IsInitialized);
      Assert.AreEqual(Library.VersionText(Library.Version), Library.VersionString);
      Assert.AreEqual("upper_arm", Library.SegmentName(Segment.UpperArm));
      Assert.AreEqual("little_distal", Library.SegmentName(Segment.LittleDistal));
      Assert.AreEqual("palm", Library.JointName(Joint.Palm));
      Assert.AreEqual("elbow", Library.JointName(Joint.Elbow));
      Assert.IsNotEmpty(Library.DofName(0));
      Assert.AreEqual("", Library.DofName(Constants.DofCount));
      Assert.AreEqual(Joint.Elbow, Library.JointParent(Joint.Wrist));
      Assert.IsNull(Library.JointParent(Joint.Shoulder));
      Assert.AreEqual("GK_LINK_STATE_STREAMING", Library.LinkStateName(LinkState.Streaming));
      Assert.AreEqual("GK_ERROR_TIMEOUT", GloveKitException.ResultName(Result.ErrorTimeout));
      long t0 = Library.NowNs;
      Assert.GreaterOrEqual(Library.NowNs, t0);
    }

    [Test]
    public void OpeningBeforeInitialisationThrowsNotInitialized() {
      var e = Assert.Throws<GloveKitException>(() => Device.Open("sim://"));
      Assert.AreEqual(Result.ErrorNotInitialized, e.Result);
      StringAssert.StartsWith("GK_ERROR_NOT_INITIALIZED", e.Message);
    }

    [Test]
    public void ScopesNestAndDisposingOneTwiceUndoesOnlyItsOwnInit() {
      using (Library.Initialize()) {
        LibraryScope inner = Library.Initialize(LogLevel.Error);
        inner.Dispose();
        inner.Dispose();  // no second gk_shutdown()
        Assert.IsTrue(Library.IsInitialized);
      }
      Assert.IsFalse(Library.IsInitialized);
      var e = Assert.Throws<GloveKitException>(() => Library.Initialize((LogLevel)99));
      Assert.AreEqual(Result.ErrorInvalidArgument, e.Result);
    }

    [Test]
    public void LogMessagesReachTheHandler() {
      var messages = new List<string>();
      using (Library.Initialize()) {
        Library.SetLogHandler((level, text) => { lock (messages) messages.Add(level + " " + text); }, LogLevel.Trace);
        try {
          Assert.Throws<GloveKitException>(() => Device.Open("sim://?rate=abc"));
          using (Device d = Device.Open("sim://?realtime=0&side=right")) {
            d.Start();
            d.WaitFrame(Side.Right, 0, TimeSpan.FromSeconds(10));
          }
        } finally {
          Library.SetLogHandler(null);
        }
      }
      lock (messages) {
        Assert.IsNotEmpty(messages);
        Assert.IsTrue(messages.All(m => m.Length > 0));
      }
    }

    [Test]
    public void SetLogHandlerFromALogHandlerIsRefusedAndKeepsTheHandler() {
      // docs/threading.md: replacing the log callback waits for it; from inside it, refused.
      var refused = new List<Result>();
      int calls = 0;
      using (Library.Initialize()) {
        LogHandler inside = null;
        inside = (level, text) => {
          Interlocked.Increment(ref calls);
          try {
            Library.SetLogHandler(null);
          } catch (GloveKitException e) {
            lock (refused) refused.Add(e.Result);
          }
        };
        Library.SetLogHandler(inside, LogLevel.Debug);
        try {
          Assert.Throws<GloveKitException>(() => Device.Open("sim://?rate=abc"));  // logs, debug
          Assert.Throws<GloveKitException>(() => Device.Open("sim://?rate=abc"));  // still ours
        } finally {
          Library.SetLogHandler(null);
        }
      }
      Assert.GreaterOrEqual(calls, 2);
      lock (refused) {
        Assert.AreEqual(calls, refused.Count);
        Assert.IsTrue(refused.All(r => r == Result.ErrorBadState));
      }
    }
  }

  /// <summary>Every test opens its devices inside one gk_init(), with its own calibration
  /// directory (GLOVEKIT_CONFIG_DIR of the ctest run, or an explicit temporary one).</summary>
  public abstract class WithLibrary {
    private LibraryScope scope_;
    protected string TempDir;

    [SetUp]
    public void InitLibrary() {
      scope_ = Library.Initialize();
      TempDir = Path.Combine(Path.GetTempPath(), "gk-csharp-" + Guid.NewGuid().ToString("N"));
      Directory.CreateDirectory(TempDir);
    }

    [TearDown]
    public void ShutdownLibrary() {
      scope_.Dispose();
      Directory.Delete(TempDir, true);
    }

    protected static readonly TimeSpan Long = TimeSpan.FromSeconds(30);
  }

  [TestFixture]
  public class DeviceTests : WithLibrary {
    [Test]
    public void UriIsWhatWasOpenedAndAutoFallsBackToTheSimulator() {
      using (Device d = Device.Open("sim://?realtime=0&side=left")) {
        Assert.AreEqual("sim://?realtime=0&side=left", d.Uri);
        Assert.AreEqual(d.Uri, d.RequestedUri);
      }
      // A private socket nobody listens on: never the user's real service socket.
      string socket = Path.Combine(Path.GetTempPath(), "gk-cs-nobody-" + Guid.NewGuid().ToString("N") + ".sock");
      using (Device d = Device.Open("auto://?socket=" + socket + "&realtime=0&side=right")) {
        Assert.AreEqual("sim://?realtime=0&side=right", d.Uri);
        Assert.AreEqual("auto://?socket=" + socket + "&realtime=0&side=right", d.RequestedUri);
        CollectionAssert.AreEqual(new[] { Side.Right }, d.Sides);
      }
    }

    [Test]
    public void BadUrisAndArgumentsThrowWithTheLibrarysMessage() {
      var e = Assert.Throws<GloveKitException>(() => Device.Open("sim://?rate=abc"));
      Assert.AreEqual(Result.ErrorInvalidArgument, e.Result);
      StringAssert.Contains("rate", e.NativeMessage);
      StringAssert.Contains("GK_ERROR_INVALID_ARGUMENT", e.Message);
      e = Assert.Throws<GloveKitException>(() => Device.Open("nosuchscheme://x"));
      Assert.AreEqual(Result.ErrorInvalidArgument, e.Result);
      Assert.IsNotEmpty(e.NativeMessage);
      e = Assert.Throws<GloveKitException>(() => Device.Open("replay:///no/such/file.gkrec"));
      Assert.AreEqual(Result.ErrorNotFound, e.Result);
      Assert.Throws<ArgumentNullException>(() => Device.Open(null));

      using (Device d = Device.Open("sim://?realtime=0&side=right")) {
        e = Assert.Throws<GloveKitException>(() => d.GetGloveInfo(Side.Left));
        Assert.AreEqual(Result.ErrorNotFound, e.Result);
        e = Assert.Throws<GloveKitException>(() => d.GetStats((Side)7));
        Assert.AreEqual(Result.ErrorInvalidArgument, e.Result);
        Assert.Throws<ArgumentOutOfRangeException>(() => d.WaitFrame(Side.Right, 0, TimeSpan.FromSeconds(-1)));
        Frame f;
        Assert.IsFalse(d.TryGetLatestFrame(Side.Right, out f), "no frame before Start()");
        d.Start();
        e = Assert.Throws<GloveKitException>(() => d.Start());
        Assert.AreEqual(Result.ErrorBadState, e.Result);
        e = Assert.Throws<GloveKitException>(() => d.StopRecording());
        Assert.AreEqual(Result.ErrorBadState, e.Result);
        e = Assert.Throws<GloveKitException>(() => d.PushSamples(Side.Right, 0, new[] { UnitSample.Create() }));
        Assert.AreEqual(Result.ErrorBadState, e.Result, "push_samples is for feed:// only");
      }
    }

    [Test]
    [Timeout(60000)]
    public void StreamsFramesOfTheSimulatedGlove() {
      using (Device d = Device.Open("sim://?realtime=0&side=right")) {
        CollectionAssert.AreEqual(new[] { Side.Right }, d.Sides);
        Assert.IsFalse(d.HasSide(Side.Left));
        GloveInfo info = d.GetGloveInfo(Side.Right);
        Assert.AreEqual(Side.Right, info.Side);
        Assert.AreEqual("SIM-R-0001", info.Serial);
        Assert.AreEqual(18u, info.UnitCount);
        Assert.AreEqual(100f, info.RateHz);
        Assert.AreEqual(LinkState.Connected, d.GetLinkState(Side.Right));
        d.Start();
        Assert.AreEqual(LinkState.Streaming, d.GetLinkState(Side.Right));
        Frame a = d.WaitFrame(Side.Right, 0, Long);
        Frame b;
        Assert.IsTrue(d.TryWaitFrame(Side.Right, a.Index, Long, out b));
        Assert.Greater(b.Index, a.Index);
        Assert.Greater(b.DeviceTimeUs, a.DeviceTimeUs);
        Assert.AreEqual(Side.Right, b.Side);
        Assert.AreEqual(18u, b.UnitCount);
        Assert.AreEqual(Constants.UnitsPerSide, b.Units.Length);
        foreach (UnitSample u in b.Units) {
          double g = Math.Sqrt(u.AccelMS2.Sum(x => (double)x * x));
          Assert.That(g, Is.InRange(2.0, 30.0), "specific force of a hand in motion, m/s^2");
        }
        Frame latest;
        Assert.IsTrue(d.TryGetLatestFrame(Side.Right, out latest));
        Assert.GreaterOrEqual(latest.Index, b.Index);
        d.Stop();
        Assert.AreEqual(LinkState.Connected, d.GetLinkState(Side.Right));
        Stats s = d.GetStats(Side.Right);
        Assert.GreaterOrEqual(s.Frames, b.Index);
        Assert.AreEqual(0ul, s.CrcErrors);
        Assert.Greater(s.Bytes, 0ul);
        var e = Assert.Throws<GloveKitException>(() => d.WaitFrame(Side.Right, latest.Index + 1000000, TimeSpan.FromSeconds(5)));
        Assert.AreEqual(Result.ErrorDisconnected, e.Result, "stopped: no frame is coming");
      }
    }

    [Test]
    [Timeout(60000)]
    public void EventsDeliverFramesAndLinkStatesOnTheStreamThreads() {
      var indices = new List<ulong>();
      var states = new List<LinkState>();
      int testThread = Thread.CurrentThread.ManagedThreadId;
      int otherThreadFrames = 0, wrongSender = 0, wrongSide = 0;
      using (Device d = Device.Open("sim://?realtime=0&side=left&frames=300"))
      using (var ended = new ManualResetEventSlim()) {
        EventHandler<FrameEventArgs> onFrame = (sender, args) => {
          if (!ReferenceEquals(sender, d)) Interlocked.Increment(ref wrongSender);
          lock (indices) indices.Add(args.Frame.Index);
          if (Thread.CurrentThread.ManagedThreadId != testThread) Interlocked.Increment(ref otherThreadFrames);
        };
        d.FrameReceived += onFrame;
        d.LinkStateChanged += (sender, args) => {
          lock (states) states.Add(args.State);
          if (args.Side != Side.Left) Interlocked.Increment(ref wrongSide);
          if (args.State == LinkState.Ended) ended.Set();
        };
        d.Start();
        Assert.IsTrue(ended.Wait(Long), "the 300-frame stream did not end");
        d.Stop();
        d.FrameReceived -= onFrame;
        d.FrameReceived -= onFrame;  // removing a handler that is not there does nothing
      }
      lock (indices) {
        Assert.AreEqual(300, indices.Count);
        CollectionAssert.AreEqual(Enumerable.Range(1, 300).Select(i => (ulong)i).ToList(), indices);
      }
      Assert.AreEqual(300, otherThreadFrames);
      Assert.AreEqual(0, wrongSender);
      Assert.AreEqual(0, wrongSide);
      lock (states) {
        Assert.AreEqual(LinkState.Streaming, states.First());
        CollectionAssert.Contains(states, LinkState.Ended);
      }
    }

    [Test]
    [Timeout(60000)]
    public void AThrowingHandlerIsReportedAndTheStreamGoesOn() {
      int failures = 0, frames = 0, otherExceptions = 0;
      using (Device d = Device.Open("sim://?realtime=0&side=right&frames=50")) {
        d.FrameReceived += (s, a) => {
          Interlocked.Increment(ref frames);
          throw new InvalidOperationException("handler bug " + a.Frame.Index);
        };
        d.HandlerFailed += (s, a) => {
          if (a.ExceptionObject is InvalidOperationException) Interlocked.Increment(ref failures);
          else Interlocked.Increment(ref otherExceptions);
        };
        d.Start();
        Frame f = d.WaitFrame(Side.Right, 49, Long);
        Assert.AreEqual(50ul, f.Index);
        d.Stop();
      }
      Assert.AreEqual(50, frames);
      Assert.AreEqual(50, failures);
      Assert.AreEqual(0, otherExceptions);
    }

    [Test]
    [Timeout(60000)]
    public void WhatWaitsForAHandlerIsRefusedInsideOneAndTheStreamGoesOn() {
      // docs/threading.md: Stop, Dispose and (un)subscribing wait for the running handler; from
      // inside one they throw ErrorBadState (0.12.2 hung there) and the device keeps streaming.
      var refused = new List<string>();
      int frames = 0;
      using (Device d = Device.Open("sim://?realtime=0&side=right&frames=50")) {
        d.FrameReceived += (s, a) => {
          if (Interlocked.Increment(ref frames) != 3) return;
          var attempts = new Dictionary<string, Action> {
            { "Stop", () => d.Stop() },
            { "Dispose", () => d.Dispose() },
            { "subscribe", () => d.PoseReceived += (s2, a2) => {} },
            { "LinkStateChanged", () => d.LinkStateChanged += (s2, a2) => {} },
          };
          foreach (var attempt in attempts) {
            try {
              attempt.Value();
            } catch (GloveKitException e) {
              if (e.Result == Result.ErrorBadState) refused.Add(attempt.Key);
            }
          }
        };
        d.Start();
        Frame f = d.WaitFrame(Side.Right, 49, Long);
        Assert.AreEqual(50ul, f.Index);
        Assert.IsFalse(d.IsDisposed);
        d.Stop();
      }
      CollectionAssert.AreEquivalent(new[] { "Stop", "Dispose", "subscribe", "LinkStateChanged" },
                                     refused);
      Assert.AreEqual(50, frames);
    }

    [Test]
    public void DisposeTwiceIsHarmlessAndUseAfterDisposeThrows() {
      Device d = Device.Open("sim://?realtime=0");
      EventHandler<PoseEventArgs> onPose = (s, a) => {};
      d.PoseReceived += onPose;
      d.Start();
      d.Dispose();
      d.Dispose();
      Assert.IsTrue(d.IsDisposed);
      Assert.Throws<ObjectDisposedException>(() => d.Start());
      Assert.Throws<ObjectDisposedException>(() => d.GetStats(Side.Left));
      Assert.Throws<ObjectDisposedException>(() => { var unused = d.Sides; });
      Assert.Throws<ObjectDisposedException>(() => d.FrameReceived += (s, a) => {});
      d.PoseReceived -= onPose;  // after Dispose: nothing to uninstall, no throw
    }

    [Test]
    public void EnumerateListsTheSimulator() {
      DeviceInfo[] devices = Device.Enumerate();
      Assert.IsTrue(devices.Any(i => i.Uri == "sim://"), string.Join(", ", devices.Select(i => i.Uri)));
      Assert.IsTrue(devices.All(i => i.Name.Length > 0));
    }

    [Test]
    public void HandGeometryIsPerSideValidatedAndKept() {
      using (Device d = Device.Open("sim://?realtime=0&side=right")) {
        HandGeometry g = d.GetHandGeometry(Side.Right);
        HandGeometry defaults = HandGeometry.FromMeasurements(BodyMeasurements.Create());
        Assert.AreEqual(defaults.FingerPhalanxLengthM[3], g.FingerPhalanxLengthM[3], 1e-7f, "middle proximal");
        g.FingerPhalanxLengthM[2] = 0.026f;  // index distal
        d.SetHandGeometry(Side.Right, g);
        Assert.AreEqual(0.026f, d.GetHandGeometry(Side.Right).FingerPhalanxLengthM[2]);
        HandGeometry bad = g;
        bad.FingerMcpM = (float[])g.FingerMcpM.Clone();
        bad.FingerMcpM[2] = 0.05f;  // the index knuckle behind the wrist
        var e = Assert.Throws<GloveKitException>(() => d.SetHandGeometry(Side.Right, bad));
        Assert.AreEqual(Result.ErrorInvalidArgument, e.Result);
        StringAssert.Contains("fingers.index.mcp_m[2]", e.NativeMessage);
        Assert.AreEqual(g.FingerMcpM[2], d.GetHandGeometry(Side.Right).FingerMcpM[2], "the refused call changed nothing");
      }
    }

    [Test]
    public void BodyMeasurementsAreValidatedAndKept() {
      using (Device d = Device.Open("sim://?realtime=0&side=left")) {
        BodyMeasurements m = d.BodyMeasurements;
        Assert.AreEqual(0.185f, m.HandLengthM);
        Assert.AreEqual(0.360f, m.ShoulderWidthM);
        BodyMeasurements bad = m;
        bad.ForearmLengthM = -0.2f;
        var e = Assert.Throws<GloveKitException>(() => d.BodyMeasurements = bad);
        Assert.AreEqual(Result.ErrorInvalidArgument, e.Result);
        StringAssert.Contains("forearm", e.NativeMessage);
        Assert.AreEqual(0.265f, d.BodyMeasurements.ForearmLengthM, "the refused call changed nothing");
        m.HandLengthM = 0.20f;
        d.BodyMeasurements = m;
        Assert.AreEqual(0.20f, d.BodyMeasurements.HandLengthM);
      }
    }

    [Test]
    public void AngleConventionsNameTheAnglesAndAreKept() {
      Assert.AreEqual("shoulder_elevation", Library.DofName(0, AngleConvention.Forward));
      Assert.AreEqual("shoulder_flexion", Library.DofName(0, AngleConvention.Anatomical));
      Assert.AreEqual("forearm_pronation", Library.DofName(4, AngleConvention.Anatomical));
      Assert.AreEqual("", Library.DofName(Constants.DofCount, AngleConvention.Anatomical));
      Library.TypicalRange(3, AngleConvention.Anatomical, out float lo, out float hi);
      Assert.AreEqual(0.0f, lo);
      Assert.AreEqual(150.0 * Math.PI / 180.0, hi, 1e-6);
      var e = Assert.Throws<GloveKitException>(
          () => Library.TypicalRange(Constants.DofCount, AngleConvention.Forward, out lo, out hi));
      Assert.AreEqual(Result.ErrorInvalidArgument, e.Result);
      StringAssert.Contains("dof 27 is not 0..26", e.NativeMessage);
      using (Device d = Device.Open("sim://?realtime=0&side=right")) {
        Assert.AreEqual(AngleConvention.Forward, d.AngleConvention);
        d.AngleConvention = AngleConvention.Anatomical;
        Assert.AreEqual(AngleConvention.Anatomical, d.AngleConvention);
        e = Assert.Throws<GloveKitException>(() => d.AngleConvention = (AngleConvention)2);
        Assert.AreEqual(Result.ErrorInvalidArgument, e.Result);
        Assert.AreEqual(AngleConvention.Anatomical, d.AngleConvention, "the refused call changed nothing");
      }
    }

    [Test]
    [Timeout(60000)]
    public void ARecordingReplaysWithTheSameFrames() {
      string path = Path.Combine(TempDir, "take.gkrec");
      ulong recorded;
      using (Device d = Device.Open("sim://?realtime=0&side=right&frames=120")) {
        d.StartRecording(path);
        d.Start();
        Frame last = d.WaitFrame(Side.Right, 119, Long);
        d.Stop();
        d.StopRecording();
        recorded = last.Index;
      }
      Assert.Greater(new FileInfo(path).Length, 0);
      using (Device r = Device.Open("replay://" + path + "?realtime=0")) {
        CollectionAssert.AreEqual(new[] { Side.Right }, r.Sides);
        r.Start();
        Frame f = r.WaitFrame(Side.Right, recorded - 1, Long);
        Assert.AreEqual(recorded, f.Index);
      }
    }

    [Test]
    public void AFeedRunsPushedSamplesThroughTheEngine() {
      using (Device d = Device.Open("feed://?side=right")) {
        d.Start();
        var units = new UnitSample[Constants.UnitsPerSide];
        for (int i = 0; i < units.Length; ++i) {
          units[i] = UnitSample.Create();
          units[i].AccelMS2[2] = 9.81f;
          units[i].MagUT[1] = 20f;
          units[i].MagUT[2] = -40f;
        }
        var frames = new List<Frame>();
        d.FrameReceived += (s, a) => frames.Add(a.Frame);  // pushed frames call back on this thread
        for (int k = 0; k < 50; ++k) d.PushSamples(Side.Right, 10000L * k, units);
        Assert.AreEqual(50, frames.Count);
        Frame f = d.WaitFrame(Side.Right, 0, TimeSpan.Zero);
        Assert.AreEqual(50ul, f.Index);
        Assert.AreEqual(490000L, f.DeviceTimeUs);
        Assert.AreNotEqual(0u, f.Units[(int)Segment.Hand].Flags & (uint)UnitFlags.OrientationValid);
        var e = Assert.Throws<GloveKitException>(() => d.PushSamples(Side.Right, 0, units));
        Assert.AreEqual(Result.ErrorInvalidArgument, e.Result, "time must increase");
        e = Assert.Throws<GloveKitException>(() => d.PushSamples(Side.Left, 1000000, units));
        Assert.AreEqual(Result.ErrorNotFound, e.Result);
      }
    }
  }
}
