// SPDX-License-Identifier: Apache-2.0
// Device.TryGetPoseAt (gk_device_get_pose_at) on the simulated glove (default sensor errors): a
// frame's own pose, one between frames, one predicted, and the times without a pose.
using System;
using GloveKit;
using NUnit.Framework;

namespace GloveKit.Tests.Api {
  [TestFixture]
  public class PoseAtTests : WithLibrary {
    [Test]
    [Timeout(120000)]
    public void APoseAtAFrameBetweenFramesAndAheadAndNoneBeyond() {
      using (Device d = Device.Open("sim://?realtime=0&side=right&seed=4")) {
        HandPose p;
        HandVelocity v;
        Assert.Throws<GloveKitException>(() => d.TryGetPoseAt(Side.Right, Library.NowNs, out p, out v),
                                         "no pose before the pose calibration");
        CalibrationReport report = d.Calibrate(CalibrationKind.Pose, TimeSpan.FromSeconds(90), null);
        Assert.AreEqual(1u, report.Ok, report.Message);
        HandPose first = d.WaitPose(Side.Right, 0, TimeSpan.FromSeconds(10));
        d.WaitPose(Side.Right, first.Index + 10, TimeSpan.FromSeconds(10));
        d.Stop();
        HandPose latest;
        Assert.IsTrue(d.TryGetLatestPose(Side.Right, out latest));

        Assert.IsTrue(d.TryGetPoseAt(Side.Right, latest.TNs, out p, out v));
        Assert.AreEqual(latest.Index, p.Index);
        Assert.AreEqual(0u, p.Flags & (uint)(PoseFlags.Interpolated | PoseFlags.Predicted));
        Assert.AreEqual(latest.Joints[(int)Joint.IndexTip].PositionM, p.Joints[(int)Joint.IndexTip].PositionM);
        Assert.AreEqual(Constants.JointCount, v.Joints.Length);
        Assert.AreEqual(1u, v.Joints[(int)Joint.IndexTip].Valid);

        // The frame before the newest (realtime=0 squeezes the frames' host times together), and
        // halfway between the two.
        Assert.IsTrue(d.TryGetPoseAt(Side.Right, latest.TNs - 1, out p, out v));
        long mid = (v.FrameTNs[0] + latest.TNs) / 2;
        Assert.IsTrue(d.TryGetPoseAt(Side.Right, mid, out p, out v));
        Assert.AreNotEqual(0u, p.Flags & (uint)PoseFlags.Interpolated);
        Assert.Less(v.FrameTNs[0], p.TNs);
        Assert.Greater(v.FrameTNs[1], p.TNs);

        Assert.IsTrue(d.TryGetPoseAt(Side.Right, latest.TNs + 20000000, out p, out v));
        Assert.AreNotEqual(0u, p.Flags & (uint)PoseFlags.Predicted);
        Assert.AreEqual(20000000L, v.PredictionNs);

        Assert.IsFalse(d.TryGetPoseAt(Side.Right, latest.TNs + Constants.PosePredictionLimitNs + 1, out p, out v),
                       "beyond the prediction limit: no stale pose");
        Assert.IsFalse(d.TryGetPoseAt(Side.Right, latest.TNs - 5000000000L, out p, out v),
                       "before the history");
        Assert.Throws<GloveKitException>(() => d.TryGetPoseAt(Side.Left, latest.TNs, out p, out v),
                                         "no left glove");
      }
    }
  }
}
