// SPDX-License-Identifier: Apache-2.0
// The garbage-free pose and frame path (issue 23): Device.TryFillPoseAt, TryFillLatestPose,
// TryFillNextPose, TryFillLatestFrame and TryFillNextFrame, which XR apps and 1 kHz readers call
// for every frame.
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
// structs (HandPose, JointPose, HandVelocity, JointVelocity, Frame, UnitSample), which tests/AbiTests.cs checks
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

    internal static readonly int FrameSize = Marshal.SizeOf(typeof(Frame));
    internal static readonly int FrameStructSize = Offset(typeof(Frame), "StructSize");
    internal static readonly int FrameSide = Offset(typeof(Frame), "Side");
    internal static readonly int FrameIndex = Offset(typeof(Frame), "Index");
    internal static readonly int FrameSequence = Offset(typeof(Frame), "Sequence");
    internal static readonly int FrameUnitCount = Offset(typeof(Frame), "UnitCount");
    internal static readonly int FrameDeviceTimeUs = Offset(typeof(Frame), "DeviceTimeUs");
    internal static readonly int FrameTNs = Offset(typeof(Frame), "TNs");
    internal static readonly int FrameReceivedNs = Offset(typeof(Frame), "ReceivedNs");
    internal static readonly int FrameUnits = Offset(typeof(Frame), "Units");

    // gk_unit_sample: 4-byte words too.
    internal static readonly int UnitWords = Words(Marshal.SizeOf(typeof(UnitSample)));
    internal static readonly int UnitAccel = Words(Offset(typeof(UnitSample), "AccelMS2"));
    internal static readonly int UnitGyro = Words(Offset(typeof(UnitSample), "GyroRadS"));
    internal static readonly int UnitMag = Words(Offset(typeof(UnitSample), "MagUT"));
    internal static readonly int UnitFlags = Words(Offset(typeof(UnitSample), "Flags"));
    internal static readonly int UnitQuaternion = Words(Offset(typeof(UnitSample), "QWorldFromImu"));

    private static int Offset(Type t, string field) { return Marshal.OffsetOf(t, field).ToInt32(); }

    private static int Words(int bytes) {
      // Our own invariant (the C structs hold only 4-byte fields), not an input check.
      if (bytes % 4 != 0) throw new InvalidOperationException("joint struct field not on a 4-byte word: " + bytes);
      return bytes / 4;
    }
  }

  /// <summary>A gk_hand_pose, a gk_hand_velocity and a gk_frame in native memory, one set per
  /// thread (so that concurrent callers need no lock), and the scratch words their joints and
  /// units are decoded from. Its memory is freed when the thread's buffer is collected.</summary>
  internal sealed class PoseBuffer {
    [ThreadStatic] private static PoseBuffer current_;

    internal readonly IntPtr Pose;
    internal readonly IntPtr Velocity;
    internal readonly IntPtr Frame;
    // The joints block of either struct as floats and as 32-bit integers (the Valid words).
    private readonly float[] floats_;
    private readonly int[] ints_;

    /// <summary>The calling thread's buffer, with every struct_size field set.</summary>
    internal static PoseBuffer ForThisThread() {
      PoseBuffer b = current_;
      if (b == null) current_ = b = new PoseBuffer();
      Marshal.WriteInt32(b.Pose, PoseLayout.PoseStructSize, PoseLayout.PoseSize);
      Marshal.WriteInt32(b.Velocity, PoseLayout.VelocityStructSize, PoseLayout.VelocitySize);
      Marshal.WriteInt32(b.Frame, PoseLayout.FrameStructSize, PoseLayout.FrameSize);
      return b;
    }

    private PoseBuffer() {
      int words = Math.Max(Constants.JointCount * Math.Max(PoseLayout.JointWords, PoseLayout.JointVelocityWords),
                           Constants.UnitsPerSide * PoseLayout.UnitWords);
      floats_ = new float[words];
      ints_ = new int[words];
      // One block for the three structs, each at a multiple of 16 bytes (their alignment is 8).
      int velocityAt = Align16(PoseLayout.PoseSize);
      int frameAt = velocityAt + Align16(PoseLayout.VelocitySize);
      block_ = Marshal.AllocHGlobal(frameAt + PoseLayout.FrameSize);
      Pose = block_;
      Velocity = block_ + velocityAt;
      Frame = block_ + frameAt;
    }

    private readonly IntPtr block_;

    private static int Align16(int bytes) { return (bytes + 15) & ~15; }

    ~PoseBuffer() { Marshal.FreeHGlobal(block_); }

    private static uint U32(IntPtr p, int offset) { return (uint)Marshal.ReadInt32(p, offset); }

    private static T[] Sized<T>(T[] a, int length) { return a != null && a.Length == length ? a : new T[length]; }

    private void LoadWords(IntPtr block, int count) {
      Marshal.Copy(block, floats_, 0, count);
      Marshal.Copy(block, ints_, 0, count);
    }

    /// <summary>Copies the gk_hand_pose at <paramref name="p"/> (<see cref="Pose"/> after a call,
    /// or a callback's) into <paramref name="pose"/>, reusing its arrays (allocated only when
    /// null or of the wrong length).</summary>
    internal void CopyPose(IntPtr p, ref HandPose pose) {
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
        Words3(w + PoseLayout.JointPosition, position);
        Words4(w + PoseLayout.JointOrientation, orientation);
        pose.Joints[j].RadiusM = floats_[w + PoseLayout.JointRadius];
        pose.Joints[j].Valid = (uint)ints_[w + PoseLayout.JointValid];
      }
    }

    /// <summary>Copies the gk_hand_velocity at <paramref name="v"/> into
    /// <paramref name="velocity"/>, reusing its arrays as <see cref="CopyPose"/> does.</summary>
    internal void CopyVelocity(IntPtr v, ref HandVelocity velocity) {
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
        Words3(w + PoseLayout.JointLinear, linear);
        Words3(w + PoseLayout.JointAngular, angular);
        velocity.Joints[j].Valid = (uint)ints_[w + PoseLayout.JointVelocityValid];
      }
    }

    /// <summary>Copies the gk_frame at <paramref name="f"/> into <paramref name="frame"/>, reusing
    /// its arrays as <see cref="CopyPose"/> does.</summary>
    internal void CopyFrame(IntPtr f, ref Frame frame) {
      frame.StructSize = (uint)PoseLayout.FrameSize;
      frame.Side = (Side)Marshal.ReadInt32(f, PoseLayout.FrameSide);
      frame.Index = (ulong)Marshal.ReadInt64(f, PoseLayout.FrameIndex);
      frame.Sequence = U32(f, PoseLayout.FrameSequence);
      frame.UnitCount = U32(f, PoseLayout.FrameUnitCount);
      frame.DeviceTimeUs = Marshal.ReadInt64(f, PoseLayout.FrameDeviceTimeUs);
      frame.TNs = Marshal.ReadInt64(f, PoseLayout.FrameTNs);
      frame.ReceivedNs = Marshal.ReadInt64(f, PoseLayout.FrameReceivedNs);

      frame.Units = Sized(frame.Units, Constants.UnitsPerSide);
      LoadWords(f + PoseLayout.FrameUnits, Constants.UnitsPerSide * PoseLayout.UnitWords);
      for (int u = 0; u < Constants.UnitsPerSide; ++u) {
        int w = u * PoseLayout.UnitWords;
        float[] accel = frame.Units[u].AccelMS2 = Sized(frame.Units[u].AccelMS2, 3);
        float[] gyro = frame.Units[u].GyroRadS = Sized(frame.Units[u].GyroRadS, 3);
        float[] mag = frame.Units[u].MagUT = Sized(frame.Units[u].MagUT, 3);
        float[] q = frame.Units[u].QWorldFromImu = Sized(frame.Units[u].QWorldFromImu, 4);
        Words3(w + PoseLayout.UnitAccel, accel);
        Words3(w + PoseLayout.UnitGyro, gyro);
        Words3(w + PoseLayout.UnitMag, mag);
        Words4(w + PoseLayout.UnitQuaternion, q);
        frame.Units[u].Flags = (uint)ints_[w + PoseLayout.UnitFlags];
      }
    }

    /// <summary>A vector (3 words) or a quaternion (4) from word <paramref name="w"/> of the
    /// scratch words into the caller's array; a loop-free copy, as this runs for every joint and
    /// unit of every frame.</summary>
    private void Words3(int w, float[] to) {
      to[0] = floats_[w];
      to[1] = floats_[w + 1];
      to[2] = floats_[w + 2];
    }

    private void Words4(int w, float[] to) {
      Words3(w, to);
      to[3] = floats_[w + 3];
    }
  }
}
