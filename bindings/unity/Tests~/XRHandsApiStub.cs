// SPDX-License-Identifier: Apache-2.0
// The XR Hands (com.unity.xr.hands 1.3 / 1.4) and Subsystems surface that the GloveKit provider
// (Runtime/XRHands/) uses, for mcs to type-check it and for the Mono test to drive it: names,
// namespaces, signatures and enum values as Unity's API documentation gives them, nothing more.
// This is Unity's side only; the test runs GloveKit itself for real. No Unity runs here, so this
// proves the provider compiles against that surface and fills the joints correctly, not that it
// behaves inside the editor or a player.
//
// Sources (the pages of the 1.4 API reference; 1.3's are the same for these members):
//   https://docs.unity3d.com/Packages/com.unity.xr.hands@1.4/api/UnityEngine.XR.Hands.ProviderImplementation.XRHandSubsystemProvider.html
//     GetHandLayout(NativeArray<bool>), TryUpdateHands(UpdateType, ref Pose, NativeArray<XRHandJoint>,
//     ref Pose, NativeArray<XRHandJoint>); base SubsystemProvider<XRHandSubsystem> (Start, Stop, Destroy)
//   https://docs.unity3d.com/Packages/com.unity.xr.hands@1.4/api/UnityEngine.XR.Hands.XRHandSubsystemDescriptor.Cinfo.html
//     id, providerType, subsystemTypeOverride; XRHandSubsystemDescriptor.Register(Cinfo)
//   https://docs.unity3d.com/Packages/com.unity.xr.hands@1.4/api/UnityEngine.XR.Hands.XRHandJointID.html
//     Invalid = 0, BeginMarker = Wrist = 1, Palm = 2, ThumbMetacarpal = 3 ... LittleTip = 26, EndMarker = 27
//   https://docs.unity3d.com/Packages/com.unity.xr.hands@1.4/api/UnityEngine.XR.Hands.XRHandJointIDUtility.html
//     ToIndex(id) = id - 1 (Wrist is index 0), FromIndex(i) = i + 1
//   https://docs.unity3d.com/Packages/com.unity.xr.hands@1.4/api/UnityEngine.XR.Hands.XRHandJointTrackingState.html
//     None 0, Radius 1, Pose 2, LinearVelocity 4, AngularVelocity 8, WillNeverBeValid 16
//   https://docs.unity3d.com/Packages/com.unity.xr.hands@1.4/api/UnityEngine.XR.Hands.XRHandJoint.html
//   https://docs.unity3d.com/Packages/com.unity.xr.hands@1.4/api/UnityEngine.XR.Hands.ProviderImplementation.XRHandProviderUtility.html
//     CreateJoint(Handedness, XRHandJointTrackingState, XRHandJointID, Pose, float radius = 0,
//     Vector3 linearVelocity = default, Vector3 angularVelocity = default)
//   https://docs.unity3d.com/Packages/com.unity.xr.hands@1.4/api/UnityEngine.XR.Hands.ProviderImplementation.XRHandProviderUtility.SubsystemUpdater.html
//   https://docs.unity3d.com/Packages/com.unity.xr.hands@1.4/api/UnityEngine.XR.Hands.XRHandSubsystem.html
//     UpdateSuccessFlags (None 0, LeftHandRootPose 1, LeftHandJoints 2, RightHandRootPose 4,
//     RightHandJoints 8, All 15), UpdateType (Dynamic, BeforeRender)
//   https://docs.unity3d.com/Packages/com.unity.xr.hands@1.4/api/UnityEngine.XR.Hands.XRHand.html
//     rootPose: at the wrist joint, forward along the fingers
//   https://docs.unity3d.com/ScriptReference/SubsystemsImplementation.SubsystemProvider.html,
//   https://docs.unity3d.com/ScriptReference/SubsystemsImplementation.SubsystemWithProvider.html
//     (running, Start, Stop, Destroy); the generic bases' members as the XR Hands pages above list
//     them under "Inheritance" and "Inherited Members" (SubsystemProvider<XRHandSubsystem>.
//     TryInitialize/Start/Stop/Destroy, SubsystemWithProvider<XRHandSubsystem,
//     XRHandSubsystemDescriptor, XRHandSubsystemProvider>, SubsystemDescriptorWithProvider<...>.Create),
//   https://docs.unity3d.com/ScriptReference/SubsystemManager.GetSubsystemDescriptors.html,
//   https://docs.unity3d.com/ScriptReference/Scripting.PreserveAttribute.html,
//   https://docs.unity3d.com/ScriptReference/Pose.html, https://docs.unity3d.com/ScriptReference/RuntimeInitializeLoadType.html,
//   https://docs.unity3d.com/ScriptReference/Unity.Collections.NativeArray_1.html
//
// The value types (NativeArray, Pose, XRHandJoint and CreateJoint) hold and return what they are
// given, as Unity's do, so that the test can read back what the provider wrote; the descriptor
// store records registrations; everything that needs a running engine (creating a subsystem, the
// player loop) throws NotSupportedException. UnityEngine.Vector3 and Quaternion come from
// UnityEngineStub.cs; the few core types it lacks (Pose, RuntimeInitializeOnLoadMethod, Preserve,
// SubsystemManager, NativeArray) are here.
using System;
using System.Collections.Generic;

namespace Unity.Collections {
  public enum Allocator { Invalid = 0, None = 1, Temp = 2, TempJob = 3, Persistent = 4 }
  public enum NativeArrayOptions { UninitializedMemory = 0, ClearMemory = 1 }

  /// <summary>A fixed-length buffer; copies of the struct share it (as Unity's native memory).</summary>
  public struct NativeArray<T> : IDisposable where T : struct {
    private T[] buffer_;
    public NativeArray(int length, Allocator allocator, NativeArrayOptions options = NativeArrayOptions.ClearMemory) {
      if (length < 0) throw new ArgumentOutOfRangeException("length");
      buffer_ = new T[length];
    }
    public int Length { get { return buffer_.Length; } }
    public bool IsCreated { get { return buffer_ != null; } }
    public T this[int index] {
      get { return buffer_[index]; }
      set { buffer_[index] = value; }
    }
    public void Dispose() { buffer_ = null; }
  }
}

namespace UnityEngine {
  public struct Pose {
    public Vector3 position;
    public Quaternion rotation;
    public Pose(Vector3 position, Quaternion rotation) {
      this.position = position;
      this.rotation = rotation;
    }
    public static Pose identity { get { return new Pose(new Vector3(0, 0, 0), new Quaternion(0, 0, 0, 1)); } }
  }

  public enum RuntimeInitializeLoadType {
    AfterSceneLoad = 0,
    BeforeSceneLoad = 1,
    AfterAssembliesLoaded = 2,
    BeforeSplashScreen = 3,
    SubsystemRegistration = 4,
  }

  [AttributeUsage(AttributeTargets.Method, AllowMultiple = false)]
  public sealed class RuntimeInitializeOnLoadMethodAttribute : Attribute {
    public RuntimeInitializeOnLoadMethodAttribute() { loadType = RuntimeInitializeLoadType.AfterSceneLoad; }
    public RuntimeInitializeOnLoadMethodAttribute(RuntimeInitializeLoadType loadType) { this.loadType = loadType; }
    public RuntimeInitializeLoadType loadType { get; private set; }
  }

  public interface ISubsystem {
    void Start();
    void Stop();
    void Destroy();
    bool running { get; }
  }

  public interface ISubsystemDescriptor {
    string id { get; }
    ISubsystem Create();
  }

  public static class SubsystemManager {
    /// <summary>The registered descriptors of type T (here: those the store recorded).</summary>
    public static void GetSubsystemDescriptors<T>(List<T> descriptors) where T : ISubsystemDescriptor {
      descriptors.Clear();
      foreach (object d in SubsystemsImplementation.SubsystemDescriptorStore.Registered) {
        if (d is T) descriptors.Add((T)d);
      }
    }
    public static void GetSubsystems<T>(List<T> subsystems) where T : ISubsystem {
      throw new NotSupportedException("stub: no subsystem runs without Unity");
    }
  }
}

namespace UnityEngine.Scripting {
  /// <summary>Keeps a type or member from IL2CPP's code stripping.</summary>
  [AttributeUsage(AttributeTargets.Assembly | AttributeTargets.Class | AttributeTargets.Struct | AttributeTargets.Enum |
                  AttributeTargets.Constructor | AttributeTargets.Method | AttributeTargets.Property |
                  AttributeTargets.Field | AttributeTargets.Event | AttributeTargets.Interface |
                  AttributeTargets.Delegate, Inherited = false)]
  public class PreserveAttribute : Attribute {}
}

namespace UnityEngine.SubsystemsImplementation {
  public abstract class SubsystemProvider {
    public bool running { get; internal set; }
  }

  public abstract class SubsystemProvider<TSubsystem> : SubsystemProvider where TSubsystem : SubsystemWithProvider, new() {
    protected internal virtual bool TryInitialize() { return true; }
    public abstract void Start();
    public abstract void Stop();
    public abstract void Destroy();
  }

  public abstract class SubsystemWithProvider : ISubsystem {
    public void Start() { throw new NotSupportedException("stub: no subsystem runs without Unity"); }
    public void Stop() { throw new NotSupportedException("stub: no subsystem runs without Unity"); }
    public void Destroy() { throw new NotSupportedException("stub: no subsystem runs without Unity"); }
    public bool running { get; private set; }
  }

  public abstract class SubsystemWithProvider<TSubsystem, TSubsystemDescriptor, TProvider> : SubsystemWithProvider
      where TSubsystem : SubsystemWithProvider, new()
      where TSubsystemDescriptor : SubsystemDescriptorWithProvider
      where TProvider : SubsystemProvider<TSubsystem> {}

  public abstract class SubsystemDescriptorWithProvider : ISubsystemDescriptor {
    public string id { get; set; }
    protected internal Type providerType { get; set; }
    protected internal Type subsystemTypeOverride { get; set; }
    ISubsystem ISubsystemDescriptor.Create() { throw new NotSupportedException("stub: no subsystem runs without Unity"); }
  }

  public class SubsystemDescriptorWithProvider<TSubsystem, TProvider> : SubsystemDescriptorWithProvider
      where TSubsystem : SubsystemWithProvider, new()
      where TProvider : SubsystemProvider<TSubsystem> {
    public TSubsystem Create() { throw new NotSupportedException("stub: no subsystem runs without Unity"); }
  }

  public static class SubsystemDescriptorStore {
    internal static readonly List<SubsystemDescriptorWithProvider> Registered = new List<SubsystemDescriptorWithProvider>();
    public static void RegisterDescriptor(SubsystemDescriptorWithProvider descriptor) { Registered.Add(descriptor); }
  }
}

namespace UnityEngine.XR.Hands {
  using UnityEngine.SubsystemsImplementation;
  using UnityEngine.XR.Hands.ProviderImplementation;

  public enum Handedness { Invalid = 0, Left = 1, Right = 2 }

  public enum XRHandJointID {
    Invalid = 0,
    BeginMarker = 1,
    Wrist = BeginMarker,
    Palm,
    ThumbMetacarpal,
    ThumbProximal,
    ThumbDistal,
    ThumbTip,
    IndexMetacarpal,
    IndexProximal,
    IndexIntermediate,
    IndexDistal,
    IndexTip,
    MiddleMetacarpal,
    MiddleProximal,
    MiddleIntermediate,
    MiddleDistal,
    MiddleTip,
    RingMetacarpal,
    RingProximal,
    RingIntermediate,
    RingDistal,
    RingTip,
    LittleMetacarpal,
    LittleProximal,
    LittleIntermediate,
    LittleDistal,
    LittleTip,
    EndMarker,
  }

  public static class XRHandJointIDUtility {
    public static int ToIndex(this XRHandJointID jointId) { return (int)jointId - 1; }
    public static XRHandJointID FromIndex(int index) { return (XRHandJointID)(index + 1); }
  }

  [Flags]
  public enum XRHandJointTrackingState {
    None = 0,
    Radius = 1 << 0,
    Pose = 1 << 1,
    LinearVelocity = 1 << 2,
    AngularVelocity = 1 << 3,
    WillNeverBeValid = 1 << 4,
  }

  public struct XRHandJoint {
    internal XRHandJointID id_;
    internal Handedness handedness_;
    internal XRHandJointTrackingState trackingState_;
    internal Pose pose_;
    internal float radius_;
    internal Vector3 linearVelocity_, angularVelocity_;

    public XRHandJointID id { get { return id_; } }
    public Handedness handedness { get { return handedness_; } }
    public XRHandJointTrackingState trackingState { get { return trackingState_; } }
    // As documented: each value only when its tracking-state bit is set.
    public bool TryGetPose(out Pose pose) {
      bool ok = (trackingState_ & XRHandJointTrackingState.Pose) != 0;
      pose = ok ? pose_ : Pose.identity;
      return ok;
    }
    public bool TryGetRadius(out float radius) {
      bool ok = (trackingState_ & XRHandJointTrackingState.Radius) != 0;
      radius = ok ? radius_ : 0f;
      return ok;
    }
    public bool TryGetLinearVelocity(out Vector3 linearVelocity) {
      bool ok = (trackingState_ & XRHandJointTrackingState.LinearVelocity) != 0;
      linearVelocity = ok ? linearVelocity_ : new Vector3();
      return ok;
    }
    public bool TryGetAngularVelocity(out Vector3 angularVelocity) {
      bool ok = (trackingState_ & XRHandJointTrackingState.AngularVelocity) != 0;
      angularVelocity = ok ? angularVelocity_ : new Vector3();
      return ok;
    }
  }

  public class XRHandSubsystem : SubsystemWithProvider<XRHandSubsystem, XRHandSubsystemDescriptor, XRHandSubsystemProvider> {
    [Flags]
    public enum UpdateSuccessFlags {
      None = 0,
      LeftHandRootPose = 1 << 0,
      LeftHandJoints = 1 << 1,
      RightHandRootPose = 1 << 2,
      RightHandJoints = 1 << 3,
      All = LeftHandRootPose | LeftHandJoints | RightHandRootPose | RightHandJoints,
    }
    public enum UpdateType { Dynamic, BeforeRender }
  }

  public class XRHandSubsystemDescriptor : SubsystemDescriptorWithProvider<XRHandSubsystem, XRHandSubsystemProvider> {
    public struct Cinfo {
      public string id { get; set; }
      public Type providerType { get; set; }
      public Type subsystemTypeOverride { get; set; }
    }
    public static void Register(Cinfo cinfo) {
      SubsystemDescriptorStore.RegisterDescriptor(new XRHandSubsystemDescriptor(cinfo));
    }
    private XRHandSubsystemDescriptor(Cinfo cinfo) {
      id = cinfo.id;
      providerType = cinfo.providerType;
      subsystemTypeOverride = cinfo.subsystemTypeOverride;
    }
    /// <summary>Not Unity's: the stub's window on the registered provider type.</summary>
    public Type StubProviderType { get { return providerType; } }
  }
}

namespace UnityEngine.XR.Hands.ProviderImplementation {
  using Unity.Collections;
  using UnityEngine.SubsystemsImplementation;

  public abstract class XRHandSubsystemProvider : SubsystemProvider<XRHandSubsystem> {
    public abstract void GetHandLayout(NativeArray<bool> handJointsInLayout);
    public abstract XRHandSubsystem.UpdateSuccessFlags TryUpdateHands(
        XRHandSubsystem.UpdateType updateType, ref Pose leftHandRootPose, NativeArray<XRHandJoint> leftHandJoints,
        ref Pose rightHandRootPose, NativeArray<XRHandJoint> rightHandJoints);
  }

  public static class XRHandProviderUtility {
    public static XRHandJoint CreateJoint(Handedness handedness, XRHandJointTrackingState trackingState,
                                          XRHandJointID id, Pose pose, float radius = 0f,
                                          Vector3 linearVelocity = new Vector3(),
                                          Vector3 angularVelocity = new Vector3()) {
      return new XRHandJoint { id_ = id, handedness_ = handedness, trackingState_ = trackingState, pose_ = pose,
                               radius_ = radius, linearVelocity_ = linearVelocity, angularVelocity_ = angularVelocity };
    }

    public class SubsystemUpdater {
      public SubsystemUpdater(XRHandSubsystem subsystem) {}
      public void Start() { throw new NotSupportedException("stub: no player loop without Unity"); }
      public void Stop() { throw new NotSupportedException("stub: no player loop without Unity"); }
      public void Destroy() { throw new NotSupportedException("stub: no player loop without Unity"); }
    }
  }
}
