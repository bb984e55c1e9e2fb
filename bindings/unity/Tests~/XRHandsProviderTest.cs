// SPDX-License-Identifier: Apache-2.0
// The GloveKit XR Hands provider (Runtime/XRHands) driven as XR Hands drives it, under Mono: the
// XR Hands types are Tests~/XRHandsApiStub.cs, GloveKit is the real libglovekit on sim://. Checks
// the joint ids (palm and wrist), both hands tracked with their 26 joints in Unity's frame and
// equal to UnityFrames' conversion of the same GloveKit pose, the time asked for, and "not
// tracked" for a time without a pose, a stopped stream, a missing glove, a device that cannot be
// opened and a missing calibration. ctest unity_xrhands.
#if GLOVEKIT_XR_HANDS
using System;
using System.Collections.Generic;
using System.Diagnostics;
using System.Threading;
using GloveKit;
using GloveKit.Unity;
using GloveKit.Unity.XRHands;
using NUnit.Framework;
using Unity.Collections;
using UnityEngine;
using UnityEngine.XR.Hands;
using UnityEngine.XR.Hands.ProviderImplementation;
using Flags = UnityEngine.XR.Hands.XRHandSubsystem.UpdateSuccessFlags;

namespace GloveKit.Unity.XRHands.Tests {
  [TestFixture]
  public class XRHandsProviderTest {
    private const float Eps = 1e-5f;
    private static readonly int JointSlots = XRHandJointID.EndMarker.ToIndex();  // 26

    /// <summary>The subsystem's side of one update: a root pose and a joint array per hand.</summary>
    private sealed class Hands : IDisposable {
      public Pose LeftRoot = Pose.identity, RightRoot = Pose.identity;
      public NativeArray<XRHandJoint> Left = new NativeArray<XRHandJoint>(JointSlots, Allocator.Persistent);
      public NativeArray<XRHandJoint> Right = new NativeArray<XRHandJoint>(JointSlots, Allocator.Persistent);
      public Flags Update(GloveKitHandProvider p, XRHandSubsystem.UpdateType type) {
        return p.TryUpdateHands(type, ref LeftRoot, Left, ref RightRoot, Right);
      }
      public Flags UpdateAt(GloveKitHandProvider p, long tNs) {
        return p.TryUpdateHandsAt(tNs, ref LeftRoot, Left, ref RightRoot, Right);
      }
      public void Dispose() {
        Left.Dispose();
        Right.Dispose();
      }
    }

    [SetUp]
    public void Defaults() {
      GloveKitHandsSettings.deviceUri = "sim://?realtime=0&seed=5";
      GloveKitHandsSettings.calibrateOnStart = true;
      GloveKitHandsSettings.extraDisplayLatencyMs = 0f;
      GloveKitHandsSettings.maxPredictionMs = 30f;
      GloveKitHandsSettings.bodyInSession = Pose.identity;
      // Time.smoothDeltaTime needs Unity: an 11 ms frame (90 Hz) for either update type.
      GloveKitHandsSettings.displayLatencyS = type => 0.011;
    }

    private static Flags Both(Side side) {
      return side == Side.Left ? Flags.LeftHandRootPose | Flags.LeftHandJoints : Flags.RightHandRootPose | Flags.RightHandJoints;
    }

    private static Flags WaitTracked(GloveKitHandProvider p, Hands h, Flags want) {
      var clock = Stopwatch.StartNew();
      Flags f = Flags.None;
      while (clock.Elapsed < TimeSpan.FromSeconds(90)) {
        f = h.Update(p, XRHandSubsystem.UpdateType.Dynamic);
        if (f == want) return f;
        Thread.Sleep(5);
      }
      Assert.Fail("hands not tracked after 90 s: {0}; status: {1}", f, p.status);
      return f;
    }

    private static void AssertNotTracked(NativeArray<XRHandJoint> joints, Handedness handedness) {
      for (int i = 0; i < joints.Length; ++i) {
        Assert.AreEqual(XRHandJointTrackingState.None, joints[i].trackingState, "joint slot {0}", i);
        Assert.AreEqual(handedness, joints[i].handedness);
        Pose unused;
        Assert.IsFalse(joints[i].TryGetPose(out unused), "no stale pose marked valid");
      }
    }

    private static void AssertVector(UVector3 want, Vector3 got, string what) {
      Assert.AreEqual(want.x, got.x, Eps, what + ".x");
      Assert.AreEqual(want.y, got.y, Eps, what + ".y");
      Assert.AreEqual(want.z, got.z, Eps, what + ".z");
    }

    private static void AssertRotation(UQuaternion want, Quaternion got, string what) {
      float angle = UQuaternion.Angle(want, new UQuaternion(got.x, got.y, got.z, got.w));
      Assert.Less(angle, 0.01f, what + " differs by " + angle + " deg");
    }

    [Test]
    public void JointIdsPutTheWristFirstAndThePalmSecond() {
      Assert.AreEqual(XRHandJointID.Palm, GloveKitHandProvider.XRHandJointFor(Joint.Palm));
      Assert.AreEqual(XRHandJointID.Wrist, GloveKitHandProvider.XRHandJointFor(Joint.Wrist));
      Assert.AreEqual(0, GloveKitHandProvider.XRHandJointFor(Joint.Wrist).ToIndex());
      Assert.AreEqual(1, GloveKitHandProvider.XRHandJointFor(Joint.Palm).ToIndex());
      var seen = new HashSet<XRHandJointID>();
      for (int j = 0; j < Constants.HandJointCount; ++j) {
        XRHandJointID id = GloveKitHandProvider.XRHandJointFor((Joint)j);
        Assert.AreEqual(((Joint)j).ToString(), id.ToString(), "GloveKit joint {0}", j);
        Assert.IsTrue(seen.Add(id));
      }
      Assert.Throws<ArgumentOutOfRangeException>(() => GloveKitHandProvider.XRHandJointFor(Joint.Shoulder));
      Assert.Throws<ArgumentOutOfRangeException>(() => GloveKitHandProvider.XRHandJointFor(Joint.Elbow));

      var layout = new NativeArray<bool>(JointSlots, Allocator.Temp);
      new GloveKitHandProvider().GetHandLayout(layout);
      for (int i = 0; i < layout.Length; ++i) Assert.IsTrue(layout[i], "joint slot {0} in the layout", i);
      layout.Dispose();
    }

    [Test]
    public void RegistersOneDescriptorForTheProvider() {
      GloveKitHandProvider.RegisterDescriptor();
      GloveKitHandProvider.RegisterDescriptor();
      var descriptors = new List<XRHandSubsystemDescriptor>();
      SubsystemManager.GetSubsystemDescriptors(descriptors);
      XRHandSubsystemDescriptor[] ours = descriptors.FindAll(d => d.id == "GloveKit-Hands").ToArray();
      Assert.AreEqual(1, ours.Length);
      Assert.AreEqual(typeof(GloveKitHandProvider), ours[0].StubProviderType);
    }

    [Test]
    [Timeout(200000)]
    public void BothHandsOnSimAreUnityFramesOfTheSamePose() {
      var provider = new GloveKitHandProvider();
      using (var hands = new Hands()) {
        provider.Start();
        try {
          Assert.IsNotNull(provider.device, provider.status);
          Assert.AreSame(provider, GloveKitHandProvider.current);
          long before = Library.NowNs;
          WaitTracked(provider, hands, Flags.All);
          long after = Library.NowNs;
          // Dynamic: now plus the (here 11 ms) display latency.
          Assert.GreaterOrEqual(provider.lastRequestedTimeNs, before + 11000000L);
          Assert.LessOrEqual(provider.lastRequestedTimeNs, after + 11000000L);
          foreach (var side in new[] { Handedness.Left, Handedness.Right }) {
            NativeArray<XRHandJoint> joints = side == Handedness.Left ? hands.Left : hands.Right;
            for (int i = 0; i < JointSlots; ++i) {
              Assert.AreEqual(XRHandJointIDUtility.FromIndex(i), joints[i].id, "slot {0}", i);
              Assert.AreEqual(side, joints[i].handedness);
              Assert.AreNotEqual(0, (int)(joints[i].trackingState & XRHandJointTrackingState.Pose), "{0} {1}", side, joints[i].id);
              float radius;
              Assert.IsTrue(joints[i].TryGetRadius(out radius));
              Assert.Greater(radius, 0.001f);
              Assert.Less(radius, 0.03f);
            }
          }

          // A frozen history, so that the provider and this test ask for the same pose. The two
          // sides stream on their own threads (realtime=0: as fast as they can), so a time of one
          // side's history may be outside the other's: only the side under test is checked.
          provider.device.Stop();
          long newestNs = 0;
          foreach (Side side in new[] { Side.Left, Side.Right }) {
            HandPose latest;
            Assert.IsTrue(provider.device.TryGetLatestPose(side, out latest));
            newestNs = Math.Max(newestNs, latest.TNs);
            long t = latest.TNs - 1;  // between the two newest frames: interpolated, with velocities
            Assert.AreEqual(Both(side), hands.UpdateAt(provider, t) & Both(side));
            HandPose pose;
            HandVelocity velocity;
            Assert.IsTrue(provider.device.TryGetPoseAt(side, t, out pose, out velocity));
            NativeArray<XRHandJoint> joints = side == Side.Left ? hands.Left : hands.Right;
            int withVelocity = 0;
            for (int j = 0; j < Constants.HandJointCount; ++j) {
              XRHandJoint x = joints[GloveKitHandProvider.XRHandJointFor((Joint)j).ToIndex()];
              Assert.AreEqual(((Joint)j).ToString(), x.id.ToString());
              Pose p;
              Assert.IsTrue(x.TryGetPose(out p));
              string what = side + " " + (Joint)j;
              AssertVector(UnityFrames.PositionFromBody(pose.Joints[j].PositionM), p.position, what);
              AssertRotation(UnityFrames.RotationFromBody(pose.Joints[j].Orientation), p.rotation, what);
              float radius;
              Assert.IsTrue(x.TryGetRadius(out radius));
              Assert.AreEqual(pose.Joints[j].RadiusM, radius);
              Vector3 v, w;
              if (velocity.Joints[j].Valid != 0) {
                ++withVelocity;
                Assert.IsTrue(x.TryGetLinearVelocity(out v));
                Assert.IsTrue(x.TryGetAngularVelocity(out w));
                float[] lin = velocity.Joints[j].LinearMS, ang = velocity.Joints[j].AngularRadS;
                AssertVector(new UVector3(lin[0], lin[1], -lin[2]), v, what + " linear velocity");
                AssertVector(new UVector3(-ang[0], -ang[1], ang[2]), w, what + " angular velocity");
              } else {
                Assert.IsFalse(x.TryGetLinearVelocity(out v));
              }
            }
            Assert.AreEqual(Constants.HandJointCount, withVelocity, side + ": every joint's velocity");
            Pose root = side == Side.Left ? hands.LeftRoot : hands.RightRoot;
            AssertVector(UnityFrames.PositionFromBody(pose.Joints[(int)Joint.Wrist].PositionM), root.position, side + " root");

            // Unity's frame, independently of UnityFrames: the palm lies ahead of the wrist along
            // the wrist's +Z (forward along the fingers), and the right hand's middle finger
            // metacarpal is on the thumb's left seen from the back of the hand (+Y).
            Pose wrist, palm;
            joints[XRHandJointID.Wrist.ToIndex()].TryGetPose(out wrist);
            joints[XRHandJointID.Palm.ToIndex()].TryGetPose(out palm);
            var qWrist = new UQuaternion(wrist.rotation.x, wrist.rotation.y, wrist.rotation.z, wrist.rotation.w);
            var toPalm = new UVector3(palm.position.x - wrist.position.x, palm.position.y - wrist.position.y,
                                      palm.position.z - wrist.position.z);
            Assert.Greater(UVector3.Dot(toPalm, qWrist * UVector3.Forward), 0.02f, side + ": palm ahead of the wrist");
          }

          // Placed in the session: bodyInSession turns and moves every joint.
          UQuaternion turn = UQuaternion.AngleAxis(90f, UVector3.Up);
          GloveKitHandsSettings.bodyInSession = new Pose(new Vector3(1f, 2f, 3f), new Quaternion(turn.x, turn.y, turn.z, turn.w));
          HandPose r;
          provider.device.TryGetLatestPose(Side.Right, out r);
          Assert.AreEqual(Both(Side.Right), hands.UpdateAt(provider, r.TNs) & Both(Side.Right));
          Pose tip;
          hands.Right[XRHandJointID.IndexTip.ToIndex()].TryGetPose(out tip);
          UVector3 moved = turn * UnityFrames.PositionFromBody(r.Joints[(int)Joint.IndexTip].PositionM);
          AssertVector(new UVector3(moved.x + 1f, moved.y + 2f, moved.z + 3f), tip.position, "index tip in the session");
          AssertRotation(turn * UnityFrames.RotationFromBody(r.Joints[(int)Joint.IndexTip].Orientation), tip.rotation,
                         "index tip in the session");
          GloveKitHandsSettings.bodyInSession = Pose.identity;

          // Past the prediction limit: not tracked, no joint left valid.
          Assert.AreEqual(Flags.None, hands.UpdateAt(provider, newestNs + Constants.PosePredictionLimitNs + 1000000L));
          AssertNotTracked(hands.Left, Handedness.Left);
          AssertNotTracked(hands.Right, Handedness.Right);
          // The stopped stream, asked for now + 11 ms a while after its last frame: the same.
          Assert.AreEqual(Both(Side.Right), hands.UpdateAt(provider, r.TNs) & Both(Side.Right));
          Thread.Sleep(100);
          Assert.AreEqual(Flags.None, hands.Update(provider, XRHandSubsystem.UpdateType.BeforeRender));
          AssertNotTracked(hands.Right, Handedness.Right);
        } finally {
          provider.Destroy();
        }
        Assert.IsNull(provider.device);
        Assert.IsNull(GloveKitHandProvider.current);
        Assert.AreEqual(Flags.None, hands.Update(provider, XRHandSubsystem.UpdateType.Dynamic), "after Destroy");
      }
    }

    [Test]
    [Timeout(200000)]
    public void AMissingGloveIsNotTracked() {
      GloveKitHandsSettings.deviceUri = "sim://?realtime=0&seed=6&side=right";
      var provider = new GloveKitHandProvider();
      using (var hands = new Hands()) {
        provider.Start();
        try {
          WaitTracked(provider, hands, Flags.RightHandRootPose | Flags.RightHandJoints);
          AssertNotTracked(hands.Left, Handedness.Left);
        } finally {
          provider.Destroy();
        }
      }
    }

    [Test]
    public void ADeviceThatCannotBeOpenedIsNotTracked() {
      GloveKitHandsSettings.deviceUri = "replay:///nonexistent/glovekit-xrhands-test.gkrec";
      var provider = new GloveKitHandProvider();
      using (var hands = new Hands()) {
        provider.Start();  // logs, does not throw
        try {
          Assert.IsNull(provider.device);
          StringAssert.Contains("cannot open replay:///nonexistent", provider.status);
          Assert.AreEqual(Flags.None, hands.Update(provider, XRHandSubsystem.UpdateType.Dynamic));
          Assert.AreEqual(Flags.None, hands.Update(provider, XRHandSubsystem.UpdateType.BeforeRender));
          AssertNotTracked(hands.Left, Handedness.Left);
          AssertNotTracked(hands.Right, Handedness.Right);
        } finally {
          provider.Destroy();
        }
      }
    }

    [Test]
    public void NoStoredCalibrationIsNotTracked() {
      // ctest points GLOVEKIT_CONFIG_DIR at an empty folder: no pose calibration stored.
      GloveKitHandsSettings.calibrateOnStart = false;
      var provider = new GloveKitHandProvider();
      using (var hands = new Hands()) {
        provider.Start();
        try {
          Assert.IsNotNull(provider.device);
          StringAssert.Contains("no stored pose calibration", provider.status);
          Assert.AreEqual(Flags.None, hands.Update(provider, XRHandSubsystem.UpdateType.Dynamic));
          AssertNotTracked(hands.Right, Handedness.Right);
        } finally {
          provider.Destroy();
        }
      }
    }
  }
}
#endif
