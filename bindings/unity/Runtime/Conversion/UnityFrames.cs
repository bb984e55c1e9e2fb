// SPDX-License-Identifier: Apache-2.0
// From GloveKit's body frame into Unity's, in plain C# (no UnityEngine): tested under Mono
// (Tests~/UnityFramesTests.cs), used by the sample component through UnityEngine's own types.
//
// The body frame (docs/frames.md, glovekit.h "pose"): origin midway between the shoulders, +X to
// the user's right, +Y up, -Z forward, metres, right-handed. Quaternions (w, x, y, z), Hamilton.
// Unity: +X right, +Y up, +Z forward, metres, left-handed; Quaternion stores (x, y, z, w).
//
// The change of frame is the reflection M = diag(1, 1, -1): forward is -Z in one and +Z in the
// other, the other axes agree. A point maps as p' = M p. A rotation maps as R' = M R M, which for
// the quaternion (w, x, y, z) is (w, -x, -y, z): the axis is a pseudovector (it flips with the
// handedness, -M a), and Unity's left-handed rotation sense undoes the angle's sign. Both maps
// preserve composition (M M = I), so q_a_from_c = q_a_from_b * q_b_from_c holds on either side.
using System;

namespace GloveKit.Unity {
  /// <summary>A Unity-convention vector, metres (UnityEngine.Vector3 without the dependency).</summary>
  public struct UVector3 {
    public float x, y, z;
    public UVector3(float x, float y, float z) {
      this.x = x;
      this.y = y;
      this.z = z;
    }
    public static readonly UVector3 Right = new UVector3(1, 0, 0);
    public static readonly UVector3 Up = new UVector3(0, 1, 0);
    public static readonly UVector3 Forward = new UVector3(0, 0, 1);
    public static UVector3 operator -(UVector3 a) { return new UVector3(-a.x, -a.y, -a.z); }
    public static UVector3 operator -(UVector3 a, UVector3 b) { return new UVector3(a.x - b.x, a.y - b.y, a.z - b.z); }
    public static UVector3 operator *(UVector3 a, float s) { return new UVector3(a.x * s, a.y * s, a.z * s); }
    public float Magnitude { get { return (float)Math.Sqrt(x * x + y * y + z * z); } }
    public UVector3 Normalized { get { float m = Magnitude; return new UVector3(x / m, y / m, z / m); } }
    /// <summary>The same formula as UnityEngine.Vector3.Cross (in a left-handed frame,
    /// Cross(Right, Up) is Forward).</summary>
    public static UVector3 Cross(UVector3 a, UVector3 b) {
      return new UVector3(a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x);
    }
    public static float Dot(UVector3 a, UVector3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
    public override string ToString() { return string.Format("({0:F4}, {1:F4}, {2:F4})", x, y, z); }
  }

  /// <summary>A Unity-convention rotation, (x, y, z, w) like UnityEngine.Quaternion and with its
  /// operators' meaning: a * b applies b first, q * v rotates v.</summary>
  public struct UQuaternion {
    public float x, y, z, w;
    public UQuaternion(float x, float y, float z, float w) {
      this.x = x;
      this.y = y;
      this.z = z;
      this.w = w;
    }
    public static readonly UQuaternion Identity = new UQuaternion(0, 0, 0, 1);

    public static UQuaternion operator *(UQuaternion a, UQuaternion b) {
      return new UQuaternion(a.w * b.x + a.x * b.w + a.y * b.z - a.z * b.y,
                             a.w * b.y - a.x * b.z + a.y * b.w + a.z * b.x,
                             a.w * b.z + a.x * b.y - a.y * b.x + a.z * b.w,
                             a.w * b.w - a.x * b.x - a.y * b.y - a.z * b.z);
    }

    public static UVector3 operator *(UQuaternion q, UVector3 v) {
      // v + 2 w (u x v) + 2 u x (u x v), u the vector part: the rotation of a unit quaternion.
      var u = new UVector3(q.x, q.y, q.z);
      UVector3 t = UVector3.Cross(u, v) * 2f;
      UVector3 r = UVector3.Cross(u, t);
      return new UVector3(v.x + q.w * t.x + r.x, v.y + q.w * t.y + r.y, v.z + q.w * t.z + r.z);
    }

    public UQuaternion Inverse { get { return new UQuaternion(-x, -y, -z, w); } }  // unit quaternions

    /// <summary>Angle between two rotations, degrees (as UnityEngine.Quaternion.Angle).</summary>
    public static float Angle(UQuaternion a, UQuaternion b) {
      // 2 atan2(|vec(a^-1 b)|, |w(a^-1 b)|): unlike 2 acos(|a . b|), exact near zero in floats.
      UQuaternion d = a.Inverse * b;
      double v = Math.Sqrt((double)d.x * d.x + (double)d.y * d.y + (double)d.z * d.z);
      return (float)(2.0 * Math.Atan2(v, Math.Abs((double)d.w)) * 180.0 / Math.PI);
    }

    /// <summary>Rotation by <paramref name="degrees"/> about <paramref name="axis"/>, Unity's sense
    /// (as UnityEngine.Quaternion.AngleAxis).</summary>
    public static UQuaternion AngleAxis(float degrees, UVector3 axis) {
      UVector3 a = axis.Normalized;
      double h = degrees * Math.PI / 360.0;
      float s = (float)Math.Sin(h);
      return new UQuaternion(a.x * s, a.y * s, a.z * s, (float)Math.Cos(h));
    }

    /// <summary>The rotation whose +Z is <paramref name="forward"/> and whose +Y is as near
    /// <paramref name="up"/> as it can be (as UnityEngine.Quaternion.LookRotation).</summary>
    public static UQuaternion LookRotation(UVector3 forward, UVector3 up) {
      UVector3 f = forward.Normalized;
      UVector3 r = UVector3.Cross(up, f).Normalized;
      UVector3 u = UVector3.Cross(f, r);
      return FromAxes(r, u, f);
    }

    /// <summary>The rotation that takes +X, +Y, +Z to the orthonormal columns x, y, z.</summary>
    public static UQuaternion FromAxes(UVector3 cx, UVector3 cy, UVector3 cz) {
      // Shepperd's method on the matrix [cx cy cz].
      float m00 = cx.x, m10 = cx.y, m20 = cx.z, m01 = cy.x, m11 = cy.y, m21 = cy.z, m02 = cz.x, m12 = cz.y, m22 = cz.z;
      float trace = m00 + m11 + m22;
      if (trace > 0f) {
        float s = (float)Math.Sqrt(trace + 1f) * 2f;
        return new UQuaternion((m21 - m12) / s, (m02 - m20) / s, (m10 - m01) / s, 0.25f * s);
      }
      if (m00 > m11 && m00 > m22) {
        float s = (float)Math.Sqrt(1f + m00 - m11 - m22) * 2f;
        return new UQuaternion(0.25f * s, (m01 + m10) / s, (m02 + m20) / s, (m21 - m12) / s);
      }
      if (m11 > m22) {
        float s = (float)Math.Sqrt(1f + m11 - m00 - m22) * 2f;
        return new UQuaternion((m01 + m10) / s, 0.25f * s, (m12 + m21) / s, (m02 - m20) / s);
      }
      float s2 = (float)Math.Sqrt(1f + m22 - m00 - m11) * 2f;
      return new UQuaternion((m02 + m20) / s2, (m12 + m21) / s2, 0.25f * s2, (m10 - m01) / s2);
    }

    public override string ToString() { return string.Format("({0:F4}, {1:F4}, {2:F4}, {3:F4})", x, y, z, w); }
  }

  /// <summary>GloveKit body frame to Unity, and the retargeting of joint rotations onto the
  /// bones of a humanoid rig.</summary>
  public static class UnityFrames {
    /// <summary>A body-frame position (position_m, 3 floats, metres) in Unity's frame: (x, y, -z).</summary>
    public static UVector3 PositionFromBody(float[] positionM) {
      if (positionM == null || positionM.Length != 3) throw new ArgumentException("position_m has 3 values", "positionM");
      return new UVector3(positionM[0], positionM[1], -positionM[2]);
    }

    /// <summary>A body-frame rotation (w, x, y, z) in Unity's frame: Unity (x, y, z, w) = (-x, -y, z, w).</summary>
    public static UQuaternion RotationFromBody(float[] qWxyz) {
      if (qWxyz == null || qWxyz.Length != 4) throw new ArgumentException("a quaternion has 4 values (w, x, y, z)", "qWxyz");
      return new UQuaternion(-qWxyz[1], -qWxyz[2], qWxyz[3], qWxyz[0]);
    }

    /// <summary>The rotation of a GloveKit joint frame, mapped into Unity, while that side's arm is in
    /// a humanoid rig's T-pose (arm out to the side, palm down): the fingertips (joint -Z, Unity
    /// +Z after the map) point out along the arm, +X for the right side, -X for the left, and the
    /// back of the hand (joint +Y) up. The thumb is taken along the same line (the rig's thumb
    /// rest differs by some tens of degrees; a per-rig offset goes into the bone's rest).</summary>
    public static UQuaternion TPoseJointRotation(Side side) {
      return UQuaternion.LookRotation(side == Side.Right ? UVector3.Right : -UVector3.Right, UVector3.Up);
    }

    /// <summary>What turns a joint rotation into its bone's rotation: inverse(T-pose joint
    /// rotation) * the bone's rest rotation in the rig root's frame, taken once while the rig
    /// stands in its T-pose.</summary>
    public static UQuaternion BoneOffset(Side side, UQuaternion boneRestInRoot) {
      return TPoseJointRotation(side).Inverse * boneRestInRoot;
    }

    /// <summary>A bone's rotation in the rig root's frame for a joint rotation (Unity frame) of the
    /// pose: joint * offset, so that the T-pose joint rotation gives the bone's rest.</summary>
    public static UQuaternion BoneRotation(UQuaternion jointInRoot, UQuaternion boneOffset) {
      return jointInRoot * boneOffset;
    }

    /// <summary>The Unity humanoid bones (UnityEngine.HumanBodyBones names) that GloveKit's joints
    /// drive: each joint's frame is that of the bone that starts at it. The finger metacarpals,
    /// the palm and the tips have no humanoid bone.</summary>
    public static readonly Joint[] DrivenJoints = {
      Joint.Shoulder, Joint.Elbow, Joint.Wrist,
      Joint.ThumbMetacarpal, Joint.ThumbProximal, Joint.ThumbDistal,
      Joint.IndexProximal, Joint.IndexIntermediate, Joint.IndexDistal,
      Joint.MiddleProximal, Joint.MiddleIntermediate, Joint.MiddleDistal,
      Joint.RingProximal, Joint.RingIntermediate, Joint.RingDistal,
      Joint.LittleProximal, Joint.LittleIntermediate, Joint.LittleDistal,
    };

    /// <summary>The HumanBodyBones name of the bone a joint drives, e.g. (Right, IndexProximal) ->
    /// "RightIndexProximal"; null for a joint without one. Unity's thumb bones are counted from the
    /// metacarpal: its ThumbProximal is GloveKit's thumb metacarpal.</summary>
    public static string HumanBoneName(Side side, Joint joint) {
      string s = side == Side.Right ? "Right" : "Left";
      switch (joint) {
        case Joint.Shoulder: return s + "UpperArm";
        case Joint.Elbow: return s + "LowerArm";
        case Joint.Wrist: return s + "Hand";
        case Joint.ThumbMetacarpal: return s + "ThumbProximal";
        case Joint.ThumbProximal: return s + "ThumbIntermediate";
        case Joint.ThumbDistal: return s + "ThumbDistal";
        case Joint.IndexProximal: return s + "IndexProximal";
        case Joint.IndexIntermediate: return s + "IndexIntermediate";
        case Joint.IndexDistal: return s + "IndexDistal";
        case Joint.MiddleProximal: return s + "MiddleProximal";
        case Joint.MiddleIntermediate: return s + "MiddleIntermediate";
        case Joint.MiddleDistal: return s + "MiddleDistal";
        case Joint.RingProximal: return s + "RingProximal";
        case Joint.RingIntermediate: return s + "RingIntermediate";
        case Joint.RingDistal: return s + "RingDistal";
        case Joint.LittleProximal: return s + "LittleProximal";
        case Joint.LittleIntermediate: return s + "LittleIntermediate";
        case Joint.LittleDistal: return s + "LittleDistal";
        default: return null;
      }
    }
  }
}
