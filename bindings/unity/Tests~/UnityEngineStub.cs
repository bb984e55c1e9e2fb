// SPDX-License-Identifier: Apache-2.0
// Just enough of UnityEngine's surface (names and signatures as in Unity's scripting reference)
// for mcs to type-check the sample component under Mono; nothing here runs. It proves the sample
// is C# 7.2 that compiles against the GloveKit runtime, not that it behaves in Unity.
using System;

namespace UnityEngine {
  public class Object {}
  public class Component : Object {
    public Transform transform { get { throw new NotSupportedException("stub"); } }
    public T GetComponent<T>() { throw new NotSupportedException("stub"); }
  }
  public class Behaviour : Component {
    public bool enabled { get; set; }
  }
  public class MonoBehaviour : Behaviour {}
  public class Transform : Component {
    public Quaternion rotation { get; set; }
    public Vector3 localPosition { get; set; }
    public Quaternion localRotation { get; set; }
  }
  public struct Vector3 {
    public float x, y, z;
    public Vector3(float x, float y, float z) {
      this.x = x;
      this.y = y;
      this.z = z;
    }
  }
  public class Avatar : Object {}
  public class Animator : Behaviour {
    public Avatar avatar { get { throw new NotSupportedException("stub"); } }
    public bool isHuman { get { throw new NotSupportedException("stub"); } }
    public Transform GetBoneTransform(HumanBodyBones humanBoneId) { throw new NotSupportedException("stub"); }
  }
  public struct Quaternion {
    public float x, y, z, w;
    public Quaternion(float x, float y, float z, float w) {
      this.x = x;
      this.y = y;
      this.z = z;
      this.w = w;
    }
    public static Quaternion Inverse(Quaternion q) { return new Quaternion(-q.x, -q.y, -q.z, q.w); }
    public static Quaternion operator *(Quaternion a, Quaternion b) { throw new NotSupportedException("stub"); }
  }
  public enum KeyCode { None = 0, R = 114 }
  public static class Input {
    public static bool GetKeyDown(KeyCode key) { throw new NotSupportedException("stub"); }
  }
  public static class Time {
    public static float smoothDeltaTime { get { throw new NotSupportedException("stub"); } }
  }
  public static class Mathf {
    public const float Rad2Deg = 57.29578f;
  }
  public static class Debug {
    public static void Log(object message) { Console.Error.WriteLine(message); }
    public static void LogError(object message) { Console.Error.WriteLine(message); }
  }
  public enum HumanBodyBones {
    Hips, LeftUpperLeg, RightUpperLeg, LeftLowerLeg, RightLowerLeg, LeftFoot, RightFoot, Spine, Chest, Neck,
    Head, LeftShoulder, RightShoulder, LeftUpperArm, RightUpperArm, LeftLowerArm, RightLowerArm, LeftHand,
    RightHand, LeftToes, RightToes, LeftEye, RightEye, Jaw, LeftThumbProximal, LeftThumbIntermediate,
    LeftThumbDistal, LeftIndexProximal, LeftIndexIntermediate, LeftIndexDistal, LeftMiddleProximal,
    LeftMiddleIntermediate, LeftMiddleDistal, LeftRingProximal, LeftRingIntermediate, LeftRingDistal,
    LeftLittleProximal, LeftLittleIntermediate, LeftLittleDistal, RightThumbProximal, RightThumbIntermediate,
    RightThumbDistal, RightIndexProximal, RightIndexIntermediate, RightIndexDistal, RightMiddleProximal,
    RightMiddleIntermediate, RightMiddleDistal, RightRingProximal, RightRingIntermediate, RightRingDistal,
    RightLittleProximal, RightLittleIntermediate, RightLittleDistal, UpperChest, LastBone
  }
  [AttributeUsage(AttributeTargets.Class, AllowMultiple = true)]
  public sealed class RequireComponent : Attribute {
    public RequireComponent(Type requiredComponent) {}
  }
  [AttributeUsage(AttributeTargets.Field)]
  public sealed class TooltipAttribute : Attribute {
    public TooltipAttribute(string tooltip) {}
  }
  [AttributeUsage(AttributeTargets.Field, AllowMultiple = true)]
  public sealed class HeaderAttribute : Attribute {
    public HeaderAttribute(string header) {}
  }
  [AttributeUsage(AttributeTargets.Field)]
  public sealed class RangeAttribute : Attribute {
    public RangeAttribute(float min, float max) {}
  }
}
