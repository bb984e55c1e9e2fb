// SPDX-License-Identifier: Apache-2.0
// Device.Recenter() (gk_device_recenter, docs/calibration.md "Re-centre") on the simulated glove
// with its default sensor errors: refused without a pose calibration; with a calibration stored
// facing 35 deg and the user now facing 80 deg, it brings the solved heading back to the truth.
// AStoredCalibrationTurnsToTheNewHeading needs the pose calibration to find its holds on default
// sensor errors (issue 19 item 1, the stillness fix).
using System;
using GloveKit;
using NUnit.Framework;

namespace GloveKit.Tests.Api {
  [TestFixture]
  public class RecenterTests : WithLibrary {
    [Test]
    [Timeout(30000)]
    public void RefusedWithoutAPoseCalibrationAndBeforeStart() {
      using (Device d = Device.Open("sim://?realtime=0&side=right")) {
        var e = Assert.Throws<GloveKitException>(() => d.Recenter());
        Assert.AreEqual(Result.ErrorBadState, e.Result);
        d.Start();
        e = Assert.Throws<GloveKitException>(() => d.Recenter(TimeSpan.FromSeconds(2)));
        Assert.AreEqual(Result.ErrorBadState, e.Result);
        StringAssert.Contains("no pose calibration yet", e.NativeMessage);
        Assert.Throws<ArgumentOutOfRangeException>(() => d.Recenter(TimeSpan.FromSeconds(-1)));
      }
    }

    [Test]
    [Timeout(90000)]
    public void AStoredCalibrationTurnsToTheNewHeading() {
      float headingRad;
      // frames=2000: the stream ends, so a run that finds no holds fails then, not at its timeout.
      using (Device d = Device.Open("sim://?realtime=0&side=right&seed=4&motion=calibration&heading=35&frames=2000")) {
        CalibrationReport report = d.Calibrate(CalibrationKind.Pose, TimeSpan.FromSeconds(15));
        Assert.AreEqual(1u, report.Ok, report.Message);
        headingRad = report.HeadingRad;
        d.Stop();
        d.SaveCalibration(TempDir);
      }
      // The user now faces 80 deg; real time, so that the second is the motion's opening N-pose.
      using (Device d = Device.Open("sim://?side=right&seed=4&motion=calibration&heading=80")) {
        Assert.IsTrue(d.LoadCalibration(TempDir));
        d.Start();
        d.WaitPose(Side.Right, 0, Long);
        float turnedRad = d.Recenter();
        double errorDeg = Math.IEEERemainder(headingRad + turnedRad - 80.0 * Math.PI / 180.0, 2 * Math.PI) * 180.0 / Math.PI;
        Console.WriteLine("re-centre 35 -> 80 deg: turned {0:F2} deg, heading error {1:+0.00;-0.00} deg",
                          turnedRad * 180.0 / Math.PI, errorDeg);
        Assert.Less(Math.Abs(errorDeg), 3.0);
      }
      // Swinging arms: refused, naming the unit that moved.
      using (Device d = Device.Open("sim://?side=right&seed=4&motion=arm_swing&heading=80")) {
        Assert.IsTrue(d.LoadCalibration(TempDir));
        d.Start();
        d.WaitPose(Side.Right, 0, Long);
        var e = Assert.Throws<GloveKitException>(() => d.Recenter());
        Assert.AreEqual(Result.ErrorCalibrationFailed, e.Result);
        StringAssert.Contains("right side, unit ", e.NativeMessage);
        StringAssert.Contains(": moved ", e.NativeMessage);
      }
    }
  }
}
