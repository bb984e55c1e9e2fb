// SPDX-License-Identifier: Apache-2.0
// Calibration flows through the C# API on the simulated gloves (docs/calibration.md): a pose
// calibration with progress, then poses by event, wait and latest; a refused run; a timeout and a
// cancellation; storage; a mode that refuses sensor calibration.
using System;
using System.Collections.Generic;
using System.IO;
using System.Linq;
using System.Threading;
using GloveKit;
using NUnit.Framework;

namespace GloveKit.Tests.Api {
  /// <summary>Collects progress reports on the calling thread (Progress&lt;T&gt; would post them
  /// to a synchronisation context the test runner does not have).</summary>
  sealed class ProgressLog : IProgress<CalibrationStatus> {
    public readonly List<CalibrationStatus> Reports = new List<CalibrationStatus>();
    public void Report(CalibrationStatus value) { Reports.Add(value); }
  }

  [TestFixture]
  public class CalibrationTests : WithLibrary {
    // The default sensor errors, as a new glove has them; the default motion holds the N-pose and
    // the forward pose early in its script. Needs the stillness detection of issue 19 item 1.
    private const string PoseUri = "sim://?realtime=0&seed=2";

    [Test]
    [Timeout(120000)]
    public void APoseCalibrationWithProgressThenPosesByEventWaitAndLatest() {
      using (Device d = Device.Open(PoseUri)) {
        Assert.Throws<GloveKitException>(() => { HandPose p; d.TryGetLatestPose(Side.Right, out p); },
                                         "no pose before the pose calibration");
        int poses = 0, badNorm = 0;
        d.PoseReceived += (s, a) => {
          Interlocked.Increment(ref poses);
          foreach (JointPose j in a.Pose.Joints) {
            double n = Math.Sqrt(j.Orientation.Sum(x => (double)x * x));
            if (Math.Abs(n - 1.0) > 1e-3) Interlocked.Increment(ref badNorm);
          }
        };
        var log = new ProgressLog();
        CalibrationReport report = d.Calibrate(CalibrationKind.Pose, TimeSpan.FromSeconds(90), log);
        Assert.AreEqual(1u, report.Ok, report.Message);
        Assert.AreEqual(CalibrationKind.Pose, report.Kind);
        Assert.AreEqual("", report.Message);
        foreach (Side side in new[] { Side.Left, Side.Right }) {
          Assert.AreEqual(1u, report.SidePresent[(int)side]);
          foreach (Segment seg in Enum.GetValues(typeof(Segment))) {
            CalibrationUnitResult u = report.Unit(side, seg);
            Assert.AreEqual(1u, u.Accepted, side + " " + seg + ": " + u.Reason);
            Assert.Less(u.Residual, 0.05f);
          }
        }
        // Progress: reported for both sides, from not done to done, steps N-pose then forward pose.
        Assert.IsTrue(log.Reports.All(r => r.Kind == CalibrationKind.Pose));
        Assert.IsTrue(log.Reports.Any(r => r.Side == Side.Left) && log.Reports.Any(r => r.Side == Side.Right));
        Assert.IsTrue(log.Reports.Any(r => r.Done == 0), "the first reports are before the holds");
        foreach (Side side in new[] { Side.Left, Side.Right }) {
          CalibrationStatus lastOfSide = log.Reports.Last(r => r.Side == side);
          Assert.AreEqual(1u, lastOfSide.Done);
          Assert.AreEqual(2u, lastOfSide.Step);
          Assert.AreEqual(1f, lastOfSide.Progress);
          Assert.AreEqual(Constants.UnitsPerSide, lastOfSide.Units.Length);
          // Why it waited, in words (gk_calibration_status::reason): names the side.
          Assert.IsTrue(log.Reports.Any(r => r.Side == side && r.Done == 0 &&
                                             r.Reason.StartsWith(side == Side.Left ? "left" : "right")),
                        "a reason while waiting");
        }
        Assert.AreEqual(CalibrationKind.None, d.GetCalibrationStatus(Side.Left).Kind, "the run ended");
        CalibrationReport again;
        Assert.IsTrue(d.TryGetCalibrationReport(out again));
        Assert.AreEqual(1u, again.Ok);

        HandPose first = d.WaitPose(Side.Right, 0, Long);
        HandPose next;
        Assert.IsTrue(d.TryWaitPose(Side.Right, first.Index, Long, out next));
        Assert.Greater(next.Index, first.Index);
        Assert.AreEqual(Side.Right, next.Side);
        Assert.AreEqual(PoseFlags.AllValid, next.PoseFlags & PoseFlags.AllValid);
        Assert.AreEqual((1u << Constants.UnitsPerSide) - 1u, next.MeasuredUnits);
        Assert.IsTrue(next.Joints.All(j => j.Valid == 1 && j.RadiusM > 0f));
        // The hand is below and in front of the shoulders' midpoint, on its own side (+X right).
        float[] wrist = next.Joints[(int)Joint.Wrist].PositionM;
        Assert.Greater(wrist[0], 0f, "right wrist at +X");
        HandPose latest;
        Assert.IsTrue(d.TryGetLatestPose(Side.Left, out latest) || d.TryWaitPose(Side.Left, 0, Long, out latest));
        Assert.Less(latest.Joints[(int)Joint.Wrist].PositionM[0], 0f, "left wrist at -X");
        SpinWait.SpinUntil(() => Volatile.Read(ref poses) >= 100, Long);
        d.Stop();
        Assert.GreaterOrEqual(poses, 100);
        Assert.AreEqual(0, badNorm);

        CalibrationInfo info = d.GetCalibrationInfo(Side.Right);
        Assert.AreEqual(1u, info.HasPose);
        Assert.AreEqual(CalibrationSource.Session, info.PoseSource);
        Assert.AreEqual(1u, info.Unsaved);
        d.SaveCalibration(TempDir);
        info = d.GetCalibrationInfo(Side.Right);
        Assert.AreEqual(0u, info.Unsaved);
        StringAssert.StartsWith(TempDir, info.Path);
        Assert.IsTrue(File.Exists(info.Path), info.Path);
      }
      // A new session loads what was saved.
      using (Device d = Device.Open(PoseUri)) {
        Assert.IsTrue(d.LoadCalibration(TempDir));
        CalibrationInfo info = d.GetCalibrationInfo(Side.Left);
        Assert.AreEqual(1u, info.HasPose);
        Assert.AreEqual(CalibrationSource.HostFile, info.PoseSource);
        d.ResetCalibration(TempDir);
        Assert.AreEqual(0u, d.GetCalibrationInfo(Side.Left).HasPose);
        Assert.IsFalse(d.LoadCalibration(TempDir), "after the reset nothing is stored");
      }
    }

    [Test]
    [Timeout(120000)]
    public void ARefusedRunThrowsWithTheReportAndStartsOver() {
      // The fist motion never holds the N-pose and the forward pose, and this wearer ignores the
      // cues (wearer=0); its flash is empty (factory=0): nothing calibrated.
      using (Device d = Device.Open("sim://?realtime=0&motion=fist&side=right&wearer=0&factory=0")) {
        CalibrationReport none;
        Assert.IsFalse(d.TryGetCalibrationReport(out none), "no attempt yet");
        d.StartCalibration(CalibrationKind.Pose);
        d.Start();
        d.WaitFrame(Side.Right, 1000, Long);
        var e = Assert.Throws<CalibrationFailedException>(() => d.FinishCalibration());
        Assert.AreEqual(Result.ErrorCalibrationFailed, e.Result);
        StringAssert.Contains("right", e.NativeMessage);
        Assert.AreEqual(0u, e.Report.Ok);
        Assert.IsNotEmpty(e.Report.Message);
        Assert.AreEqual(0u, e.Report.SidePresent[(int)Side.Left]);
        Assert.AreEqual(CalibrationKind.Pose, d.GetCalibrationStatus(Side.Right).Kind, "the run starts over");
        d.CancelCalibration();
        Assert.AreEqual(CalibrationKind.None, d.GetCalibrationStatus(Side.Right).Kind);
        var bad = Assert.Throws<GloveKitException>(() => d.CancelCalibration());
        Assert.AreEqual(Result.ErrorBadState, bad.Result);
        CalibrationReport last;
        Assert.IsTrue(d.TryGetCalibrationReport(out last));
        Assert.AreEqual(0u, last.Ok);
      }
    }

    [Test]
    [Timeout(60000)]
    public void ATimedOutOrCancelledCalibrateCancelsItsRun() {
      using (Device d = Device.Open("sim://?motion=fist&side=right&wearer=0")) {  // real time: 100 frames/s
        var e = Assert.Throws<GloveKitException>(() => d.Calibrate(CalibrationKind.Pose, TimeSpan.FromMilliseconds(200)));
        Assert.AreEqual(Result.ErrorTimeout, e.Result);
        Assert.AreEqual(CalibrationKind.None, d.GetCalibrationStatus(Side.Right).Kind);
        using (var cts = new CancellationTokenSource(TimeSpan.FromMilliseconds(100))) {
          var task = d.CalibrateAsync(CalibrationKind.Pose, Long, null, cts.Token);
          var ae = Assert.Throws<AggregateException>(() => task.Wait());
          Assert.IsInstanceOf<OperationCanceledException>(ae.InnerException);
        }
        Assert.AreEqual(CalibrationKind.None, d.GetCalibrationStatus(Side.Right).Kind);
        Assert.AreEqual(LinkState.Streaming, d.GetLinkState(Side.Right), "Calibrate started the stream");
      }
    }

    [Test]
    public void BadCalibrationCallsAreRefused() {
      using (Device d = Device.Open("sim://?realtime=0&side=right&factory=0")) {  // an empty flash
        var e = Assert.Throws<GloveKitException>(() => d.StartCalibration((CalibrationKind)99));
        Assert.AreEqual(Result.ErrorInvalidArgument, e.Result);
        e = Assert.Throws<GloveKitException>(() => d.StartCalibration(CalibrationKind.None));
        Assert.AreEqual(Result.ErrorInvalidArgument, e.Result);
        e = Assert.Throws<GloveKitException>(() => d.FinishCalibration());
        Assert.AreEqual(Result.ErrorBadState, e.Result);
        e = Assert.Throws<GloveKitException>(() => d.GetCalibrationUnitDetail(Side.Right, (Segment)40));
        Assert.AreEqual(Result.ErrorInvalidArgument, e.Result);
        CalibrationUnitDetail detail = d.GetCalibrationUnitDetail(Side.Right, Segment.Hand);
        Assert.AreEqual(Segment.Hand, detail.Segment);
        Assert.AreEqual(Side.Right, detail.Side);
        Assert.AreEqual(CalibrationKind.None, detail.Kind);
        e = Assert.Throws<GloveKitException>(() => d.StartCalibration(CalibrationKind.GyroBias, CalibrationFlags.AutoFinish));
        Assert.AreEqual(Result.ErrorInvalidArgument, e.Result);
        StringAssert.Contains("AUTO_FINISH", e.NativeMessage);
        d.StartCalibration(CalibrationKind.Pose, CalibrationFlags.AutoFinish);
        e = Assert.Throws<GloveKitException>(() => d.StartCalibration(CalibrationKind.GyroBias));
        Assert.AreEqual(Result.ErrorBadState, e.Result);
        Assert.AreEqual(CalibrationKind.Pose, d.GetCalibrationStatus(Side.Right).Kind);
        d.CancelCalibration();
        e = Assert.Throws<GloveKitException>(() => d.SaveCalibration(TempDir));
        Assert.AreEqual(Result.ErrorBadState, e.Result, "nothing calibrated, nothing to store");
      }
      using (Device c = Device.Open("sim://?realtime=0&side=right&mode=compact")) {
        var e = Assert.Throws<GloveKitException>(() => c.StartCalibration(CalibrationKind.Sensors));
        Assert.AreEqual(Result.ErrorBadState, e.Result);
        StringAssert.Contains("compact", e.NativeMessage);
      }
    }
  }
}
