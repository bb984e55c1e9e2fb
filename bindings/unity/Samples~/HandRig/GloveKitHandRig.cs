// SPDX-License-Identifier: Apache-2.0
// Drives the arm and finger bones of a humanoid Animator from GloveKit's solved poses.
//
// Put it on the GameObject of a humanoid Animator whose rig stands in its T-pose when the component
// is enabled (most imported humanoids do before their first animation frame). On enable it opens
// the device, runs a pose calibration (the wearer holds the N-pose, then the forward pose, about
// 2 s each; sim:// plays both by itself) and from then on sets each driven bone's rotation every
// LateUpdate (after the Animator), from the latest pose of its side.
//
// The frame change and the retargeting are GloveKit.Unity.UnityFrames (plain C#, tested under
// Mono): body-frame joint rotations become Unity rotations in the rig root's frame (the body frame
// faces the root's +Z), and each bone keeps the offset between its T-pose rest and the T-pose
// joint rotation.
using System;
using System.Threading.Tasks;
using GloveKit;
using GloveKit.Unity;
using UnityEngine;

namespace GloveKit.Samples {
  [RequireComponent(typeof(Animator))]
  public sealed class GloveKitHandRig : MonoBehaviour {
    [Tooltip("The device: auto:// (the local GloveKit service if one runs, else sim://), sim:// " +
             "(the simulated gloves), service://, serial://PORT, hid://, replay://FILE.gkrec")]
    public string deviceUri = "auto://";
    [Tooltip("Run a pose calibration on enable; off: use the stored one (Device.LoadCalibration).")]
    public bool calibrateOnEnable = true;
    public bool driveLeft = true;
    public bool driveRight = true;
    [Tooltip("Re-centre (docs/calibration.md): the wearer faces forward, arms hanging, still 1 s. " +
             "None: only through Recenter().")]
    public KeyCode recenterKey = KeyCode.R;
    [Tooltip("Drive the bones with the pose at this frame's expected display time " +
             "(Device.TryGetPoseAt, docs/pose.md): interpolated or predicted up to 50 ms. Off: the " +
             "latest solved pose.")]
    public bool predictToDisplayTime = true;
    [Tooltip("Added to the one frame Unity takes from LateUpdate to the display, ms (a headset's " +
             "compositor, a slow monitor).")]
    [Range(0f, 50f)] public float extraDisplayLatencyMs = 0f;

    [Header("Read only")]
    public string status = "";
    [Range(0f, 1f)] public float calibrationProgress;

    private LibraryScope library_;
    private Device device_;
    private Task<CalibrationReport> calibration_;
    private Task<float> recenter_;
    private Animator animator_;
    // [side][driven joint]: the bone and the offset from its joint rotation to its rotation.
    private readonly Transform[][] bones_ = new Transform[2][];
    private readonly Quaternion[][] offsets_ = new Quaternion[2][];
    private readonly ulong[] lastIndex_ = new ulong[2];
    private readonly HandPose[] poses_ = new HandPose[2];
    private readonly object progressLock_ = new object();
    private float progress_;

    private sealed class ProgressSink : IProgress<CalibrationStatus> {
      private readonly GloveKitHandRig rig_;
      public ProgressSink(GloveKitHandRig rig) { rig_ = rig; }
      public void Report(CalibrationStatus value) {  // on the calibration's worker thread
        lock (rig_.progressLock_) rig_.progress_ = value.Progress;
      }
    }

    private static Quaternion ToUnity(UQuaternion q) { return new Quaternion(q.x, q.y, q.z, q.w); }
    private static UQuaternion FromUnity(Quaternion q) { return new UQuaternion(q.x, q.y, q.z, q.w); }

    private void OnEnable() {
      animator_ = GetComponent<Animator>();
      if (animator_.avatar == null || !animator_.isHuman) {
        status = "needs a humanoid Animator";
        enabled = false;
        return;
      }
      foreach (Side side in new[] { Side.Left, Side.Right }) {
        int s = (int)side;
        bones_[s] = new Transform[UnityFrames.DrivenJoints.Length];
        offsets_[s] = new Quaternion[UnityFrames.DrivenJoints.Length];
        for (int j = 0; j < UnityFrames.DrivenJoints.Length; ++j) {
          var bone = (HumanBodyBones)Enum.Parse(typeof(HumanBodyBones), UnityFrames.HumanBoneName(side, UnityFrames.DrivenJoints[j]));
          Transform t = animator_.GetBoneTransform(bone);  // null for bones the rig lacks
          bones_[s][j] = t;
          if (t != null) {
            Quaternion restInRoot = Quaternion.Inverse(transform.rotation) * t.rotation;
            offsets_[s][j] = ToUnity(UnityFrames.BoneOffset(side, FromUnity(restInRoot)));
          }
        }
      }
      try {
        library_ = Library.Initialize();
        device_ = Device.Open(deviceUri);
        if (device_.Uri.StartsWith("service://", StringComparison.Ordinal)) {
          Debug.Log("GloveKit: using the GloveKit service at " + device_.Uri);
        }
        if (calibrateOnEnable) {
          status = "pose calibration: hold the N-pose, then the forward pose";
          calibration_ = device_.CalibrateAsync(CalibrationKind.Pose, TimeSpan.FromSeconds(120), new ProgressSink(this));
        } else {
          device_.LoadCalibration();
          device_.Start();
          status = "streaming";
        }
      } catch (GloveKitException e) {
        status = e.Message;
        Debug.LogError("GloveKit: " + e.Message);
        Close();
        enabled = false;
      }
    }

    private void LateUpdate() {
      if (device_ == null) return;
      lock (progressLock_) calibrationProgress = progress_;
      if (calibration_ != null) {
        if (!calibration_.IsCompleted) return;
        if (calibration_.IsFaulted) {
          status = calibration_.Exception.InnerException.Message;
          Debug.LogError("GloveKit: " + status);
          calibration_ = null;
          return;
        }
        status = "streaming";
        calibration_ = null;
      }
      if (recenterKey != KeyCode.None && Input.GetKeyDown(recenterKey)) Recenter();
      if (recenter_ != null && recenter_.IsCompleted) {
        status = recenter_.IsFaulted ? recenter_.Exception.InnerException.Message
                                     : string.Format("re-centred: forward turned {0:F1} deg",
                                                     recenter_.Result * Mathf.Rad2Deg);
        recenter_ = null;
      }
      if (driveLeft) Drive(Side.Left);
      if (driveRight) Drive(Side.Right);
    }

    /// <summary>Re-centres on a worker thread (Device.Recenter blocks for the wearer's still
    /// second); the outcome shows in <see cref="status"/>. Ignored while one runs.</summary>
    public void Recenter() {
      if (device_ == null || recenter_ != null) return;
      status = "re-centring: face forward, arms hanging, hold still";
      Device device = device_;
      recenter_ = Task.Run(() => device.Recenter());
    }

    /// <summary>When the frame rendered now reaches the display, on the GloveKit clock
    /// (Library.NowNs): Unity shows it about one frame after LateUpdate, plus what the display
    /// adds. At most the library's prediction limit ahead.</summary>
    private long DisplayTimeNs() {
      double aheadS = Math.Max(0.0, (double)Time.smoothDeltaTime + extraDisplayLatencyMs * 1e-3);
      long aheadNs = (long)(Math.Min(aheadS, Constants.PosePredictionLimitNs * 1e-9) * 1e9);
      return Library.NowNs + aheadNs;
    }

    private void Drive(Side side) {
      if (!device_.HasSide(side)) return;
      // Filled in place (TryFill* reuse its arrays): a frame allocates nothing.
      try {
        if (predictToDisplayTime) {
          // False: no pose is known for that time (the stream is late or stopped): the bones keep
          // the last pose shown rather than a stale one passed off as current.
          if (!device_.TryFillPoseAt(side, DisplayTimeNs(), ref poses_[(int)side])) return;
        } else if (!device_.TryFillLatestPose(side, ref poses_[(int)side]) ||
                   poses_[(int)side].Index == lastIndex_[(int)side]) {
          return;
        }
      } catch (GloveKitException) {
        return;  // no pose calibration (yet): nothing to show
      }
      HandPose pose = poses_[(int)side];  // a copy of the struct: the same arrays
      lastIndex_[(int)side] = pose.Index;
      Quaternion root = transform.rotation;
      for (int j = 0; j < UnityFrames.DrivenJoints.Length; ++j) {
        Transform bone = bones_[(int)side][j];
        JointPose joint = pose.Joints[(int)UnityFrames.DrivenJoints[j]];
        if (bone == null || joint.Valid == 0) continue;
        UQuaternion jointInRoot = UnityFrames.RotationFromBody(joint.Orientation);
        bone.rotation = root * ToUnity(UnityFrames.BoneRotation(jointInRoot, FromUnity(offsets_[(int)side][j])));
      }
    }

    private void OnDisable() { Close(); }

    private void Close() {
      if (device_ != null) {
        device_.Dispose();  // stops the streams; a running Calibrate then fails and ends
        device_ = null;
      }
      if (library_ != null) {
        library_.Dispose();
        library_ = null;
      }
    }
  }
}
