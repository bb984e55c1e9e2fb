// SPDX-License-Identifier: Apache-2.0
// The body-frame -> Unity conversion (Runtime/Conversion/UnityFrames.cs) under Mono, without
// Unity: handedness, rotation composition, and known poses mapped to known Unity values.
using System;
using System.Collections.Generic;
using GloveKit;
using GloveKit.Unity;
using NUnit.Framework;

namespace GloveKit.Unity.Tests {
  [TestFixture]
  public class UnityFramesTests {
    private const float Eps = 1e-5f;

    private static void AreNear(UVector3 expected, UVector3 actual, float eps = Eps) {
      Assert.That((expected - actual).Magnitude, Is.LessThan(eps), "expected " + expected + ", got " + actual);
    }

    // Hamilton product and rotation in the SDK's own (w, x, y, z) right-handed convention, written
    // out independently of UQuaternion, so the tests compare two implementations.
    private static float[] Mul(float[] a, float[] b) {
      return new[] { a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3],
                     a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2],
                     a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1],
                     a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0] };
    }
    private static float[] Rotate(float[] q, float[] v) {
      float[] p = Mul(Mul(q, new[] { 0f, v[0], v[1], v[2] }), new[] { q[0], -q[1], -q[2], -q[3] });
      return new[] { p[1], p[2], p[3] };
    }
    private static float[] AxisAngle(double ax, double ay, double az, double deg) {
      double n = Math.Sqrt(ax * ax + ay * ay + az * az), h = deg * Math.PI / 360.0, s = Math.Sin(h) / n;
      return new[] { (float)Math.Cos(h), (float)(ax * s), (float)(ay * s), (float)(az * s) };
    }
    private static IEnumerable<float[]> RandomRotations(int n, int seed) {
      var rng = new Random(seed);
      for (int i = 0; i < n; ++i) {
        yield return AxisAngle(rng.NextDouble() - 0.5, rng.NextDouble() - 0.5, rng.NextDouble() - 0.5, rng.NextDouble() * 360.0 - 180.0);
      }
    }

    [Test]
    public void TheBodyAxesLandOnUnitysAndTheHandednessFlips() {
      AreNear(UVector3.Right, UnityFrames.PositionFromBody(new[] { 1f, 0f, 0f }));  // the user's right
      AreNear(UVector3.Up, UnityFrames.PositionFromBody(new[] { 0f, 1f, 0f }));
      AreNear(UVector3.Forward, UnityFrames.PositionFromBody(new[] { 0f, 0f, -1f }));  // body -Z is forward
      // Body: X x Y = Z (right-handed). The images under the same cross-product formula give
      // X' x Y' = -Z': the map is a reflection (determinant -1), as a change of handedness must be.
      UVector3 x = UnityFrames.PositionFromBody(new[] { 1f, 0f, 0f });
      UVector3 y = UnityFrames.PositionFromBody(new[] { 0f, 1f, 0f });
      UVector3 z = UnityFrames.PositionFromBody(new[] { 0f, 0f, 1f });
      Assert.AreEqual(-1f, UVector3.Dot(UVector3.Cross(x, y), z), Eps);
      // Lengths are metres on both sides.
      Assert.AreEqual(0.3f, UnityFrames.PositionFromBody(new[] { 0.1f, -0.2f, 0.2f }).Magnitude, Eps);
    }

    [Test]
    public void ARotatedVectorMapsToTheMappedRotationOfTheMappedVector() {
      var rng = new Random(11);
      foreach (float[] q in RandomRotations(200, 7)) {
        var v = new[] { (float)rng.NextDouble() - 0.5f, (float)rng.NextDouble() - 0.5f, (float)rng.NextDouble() - 0.5f };
        UVector3 direct = UnityFrames.PositionFromBody(Rotate(q, v));
        UVector3 mapped = UnityFrames.RotationFromBody(q) * UnityFrames.PositionFromBody(v);
        AreNear(direct, mapped, 1e-5f);
      }
    }

    [Test]
    public void CompositionIsPreserved() {
      // q_a_from_c = q_a_from_b * q_b_from_c on the SDK side maps to the same product in Unity.
      var qs = new List<float[]>(RandomRotations(100, 3));
      for (int i = 0; i + 1 < qs.Count; ++i) {
        UQuaternion both = UnityFrames.RotationFromBody(Mul(qs[i], qs[i + 1]));
        UQuaternion apart = UnityFrames.RotationFromBody(qs[i]) * UnityFrames.RotationFromBody(qs[i + 1]);
        Assert.Less(UQuaternion.Angle(both, apart), 0.01f);
      }
      Assert.Less(UQuaternion.Angle(UQuaternion.Identity, UnityFrames.RotationFromBody(new[] { 1f, 0f, 0f, 0f })), 1e-3f);
    }

    [Test]
    public void AQuarterTurnLeftIsUnitysYawOfMinus90() {
      // +90 deg about body +Y (up), right-handed: forward (-Z) turns to the user's left (-X).
      float[] q = AxisAngle(0, 1, 0, 90);
      UQuaternion u = UnityFrames.RotationFromBody(q);
      // Unity's Quaternion.Euler(0, -90, 0) is (0, -0.7071, 0, 0.7071): a turn to the left.
      Assert.AreEqual(0f, u.x, Eps);
      Assert.AreEqual(-0.70710678f, u.y, Eps);
      Assert.AreEqual(0f, u.z, Eps);
      Assert.AreEqual(0.70710678f, u.w, Eps);
      AreNear(-UVector3.Right, u * UVector3.Forward);
      Assert.Less(UQuaternion.Angle(UQuaternion.AngleAxis(-90f, UVector3.Up), u), 1e-3f);
      // Pitch: +90 deg about body +X lifts forward (-Z) to up (+Y): Unity's Euler(-90, 0, 0).
      UQuaternion pitch = UnityFrames.RotationFromBody(AxisAngle(1, 0, 0, 90));
      AreNear(UVector3.Up, pitch * UVector3.Forward);
      Assert.Less(UQuaternion.Angle(UQuaternion.AngleAxis(-90f, UVector3.Right), pitch), 1e-3f);
    }

    [Test]
    public void TheRightHandInTheNPoseHangsWithFingertipsDownAndTheBackOfTheHandOut() {
      // docs/frames.md: N-pose, right side: joint +X = body +Z, +Y = body +X, +Z = body +Y.
      UQuaternion inBody = UQuaternion.FromAxes(new UVector3(0, 0, 1), new UVector3(1, 0, 0), new UVector3(0, 1, 0));
      float[] q = { inBody.w, inBody.x, inBody.y, inBody.z };  // the same numbers as (w, x, y, z)
      UQuaternion u = UnityFrames.RotationFromBody(q);
      // Mapped joint frame: +Z is the fingertip direction (joint -Z, mirrored), +Y the back of the hand.
      AreNear(new UVector3(0, -1, 0), u * UVector3.Forward, 1e-5f);  // fingertips down
      AreNear(new UVector3(1, 0, 0), u * UVector3.Up, 1e-5f);        // back of the hand to the right
      // And the mapped wrist position of a hanging right arm: right, below, neither ahead nor behind.
      UVector3 wrist = UnityFrames.PositionFromBody(new[] { 0.18f, -0.565f, 0f });
      AreNear(new UVector3(0.18f, -0.565f, 0f), wrist);
    }

    [Test]
    public void ABoneFollowsItsJointFromTheTPoseRest() {
      foreach (Side side in new[] { Side.Left, Side.Right }) {
        // An arbitrary rig rest (bone axes are the rig author's choice).
        UQuaternion rest = UQuaternion.AngleAxis(33f, new UVector3(0.2f, 1f, -0.4f));
        UQuaternion offset = UnityFrames.BoneOffset(side, rest);
        // In the T-pose the joint rotation gives back the rest.
        Assert.Less(UQuaternion.Angle(rest, UnityFrames.BoneRotation(UnityFrames.TPoseJointRotation(side), offset)), 1e-3f);
        // The forward pose (every joint frame = the body frame, q = identity): the arm points
        // forward. The bone's own T-pose "out along the arm" direction must now point +Z.
        UVector3 outAlongArm = side == Side.Right ? UVector3.Right : -UVector3.Right;
        UQuaternion bone = UnityFrames.BoneRotation(UnityFrames.RotationFromBody(new[] { 1f, 0f, 0f, 0f }), offset);
        UVector3 boneAxis = rest.Inverse * outAlongArm;  // that direction in the bone's axes
        AreNear(UVector3.Forward, bone * boneAxis, 1e-5f);
      }
    }

    [Test]
    public void EveryDrivenJointHasAHumanoidBoneOfTheRightSide() {
      var names = new HashSet<string>();
      foreach (Side side in new[] { Side.Left, Side.Right }) {
        foreach (Joint j in UnityFrames.DrivenJoints) {
          string n = UnityFrames.HumanBoneName(side, j);
          Assert.IsNotNull(n, j.ToString());
          StringAssert.StartsWith(side.ToString(), n);
          Assert.IsTrue(names.Add(n), "two joints drive " + n);
        }
        Assert.IsNull(UnityFrames.HumanBoneName(side, Joint.IndexMetacarpal));
        Assert.IsNull(UnityFrames.HumanBoneName(side, Joint.Palm));
        Assert.IsNull(UnityFrames.HumanBoneName(side, Joint.IndexTip));
      }
      // UnityEngine.HumanBodyBones' finger and arm names (Unity 2019+ scripting reference).
      foreach (string expected in new[] { "RightUpperArm", "RightLowerArm", "RightHand", "LeftThumbProximal",
                                          "LeftThumbIntermediate", "LeftThumbDistal", "RightLittleDistal" }) {
        Assert.IsTrue(names.Contains(expected), expected);
      }
      Assert.AreEqual(36, names.Count);
      Assert.Throws<ArgumentException>(() => UnityFrames.RotationFromBody(new float[3]));
      Assert.Throws<ArgumentException>(() => UnityFrames.PositionFromBody(null));
    }
  }
}
