// SPDX-License-Identifier: Apache-2.0
// The garbage-free pose and frame path (Device.TryFillPoseAt, TryFillLatestPose,
// TryFillNextPose, TryFillLatestFrame, TryFillNextFrame; issue 23): it reads what the marshalled
// P/Invoke reads, field by field, and a call allocates nothing on the calling thread where the
// runtime counts allocations.
using System;
using GloveKit;
using GloveKit.Interop;
using NUnit.Framework;

namespace GloveKit.Tests.Api {
  [TestFixture]
  public class PoseFillTests : WithLibrary {
    private Device device_;
    private HandPose latest_;
    private long betweenNs_;

    [SetUp]
    public void OpenCalibrated() {
      device_ = Device.Open("sim://?realtime=0&side=right&seed=4");
      CalibrationReport report = device_.Calibrate(CalibrationKind.Pose, TimeSpan.FromSeconds(90), null);
      Assert.AreEqual(1u, report.Ok, report.Message);
      HandPose first = device_.WaitPose(Side.Right, 0, TimeSpan.FromSeconds(10));
      device_.WaitPose(Side.Right, first.Index + 10, TimeSpan.FromSeconds(10));
      device_.Stop();  // a fixed history: every call below reads the same frames
      Assert.IsTrue(device_.TryGetLatestPose(Side.Right, out latest_));
      HandPose p;
      HandVelocity v;
      Assert.IsTrue(device_.TryGetPoseAt(Side.Right, latest_.TNs - 1, out p, out v));
      betweenNs_ = (v.FrameTNs[0] + latest_.TNs) / 2;
    }

    [TearDown]
    public void CloseDevice() { device_.Dispose(); }

    private static void AssertSamePose(HandPose expected, HandPose actual) {
      Assert.AreEqual(expected.StructSize, actual.StructSize);
      Assert.AreEqual(expected.Side, actual.Side);
      Assert.AreEqual(expected.Index, actual.Index);
      Assert.AreEqual(expected.TNs, actual.TNs);
      Assert.AreEqual(expected.DeviceTimeUs, actual.DeviceTimeUs);
      Assert.AreEqual(expected.Flags, actual.Flags);
      Assert.AreEqual(expected.MeasuredUnits, actual.MeasuredUnits);
      Assert.AreEqual(expected.DofValid, actual.DofValid);
      Assert.AreEqual(expected.DofAtLimit, actual.DofAtLimit);
      Assert.AreEqual(expected.DofBeyondLimit, actual.DofBeyondLimit);
      Assert.AreEqual(expected.JointAnglesRad, actual.JointAnglesRad);
      Assert.AreEqual(Constants.JointCount, actual.Joints.Length);
      for (int j = 0; j < Constants.JointCount; ++j) {
        string what = "joint " + (Joint)j;
        Assert.AreEqual(expected.Joints[j].PositionM, actual.Joints[j].PositionM, what);
        Assert.AreEqual(expected.Joints[j].Orientation, actual.Joints[j].Orientation, what);
        Assert.AreEqual(expected.Joints[j].RadiusM, actual.Joints[j].RadiusM, what);
        Assert.AreEqual(expected.Joints[j].Valid, actual.Joints[j].Valid, what);
      }
    }

    [Test]
    [Timeout(120000)]
    public void TheFilledPoseAndVelocityAreWhatTheMarshallerReads() {
      // The reference: the C call through the marshalled ref overload (ByValArray copies).
      HandPose expected = HandPose.Create();
      HandVelocity expectedV = HandVelocity.Create();
      Assert.AreEqual(Result.Ok, Native.gk_device_get_pose_at(Handle(), Side.Right, betweenNs_, ref expected, ref expectedV));
      Assert.AreNotEqual(0u, expected.Flags & (uint)PoseFlags.Interpolated, "a time between frames");
      Assert.AreNotEqual(0L, expected.Joints[(int)Joint.IndexTip].PositionM[1], "a real pose, not zeros");

      var pose = default(HandPose);
      var velocity = default(HandVelocity);
      Assert.IsTrue(device_.TryFillPoseAt(Side.Right, betweenNs_, ref pose, ref velocity));
      AssertSamePose(expected, pose);
      Assert.AreEqual(expectedV.StructSize, velocity.StructSize);
      Assert.AreEqual(expectedV.Side, velocity.Side);
      Assert.AreEqual(expectedV.TNs, velocity.TNs);
      Assert.AreEqual(expectedV.FrameTNs, velocity.FrameTNs);
      Assert.AreEqual(expectedV.PredictionNs, velocity.PredictionNs);
      for (int j = 0; j < Constants.JointCount; ++j) {
        Assert.AreEqual(expectedV.Joints[j].LinearMS, velocity.Joints[j].LinearMS, "joint " + (Joint)j);
        Assert.AreEqual(expectedV.Joints[j].AngularRadS, velocity.Joints[j].AngularRadS, "joint " + (Joint)j);
        Assert.AreEqual(expectedV.Joints[j].Valid, velocity.Joints[j].Valid, "joint " + (Joint)j);
      }

      // The second call reuses the arrays of the first.
      float[] indexTip = pose.Joints[(int)Joint.IndexTip].PositionM;
      Assert.IsTrue(device_.TryFillPoseAt(Side.Right, latest_.TNs, ref pose));
      Assert.AreSame(indexTip, pose.Joints[(int)Joint.IndexTip].PositionM);
      AssertSamePose(latest_, pose);

      var last = default(HandPose);
      Assert.IsTrue(device_.TryFillLatestPose(Side.Right, ref last));
      AssertSamePose(latest_, last);
      Assert.IsTrue(device_.TryFillNextPose(Side.Right, latest_.Index - 1, TimeSpan.Zero, ref last));
      AssertSamePose(latest_, last);
    }

    [Test]
    [Timeout(120000)]
    public void ThreadsFillingAtOnceEachGetTheirOwnPose() {
      // Each thread has its own native buffer: two threads asking for different times at once
      // never see each other's pose.
      var expected = new HandPose[2];
      long[] times = { betweenNs_, latest_.TNs };
      for (int k = 0; k < 2; ++k) Assert.IsTrue(device_.TryGetPoseAt(Side.Right, times[k], out expected[k], out _));
      Assert.AreNotEqual(expected[0].Joints[(int)Joint.IndexTip].Orientation,
                         expected[1].Joints[(int)Joint.IndexTip].Orientation, "two different poses");
      var failures = new string[2];
      var threads = new System.Threading.Thread[2];
      for (int k = 0; k < 2; ++k) {
        int mine = k;
        threads[k] = new System.Threading.Thread(() => {
          var pose = default(HandPose);
          for (int i = 0; i < 2000 && failures[mine] == null; ++i) {
            if (!device_.TryFillPoseAt(Side.Right, times[mine], ref pose)) {
              failures[mine] = "no pose at call " + i;
            } else if (pose.TNs != times[mine] ||
                       pose.Joints[(int)Joint.IndexTip].Orientation[0] != expected[mine].Joints[(int)Joint.IndexTip].Orientation[0]) {
              failures[mine] = "another thread's pose at call " + i;
            }
          }
        });
      }
      foreach (var t in threads) t.Start();
      foreach (var t in threads) t.Join();
      Assert.IsNull(failures[0], failures[0]);
      Assert.IsNull(failures[1], failures[1]);
    }

    [Test]
    [Timeout(120000)]
    public void TheFilledFrameIsWhatTheMarshallerReads() {
      Frame expected = Frame.Create();
      Assert.AreEqual(Result.Ok, Native.gk_device_get_latest_frame(Handle(), Side.Right, ref expected));
      Assert.AreEqual(Constants.UnitsPerSide, (int)expected.UnitCount);
      var frame = default(Frame);
      Assert.IsTrue(device_.TryFillLatestFrame(Side.Right, ref frame));
      float[] handGyro = frame.Units[(int)Segment.Hand].GyroRadS;
      Assert.IsTrue(device_.TryFillNextFrame(Side.Right, expected.Index - 1, TimeSpan.Zero, ref frame));
      Assert.AreSame(handGyro, frame.Units[(int)Segment.Hand].GyroRadS, "the arrays are reused");
      foreach (Frame f in new[] { frame, device_.WaitFrame(Side.Right, expected.Index - 1, TimeSpan.Zero) }) {
        Assert.AreEqual(expected.StructSize, f.StructSize);
        Assert.AreEqual(expected.Side, f.Side);
        Assert.AreEqual(expected.Index, f.Index);
        Assert.AreEqual(expected.Sequence, f.Sequence);
        Assert.AreEqual(expected.UnitCount, f.UnitCount);
        Assert.AreEqual(expected.DeviceTimeUs, f.DeviceTimeUs);
        Assert.AreEqual(expected.TNs, f.TNs);
        Assert.AreEqual(expected.ReceivedNs, f.ReceivedNs);
        for (int u = 0; u < Constants.UnitsPerSide; ++u) {
          string what = "unit " + (Segment)u;
          Assert.AreEqual(expected.Units[u].AccelMS2, f.Units[u].AccelMS2, what);
          Assert.AreEqual(expected.Units[u].GyroRadS, f.Units[u].GyroRadS, what);
          Assert.AreEqual(expected.Units[u].MagUT, f.Units[u].MagUT, what);
          Assert.AreEqual(expected.Units[u].Flags, f.Units[u].Flags, what);
          Assert.AreEqual(expected.Units[u].QWorldFromImu, f.Units[u].QWorldFromImu, what);
        }
      }
      Assert.AreNotEqual(0f, expected.Units[(int)Segment.Hand].AccelMS2[2], "a real frame, not zeros");
    }

    private DeviceHandle Handle() {
      return (DeviceHandle)typeof(Device)
          .GetField("handle_", System.Reflection.BindingFlags.NonPublic | System.Reflection.BindingFlags.Instance)
          .GetValue(device_);
    }

    [Test]
    [Timeout(120000)]
    public void NoPoseLeavesTheCallersPoseAsItWasAndBadInputThrows() {
      var pose = default(HandPose);
      var velocity = default(HandVelocity);
      Assert.IsFalse(device_.TryFillPoseAt(Side.Right, latest_.TNs + Constants.PosePredictionLimitNs + 1, ref pose,
                                           ref velocity), "beyond the prediction limit");
      Assert.IsFalse(device_.TryFillPoseAt(Side.Right, latest_.TNs - 5000000000L, ref pose), "before the history");
      Assert.IsNull(pose.Joints, "nothing written on false");
      var e = Assert.Throws<GloveKitException>(
          () => device_.TryFillNextPose(Side.Right, latest_.Index, TimeSpan.Zero, ref pose), "stopped: no newer pose");
      Assert.AreEqual(Result.ErrorDisconnected, e.Result);
      Assert.IsNull(pose.Joints, "nothing written on an error");
      Assert.Throws<GloveKitException>(() => device_.TryFillPoseAt(Side.Left, latest_.TNs, ref pose), "no left glove");
      Assert.Throws<GloveKitException>(() => device_.TryFillLatestPose(Side.Left, ref pose), "no left glove");
      Assert.Throws<ArgumentOutOfRangeException>(
          () => device_.TryFillNextPose(Side.Right, 0, TimeSpan.FromSeconds(-1), ref pose));
    }

    [Test]
    [Timeout(120000)]
    public void AFilledPoseOrFrameAllocatesNothing() {
      long probe0 = GC.GetAllocatedBytesForCurrentThread();
      var probe = new byte[4096];
      if (GC.GetAllocatedBytesForCurrentThread() - probe0 < probe.Length) {
        Assert.Ignore("this runtime does not count the thread's allocations (GC.GetAllocatedBytesForCurrentThread)");
      }
      var pose = default(HandPose);
      var velocity = default(HandVelocity);
      // The first calls allocate the caller's arrays and the thread's native buffer.
      Assert.IsTrue(device_.TryFillPoseAt(Side.Right, betweenNs_, ref pose, ref velocity));
      Assert.IsTrue(device_.TryFillLatestPose(Side.Right, ref pose));
      var frame = default(Frame);
      Assert.IsTrue(device_.TryFillLatestFrame(Side.Right, ref frame));
      const int calls = 500;
      long bytes0 = GC.GetAllocatedBytesForCurrentThread();
      for (int i = 0; i < calls; ++i) {
        device_.TryFillPoseAt(Side.Right, betweenNs_ + i, ref pose, ref velocity);
        device_.TryFillPoseAt(Side.Right, betweenNs_ - i, ref pose);
        device_.TryFillLatestPose(Side.Right, ref pose);
        device_.TryFillNextPose(Side.Right, 0, TimeSpan.Zero, ref pose);
        device_.TryFillLatestFrame(Side.Right, ref frame);
        device_.TryFillNextFrame(Side.Right, 0, TimeSpan.Zero, ref frame);
      }
      long bytes = GC.GetAllocatedBytesForCurrentThread() - bytes0;
      Assert.AreEqual(0L, bytes, "bytes allocated by " + calls + " rounds of the six TryFill calls");
      Assert.AreNotEqual(0u, pose.Joints[(int)Joint.Wrist].Valid);

      // The allocating overloads do allocate: the counter sees pose-sized garbage.
      bytes0 = GC.GetAllocatedBytesForCurrentThread();
      HandPose p;
      HandVelocity v;
      device_.TryGetPoseAt(Side.Right, betweenNs_, out p, out v);
      Assert.Greater(GC.GetAllocatedBytesForCurrentThread() - bytes0, 4000L);
    }
  }
}
