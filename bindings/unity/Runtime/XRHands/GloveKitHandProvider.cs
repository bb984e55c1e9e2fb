// SPDX-License-Identifier: Apache-2.0
// GloveKit's hands as an XR Hands (com.unity.xr.hands 1.3+) subsystem provider, "GloveKit-Hands":
// apps that read XRHandSubsystem.leftHand/rightHand get the 26 joints of GloveKit's gloves.
// Documentation~/xr-hands.md. Compile-checked and driven under Mono against the XR Hands API
// surface (Tests~/XRHandsApiStub.cs, ctest unity_xrhands) with the real libglovekit; not run in
// Unity here.
//
// Joints: GloveKit's hand joints 0..25 are XR_EXT_hand_tracking's in OpenXR's order (palm 0,
// wrist 1, thumb metacarpal 2 ... little tip 25). XR Hands' XRHandJointID puts Invalid at 0, the
// wrist first (1) and the palm second (2), then the same order from the thumb metacarpal (3) to
// the little tip (26); its joint arrays are indexed by id - 1 (ToIndex). So palm and wrist swap
// places and every other joint is GloveKit's index + 1 as an id.
//
// Frames: each pose goes through UnityFrames (body frame, right-handed, -Z forward -> Unity,
// left-handed, +Z forward), then GloveKitHandsSettings.bodyInSession places the body frame in the
// session space. A joint's +Z then points along its bone to the tip and +Y out of the back of the
// hand, as XR Hands and OpenXR (after Unity's conversion) expect.
#if GLOVEKIT_XR_HANDS
using System;
using System.Threading.Tasks;
using Unity.Collections;
using UnityEngine;
using UnityEngine.XR.Hands;
using UnityEngine.XR.Hands.ProviderImplementation;

namespace GloveKit.Unity.XRHands {
  /// <summary>The XR Hands provider of GloveKit's gloves. Unity creates it through the
  /// "GloveKit-Hands" descriptor (GloveKitHands.StartSubsystem or the GloveKitHandsStarter
  /// component); Start opens the device of GloveKitHandsSettings.deviceUri, every update asks
  /// GloveKit for each hand's pose at the time the frame will be shown.</summary>
  // Preserve: Unity creates the provider by reflection from the descriptor's providerType, which
  // IL2CPP's code stripping cannot see.
  [UnityEngine.Scripting.Preserve]
  public sealed class GloveKitHandProvider : XRHandSubsystemProvider {
    /// <summary>The subsystem descriptor's id.</summary>
    public const string SubsystemId = "GloveKit-Hands";

    private static bool registered_;
    private LibraryScope library_;
    private Device device_;
    private Task<CalibrationReport> calibration_;
    private bool poseReady_;
    // A side whose pose request was refused with an error (its pose calibration is missing or
    // failed): not asked again until the next Start, so that the error is logged once.
    private readonly bool[] sideRefused_ = new bool[2];
    // (0, omega) as a quaternion (w, x, y, z), reused: updates run on Unity's main thread only.
    private readonly float[] omegaWxyz_ = new float[4];
    // Each side's pose and velocities, filled in place every update (Device.TryFillPoseAt reuses
    // their arrays), so that an update allocates nothing and never makes the GC run.
    private readonly HandPose[] poses_ = new HandPose[2];
    private readonly HandVelocity[] velocities_ = new HandVelocity[2];
    // The XR Hands id of each GloveKit hand joint, indexed by GloveKit.Joint (0..25).
    private static readonly XRHandJointID[] JointIds = BuildJointIds();

    /// <summary>The provider of the running subsystem, null when none runs.</summary>
    public static GloveKitHandProvider current { get; private set; }
    /// <summary>The open device (null before Start, after Stop or when the open failed), for what
    /// XR Hands has no word for: Recenter, gestures, stats. Do not dispose it.</summary>
    public Device device { get { return device_; } }
    /// <summary>What the provider is doing or why the hands are not tracked, for a status line.</summary>
    public string status { get; private set; }
    /// <summary>The time the last update asked GloveKit for, ns on the Library.NowNs clock.</summary>
    public long lastRequestedTimeNs { get; private set; }

    /// <summary>Registers the "GloveKit-Hands" descriptor (Unity calls it at SubsystemRegistration;
    /// a second call does nothing).</summary>
    [RuntimeInitializeOnLoadMethod(RuntimeInitializeLoadType.SubsystemRegistration)]
    public static void RegisterDescriptor() {
      if (registered_) return;
      registered_ = true;
      XRHandSubsystemDescriptor.Register(new XRHandSubsystemDescriptor.Cinfo {
        id = SubsystemId,
        providerType = typeof(GloveKitHandProvider),
      });
    }

    /// <summary>The XR Hands id of a GloveKit hand joint (Palm..LittleTip); the arm joints
    /// (Shoulder, Elbow) have none.</summary>
    public static XRHandJointID XRHandJointFor(Joint joint) {
      if (joint == Joint.Palm) return XRHandJointID.Palm;
      if (joint == Joint.Wrist) return XRHandJointID.Wrist;
      if (joint < Joint.ThumbMetacarpal || joint > Joint.LittleTip) {
        throw new ArgumentOutOfRangeException("joint", joint, "XR Hands has the 26 hand joints only");
      }
      // From the thumb metacarpal on both lists run in OpenXR's order; XR Hands' ids start at 1.
      return (XRHandJointID)((int)joint + 1);
    }

    private static XRHandJointID[] BuildJointIds() {
      var ids = new XRHandJointID[Constants.HandJointCount];
      for (int j = 0; j < ids.Length; ++j) ids[j] = XRHandJointFor((Joint)j);
      return ids;
    }

    public override void GetHandLayout(NativeArray<bool> handJointsInLayout) {
      // Every joint of XR_EXT_hand_tracking: GloveKit solves all 26 on both hands.
      for (int j = 0; j < JointIds.Length; ++j) handJointsInLayout[JointIds[j].ToIndex()] = true;
    }

    /// <summary>Opens the device and starts the pose calibration (or loads the stored one). A
    /// device that cannot be opened is logged and left closed: the hands are then not tracked.</summary>
    public override void Start() {
      current = this;
      if (device_ != null) return;
      poseReady_ = false;
      sideRefused_[0] = sideRefused_[1] = false;
      try {
        library_ = Library.Initialize();
        device_ = Device.Open(GloveKitHandsSettings.deviceUri);
        if (GloveKitHandsSettings.calibrateOnStart) {
          status = "pose calibration: hold the N-pose, then the forward pose";
          calibration_ = device_.CalibrateAsync(CalibrationKind.Pose,
                                                TimeSpan.FromSeconds(GloveKitHandsSettings.calibrationTimeoutS));
        } else if (device_.LoadCalibration() && HasPoseCalibration(device_)) {
          device_.Start();
          poseReady_ = true;
          status = "tracking";
        } else {
          // Poses need a pose calibration; without one every request would be refused.
          status = "no stored pose calibration (set calibrateOnStart, or calibrate and save with the GloveKit tools)";
          Debug.LogError("GloveKit XR Hands: " + status);
        }
      } catch (Exception e) {
        // GloveKitException (a bad URI, no glove), DllNotFoundException (no native plugin for
        // this platform): Unity's Start must not throw; the hands stay untracked.
        status = "cannot open " + GloveKitHandsSettings.deviceUri + ": " + e.Message;
        Debug.LogError("GloveKit XR Hands: " + status);
        Close();
      }
    }

    private static bool HasPoseCalibration(Device device) {
      foreach (Side side in device.Sides) {
        if (device.GetCalibrationInfo(side).HasPose == 0) return false;
      }
      return true;
    }

    /// <summary>Closes the device (no CPU is used while stopped); Start opens it again.</summary>
    public override void Stop() { Close(); }

    public override void Destroy() {
      Close();
      if (current == this) current = null;
    }

    private void Close() {
      if (device_ != null) {
        device_.Dispose();  // a running calibration then fails and ends on its worker thread
        device_ = null;
      }
      if (library_ != null) {
        library_.Dispose();
        library_ = null;
      }
      if (calibration_ != null) {
        // Observe its end (it fails once the device is gone), so that no unobserved exception is
        // reported later.
        calibration_.ContinueWith(t => t.Exception, TaskContinuationOptions.OnlyOnFaulted);
        calibration_ = null;
      }
      poseReady_ = false;
    }

    /// <summary>Both hands at the display time of the frame being prepared: now (Library.NowNs)
    /// plus GloveKitHandsSettings.displayLatencyS(updateType) plus extraDisplayLatencyMs, at most
    /// maxPredictionMs ahead.</summary>
    public override XRHandSubsystem.UpdateSuccessFlags TryUpdateHands(
        XRHandSubsystem.UpdateType updateType, ref Pose leftHandRootPose, NativeArray<XRHandJoint> leftHandJoints,
        ref Pose rightHandRootPose, NativeArray<XRHandJoint> rightHandJoints) {
      long tNs = 0;
      if (device_ != null) {
        double aheadS = GloveKitHandsSettings.displayLatencyS(updateType) + GloveKitHandsSettings.extraDisplayLatencyMs * 1e-3;
        aheadS = Math.Max(0.0, Math.Min(aheadS, GloveKitHandsSettings.maxPredictionMs * 1e-3));
        tNs = Library.NowNs + (long)(aheadS * 1e9);
      }
      return TryUpdateHandsAt(tNs, ref leftHandRootPose, leftHandJoints, ref rightHandRootPose, rightHandJoints);
    }

    /// <summary>As TryUpdateHands, for a caller that knows the display time itself: both hands at
    /// <paramref name="tNs"/> on the Library.NowNs clock. A hand without a pose for that time
    /// (no such glove, no pose calibration yet, the stream late or stopped: docs/pose.md) has
    /// every joint's tracking state None and its flags left out, so XR Hands reports it not
    /// tracked; no older pose is passed off as current.</summary>
    public XRHandSubsystem.UpdateSuccessFlags TryUpdateHandsAt(
        long tNs, ref Pose leftHandRootPose, NativeArray<XRHandJoint> leftHandJoints, ref Pose rightHandRootPose,
        NativeArray<XRHandJoint> rightHandJoints) {
      lastRequestedTimeNs = tNs;
      bool ready = PoseReady();
      var flags = XRHandSubsystem.UpdateSuccessFlags.None;
      flags |= UpdateHand(ready, Side.Left, tNs, ref leftHandRootPose, leftHandJoints,
                          XRHandSubsystem.UpdateSuccessFlags.LeftHandRootPose, XRHandSubsystem.UpdateSuccessFlags.LeftHandJoints);
      flags |= UpdateHand(ready, Side.Right, tNs, ref rightHandRootPose, rightHandJoints,
                          XRHandSubsystem.UpdateSuccessFlags.RightHandRootPose, XRHandSubsystem.UpdateSuccessFlags.RightHandJoints);
      return flags;
    }

    /// <summary>Whether poses can be asked for: the device is open and pose-calibrated.</summary>
    private bool PoseReady() {
      if (device_ == null) return false;
      if (calibration_ != null && calibration_.IsCompleted) {
        if (calibration_.IsFaulted) {
          Exception e = calibration_.Exception.InnerException ?? calibration_.Exception;
          status = "pose calibration failed: " + e.Message;
          Debug.LogError("GloveKit XR Hands: " + status);
        } else {
          poseReady_ = true;
          status = "tracking";
        }
        calibration_ = null;
      }
      return poseReady_;
    }

    private XRHandSubsystem.UpdateSuccessFlags UpdateHand(
        bool ready, Side side, long tNs, ref Pose rootPose, NativeArray<XRHandJoint> joints,
        XRHandSubsystem.UpdateSuccessFlags rootFlag, XRHandSubsystem.UpdateSuccessFlags jointsFlag) {
      Handedness handedness = side == Side.Left ? Handedness.Left : Handedness.Right;
      bool got = false;
      if (ready && !sideRefused_[(int)side] && device_.HasSide(side)) {
        try {
          got = device_.TryFillPoseAt(side, tNs, ref poses_[(int)side], ref velocities_[(int)side]);
        } catch (GloveKitException e) {
          // This side has no pose calibration (ErrorBadState, e.g. its part of the calibration
          // failed): say so once, not on every frame; the other side goes on.
          sideRefused_[(int)side] = true;
          status = side + " hand: " + e.Message;
          Debug.LogError("GloveKit XR Hands: " + status);
        }
      }
      if (!got) {
        for (int j = 0; j < JointIds.Length; ++j) {
          joints[JointIds[j].ToIndex()] = XRHandProviderUtility.CreateJoint(
              handedness, XRHandJointTrackingState.None, JointIds[j], Pose.identity);
        }
        return XRHandSubsystem.UpdateSuccessFlags.None;
      }

      HandPose pose = poses_[(int)side];  // a copy of the struct: the same arrays
      HandVelocity velocity = velocities_[(int)side];
      UQuaternion qSessionFromBody = FromUnity(GloveKitHandsSettings.bodyInSession.rotation);
      UVector3 pBodyInSession = FromUnity(GloveKitHandsSettings.bodyInSession.position);
      for (int j = 0; j < JointIds.Length; ++j) {
        JointPose jp = pose.Joints[j];
        JointVelocity jv = velocity.Joints[j];
        var state = XRHandJointTrackingState.None;
        Pose p = Pose.identity;
        var linear = new Vector3();
        var angular = new Vector3();
        if (jp.Valid != 0) {
          state = XRHandJointTrackingState.Pose | XRHandJointTrackingState.Radius;
          p = SessionPose(jp, qSessionFromBody, pBodyInSession);
          if (jv.Valid != 0) {
            state |= XRHandJointTrackingState.LinearVelocity | XRHandJointTrackingState.AngularVelocity;
            // A velocity maps as a displacement; an angular velocity (a pseudovector) as a
            // rotation's axis, i.e. as the vector part of the quaternion (0, omega).
            linear = ToUnity(qSessionFromBody * UnityFrames.PositionFromBody(jv.LinearMS));
            omegaWxyz_[1] = jv.AngularRadS[0];
            omegaWxyz_[2] = jv.AngularRadS[1];
            omegaWxyz_[3] = jv.AngularRadS[2];
            UQuaternion omega = UnityFrames.RotationFromBody(omegaWxyz_);
            angular = ToUnity(qSessionFromBody * new UVector3(omega.x, omega.y, omega.z));
          }
        }
        joints[JointIds[j].ToIndex()] = XRHandProviderUtility.CreateJoint(handedness, state, JointIds[j], p, jp.RadiusM,
                                                                           linear, angular);
      }
      var flags = jointsFlag;
      JointPose wrist = pose.Joints[(int)Joint.Wrist];
      if (wrist.Valid != 0) {
        // XR Hands' root pose: at the wrist, forward along the fingers (the wrist joint's +Z).
        rootPose = SessionPose(wrist, qSessionFromBody, pBodyInSession);
        flags |= rootFlag;
      }
      return flags;
    }

    private static Pose SessionPose(JointPose joint, UQuaternion qSessionFromBody, UVector3 pBodyInSession) {
      UVector3 p = qSessionFromBody * UnityFrames.PositionFromBody(joint.PositionM);
      UQuaternion q = qSessionFromBody * UnityFrames.RotationFromBody(joint.Orientation);
      return new Pose(new Vector3(p.x + pBodyInSession.x, p.y + pBodyInSession.y, p.z + pBodyInSession.z),
                      new Quaternion(q.x, q.y, q.z, q.w));
    }

    private static UQuaternion FromUnity(Quaternion q) { return new UQuaternion(q.x, q.y, q.z, q.w); }
    private static UVector3 FromUnity(Vector3 v) { return new UVector3(v.x, v.y, v.z); }
    private static Vector3 ToUnity(UVector3 v) { return new Vector3(v.x, v.y, v.z); }
  }
}
#endif
