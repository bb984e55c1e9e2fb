// SPDX-License-Identifier: Apache-2.0
// Device.TryGetPoseAt (gk_device_get_pose_at) on the simulated glove (default sensor errors): a
// frame's own pose, one between frames, one predicted, and the times without a pose.
//
// realtime=0 runs the glove as fast as the host can: a frame's t_ns is its arrival (the clock
// mapper holds it there), so two frames lie as far apart as the stream thread was descheduled
// between them. On a loaded machine the newest two may be more than
// Constants.PoseInterpolationGapNs apart (about 1 run in 50): no interpolation across them, and
// no velocity for the newer (its root's finite difference needs the older within the gap). So
// the pair between-frames is asked about is found from the poses' own times, not assumed.
using System;
using System.Collections.Generic;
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
        // Every pose's time, from the first (none comes before the pose calibration).
        var times = new List<long>();
        d.PoseReceived += (sender, e) => {
          lock (times) times.Add(e.Pose.TNs);
        };
        CalibrationReport report = d.Calibrate(CalibrationKind.Pose, TimeSpan.FromSeconds(90), null);
        Assert.AreEqual(1u, report.Ok, report.Message);
        HandPose first = d.WaitPose(Side.Right, 0, TimeSpan.FromSeconds(10));
        d.WaitPose(Side.Right, first.Index + 10, TimeSpan.FromSeconds(10));
        d.Stop();
        HandPose latest;
        Assert.IsTrue(d.TryGetLatestPose(Side.Right, out latest));
        long[] t;
        lock (times) t = times.ToArray();
        Assert.AreEqual(latest.TNs, t[t.Length - 1], "the callback saw the newest pose");

        Assert.IsTrue(d.TryGetPoseAt(Side.Right, latest.TNs, out p, out v));
        Assert.AreEqual(latest.Index, p.Index);
        Assert.AreEqual(0u, p.Flags & (uint)(PoseFlags.Interpolated | PoseFlags.Predicted));
        Assert.AreEqual(latest.Joints[(int)Joint.IndexTip].PositionM, p.Joints[(int)Joint.IndexTip].PositionM);
        Assert.AreEqual(Constants.JointCount, v.Joints.Length);

        // The newest two kept frames close enough to interpolate between (and 2 ns or more apart,
        // so that a time lies strictly between them).
        int k = t.Length - 1;
        int kept = Math.Max(1, t.Length - Constants.PoseHistoryFrames + 1);
        while (k >= kept && !(t[k] - t[k - 1] >= 2 && t[k] - t[k - 1] <= Constants.PoseInterpolationGapNs)) --k;
        Assert.GreaterOrEqual(k, kept, "no two kept frames within the interpolation gap");
        // The newer one's own pose has velocities (a finite difference to the older for the root).
        Assert.IsTrue(d.TryGetPoseAt(Side.Right, t[k], out p, out v));
        Assert.AreEqual(1u, v.Joints[(int)Joint.IndexTip].Valid);
        // Just before it: between the two; and halfway between them.
        Assert.IsTrue(d.TryGetPoseAt(Side.Right, t[k] - 1, out p, out v));
        Assert.AreEqual(t[k - 1], v.FrameTNs[0]);
        long mid = (t[k - 1] + t[k]) / 2;
        Assert.IsTrue(d.TryGetPoseAt(Side.Right, mid, out p, out v));
        Assert.AreNotEqual(0u, p.Flags & (uint)PoseFlags.Interpolated);
        Assert.Less(v.FrameTNs[0], p.TNs);
        Assert.Greater(v.FrameTNs[1], p.TNs);

        Assert.IsTrue(d.TryGetPoseAt(Side.Right, latest.TNs + 20000000, out p, out v));
        Assert.AreNotEqual(0u, p.Flags & (uint)PoseFlags.Predicted);
        Assert.AreEqual(20000000L, v.PredictionNs);

        Assert.IsFalse(d.TryGetPoseAt(Side.Right, latest.TNs + Constants.PosePredictionLimitNs + 1, out p, out v),
                       "beyond the prediction limit: no stale pose");
        Assert.IsFalse(d.TryGetPoseAt(Side.Right, t[0] - 1, out p, out v), "before the history");
        Assert.Throws<GloveKitException>(() => d.TryGetPoseAt(Side.Left, latest.TNs, out p, out v),
                                         "no left glove");
      }
    }
  }
}
