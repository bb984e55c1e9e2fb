// SPDX-License-Identifier: Apache-2.0
// The garbage-free pose path (issue 23): Device.TryFillPoseAt, TryFillLatestPose and
// TryFillNextPose, which XR apps call every frame.
//
// HandPose and HandVelocity hold managed arrays (ByValArray), so passing them `ref` makes the
// marshaller allocate a native copy and then new arrays for every joint on the way back: about
// 14 KB of garbage and 60-100 us per gk_device_get_pose_at call on Mono. Here the library writes
// into native memory owned by the calling thread (a blittable IntPtr argument: nothing is
// marshalled), and the result is copied into the arrays of the caller's HandPose/HandVelocity,
// which are allocated only when missing. The binding stays safe code (Unity's GloveKit.Runtime
// does not allow unsafe code).
//
// One truth for the layout: every offset used here is Marshal.OffsetOf/SizeOf of the public
// structs (HandPose, JointPose, HandVelocity, JointVelocity), which tests/AbiTests.cs checks
// against the C compiler's offsetof/sizeof.
using System;
using System.Runtime.InteropServices;

namespace GloveKit {
  /// <summary>Byte offsets of the fields that <see cref="PoseBuffer"/> reads, from the public
  /// structs' marshalled layout (the C layout, checked by the ABI tests).</summary>
  internal static class PoseLayout {
    internal static readonly int PoseSize = Marshal.SizeOf(typeof(HandPose));
    internal static readonly int PoseStructSize = Offset(typeof(HandPose), "StructSize");
    internal static readonly int PoseSide = Offset(typeof(HandPose), "Side");
    internal static readonly int PoseIndex = Offset(typeof(HandPose), "Index");
    internal static readonly int PoseTNs = Offset(typeof(HandPose), "TNs");
    internal static readonly int PoseDeviceTimeUs = Offset(typeof(HandPose), "DeviceTimeUs");
    internal static readonly int PoseFlags = Offset(typeof(HandPose), "Flags");
    internal static readonly int PoseMeasuredUnits = Offset(typeof(HandPose), "MeasuredUnits");
    internal static readonly int PoseDofValid = Offset(typeof(HandPose), "DofValid");
    internal static readonly int PoseDofAtLimit = Offset(typeof(HandPose), "DofAtLimit");
    internal static readonly int PoseJointAngles = Offset(typeof(HandPose), "JointAnglesRad");
    internal static readonly int PoseJoints = Offset(typeof(HandPose), "Joints");
    internal static readonly int PoseDofBeyondLimit = Offset(typeof(HandPose), "DofBeyondLimit");

    // gk_joint_pose and gk_joint_velocity are all 4-byte words (float, uint32_t): read by word.
    internal static readonly int JointWords = Words(Marshal.SizeOf(typeof(JointPose)));
    internal static readonly int JointPosition = Words(Offset(typeof(JointPose), "PositionM"));
    internal static readonly int JointOrientation = Words(Offset(typeof(JointPose), "Orientation"));
    internal static readonly int JointRadius = Words(Offset(typeof(JointPose), "RadiusM"));
    internal static readonly int JointValid = Words(Offset(typeof(JointPose), "Valid"));

    internal static readonly int VelocitySize = Marshal.SizeOf(typeof(HandVelocity));
    internal static readonly int VelocityStructSize = Offset(typeof(HandVelocity), "StructSize");
    internal static readonly int VelocitySide = Offset(typeof(HandVelocity), "Side");
    internal static readonly int VelocityTNs = Offset(typeof(HandVelocity), "TNs");
    internal static readonly int VelocityFrameTNs = Offset(typeof(HandVelocity), "FrameTNs");
    internal static readonly int VelocityPredictionNs = Offset(typeof(HandVelocity), "PredictionNs");
    internal static readonly int VelocityJoints = Offset(typeof(HandVelocity), "Joints");

    internal static readonly int JointVelocityWords = Words(Marshal.SizeOf(typeof(JointVelocity)));
    internal static readonly int JointLinear = Words(Offset(typeof(JointVelocity), "LinearMS"));
    internal static readonly int JointAngular = Words(Offset(typeof(JointVelocity), "AngularRadS"));
    internal static readonly int JointVelocityValid = Words(Offset(typeof(JointVelocity), "Valid"));

    private static int Offset(Type t, string field) { return Marshal.OffsetOf(t, field).ToInt32(); }

    private static int Words(int bytes) {
      // Our own invariant (the C structs hold only 4-byte fields), not an input check.
      if (bytes % 4 != 0) throw new InvalidOperationException("joint struct field not on a 4-byte word: " + bytes);
      return bytes / 4;
    }
  }

  /// <summary>A gk_hand_pose and a gk_hand_velocity in native memory, one per thread (so that
  /// concurrent callers need no lock), and the scratch words their joints are decoded from. Its
  /// memory is freed when the thread's buffer is collected.</summary>
  internal sealed class PoseBuffer {
    [ThreadStatic] private static PoseBuffer current_;

    internal readonly IntPtr Pose;
    internal readonly IntPtr Velocity;
    // The joints block of either struct as floats and as 32-bit integers (the Valid words).
    private readonly float[] floats_;
    private readonly int[] ints_;

    /// <summary>The calling thread's buffer, with both struct_size fields set.</summary>
    internal static PoseBuffer ForThisThread() {
      PoseBuffer b = current_;
      if (b == null) current_ = b = new PoseBuffer();
      Marshal.WriteInt32(b.Pose, PoseLayout.PoseStructSize, PoseLayout.PoseSize);
      Marshal.WriteInt32(b.Velocity, PoseLayout.VelocityStructSize, PoseLayout.VelocitySize);
      return b;
    }

    private PoseBuffer() {
      int words = Math.Max(Constants.JointCount * PoseLayout.JointWords,
                           Constants.JointCount * PoseLayout.JointVelocityWords);
      floats_ = new float[words];
      ints_ = new int[words];
      Pose = Marshal.AllocHGlobal(PoseLayout.PoseSize);
      try {
        Velocity = Marshal.AllocHGlobal(PoseLayout.VelocitySize);
      } catch {
        Marshal.FreeHGlobal(Pose);
        throw;
      }
    }

    ~PoseBuffer() {
      Marshal.FreeHGlobal(Pose);
      Marshal.FreeHGlobal(Velocity);
    }

    private static uint U32(IntPtr p, int offset) { return (uint)Marshal.ReadInt32(p, offset); }

    private static T[] Sized<T>(T[] a, int length) { return a != null && a.Length == length ? a : new T[length]; }

    private void LoadWords(IntPtr block, int count) {
      Marshal.Copy(block, floats_, 0, count);
      Marshal.Copy(block, ints_, 0, count);
    }

    /// <summary>Copies the pose the library wrote into <paramref name="pose"/>, reusing its
    /// arrays (allocated only when null or of the wrong length).</summary>
    internal void CopyPoseTo(ref HandPose pose) {
      IntPtr p = Pose;
      pose.StructSize = (uint)PoseLayout.PoseSize;
      pose.Side = (Side)Marshal.ReadInt32(p, PoseLayout.PoseSide);
      pose.Index = (ulong)Marshal.ReadInt64(p, PoseLayout.PoseIndex);
      pose.TNs = Marshal.ReadInt64(p, PoseLayout.PoseTNs);
      pose.DeviceTimeUs = Marshal.ReadInt64(p, PoseLayout.PoseDeviceTimeUs);
      pose.Flags = U32(p, PoseLayout.PoseFlags);
      pose.MeasuredUnits = U32(p, PoseLayout.PoseMeasuredUnits);
      pose.DofValid = U32(p, PoseLayout.PoseDofValid);
      pose.DofAtLimit = U32(p, PoseLayout.PoseDofAtLimit);
      pose.DofBeyondLimit = U32(p, PoseLayout.PoseDofBeyondLimit);
      pose.JointAnglesRad = Sized(pose.JointAnglesRad, Constants.DofCount);
      Marshal.Copy(p + PoseLayout.PoseJointAngles, pose.JointAnglesRad, 0, Constants.DofCount);

      pose.Joints = Sized(pose.Joints, Constants.JointCount);
      LoadWords(p + PoseLayout.PoseJoints, Constants.JointCount * PoseLayout.JointWords);
      for (int j = 0; j < Constants.JointCount; ++j) {
        int w = j * PoseLayout.JointWords;
        float[] position = pose.Joints[j].PositionM = Sized(pose.Joints[j].PositionM, 3);
        float[] orientation = pose.Joints[j].Orientation = Sized(pose.Joints[j].Orientation, 4);
        int pw = w + PoseLayout.JointPosition;
        position[0] = floats_[pw];
        position[1] = floats_[pw + 1];
        position[2] = floats_[pw + 2];
        int ow = w + PoseLayout.JointOrientation;
        orientation[0] = floats_[ow];
        orientation[1] = floats_[ow + 1];
        orientation[2] = floats_[ow + 2];
        orientation[3] = floats_[ow + 3];
        pose.Joints[j].RadiusM = floats_[w + PoseLayout.JointRadius];
        pose.Joints[j].Valid = (uint)ints_[w + PoseLayout.JointValid];
      }
    }

    /// <summary>Copies the velocities the library wrote into <paramref name="velocity"/>,
    /// reusing its arrays as <see cref="CopyPoseTo"/> does.</summary>
    internal void CopyVelocityTo(ref HandVelocity velocity) {
      IntPtr v = Velocity;
      velocity.StructSize = (uint)PoseLayout.VelocitySize;
      velocity.Side = (Side)Marshal.ReadInt32(v, PoseLayout.VelocitySide);
      velocity.TNs = Marshal.ReadInt64(v, PoseLayout.VelocityTNs);
      velocity.FrameTNs = Sized(velocity.FrameTNs, 2);
      velocity.FrameTNs[0] = Marshal.ReadInt64(v, PoseLayout.VelocityFrameTNs);
      velocity.FrameTNs[1] = Marshal.ReadInt64(v, PoseLayout.VelocityFrameTNs + 8);
      velocity.PredictionNs = Marshal.ReadInt64(v, PoseLayout.VelocityPredictionNs);

      velocity.Joints = Sized(velocity.Joints, Constants.JointCount);
      LoadWords(v + PoseLayout.VelocityJoints, Constants.JointCount * PoseLayout.JointVelocityWords);
      for (int j = 0; j < Constants.JointCount; ++j) {
        int w = j * PoseLayout.JointVelocityWords;
        float[] linear = velocity.Joints[j].LinearMS = Sized(velocity.Joints[j].LinearMS, 3);
        float[] angular = velocity.Joints[j].AngularRadS = Sized(velocity.Joints[j].AngularRadS, 3);
        int lw = w + PoseLayout.JointLinear;
        linear[0] = floats_[lw];
        linear[1] = floats_[lw + 1];
        linear[2] = floats_[lw + 2];
        int aw = w + PoseLayout.JointAngular;
        angular[0] = floats_[aw];
        angular[1] = floats_[aw + 1];
        angular[2] = floats_[aw + 2];
        velocity.Joints[j].Valid = (uint)ints_[w + PoseLayout.JointVelocityValid];
      }
    }
  }
}
