// SPDX-License-Identifier: Apache-2.0
// Creates and starts the "GloveKit-Hands" subsystem where no XR loader does (GloveKit is not an
// XR Plug-in Management loader), with XR Hands' SubsystemUpdater driving its two updates per
// frame. Documentation~/xr-hands.md.
#if GLOVEKIT_XR_HANDS
using System.Collections.Generic;
using UnityEngine;
using UnityEngine.XR.Hands;
using UnityEngine.XR.Hands.ProviderImplementation;

namespace GloveKit.Unity.XRHands {
  /// <summary>Starts and stops GloveKit's XRHandSubsystem. Apps that look the running hand
  /// subsystem up (SubsystemManager.GetSubsystems) find it like any other.</summary>
  public static class GloveKitHands {
    private static XRHandSubsystem subsystem_;
    private static XRHandProviderUtility.SubsystemUpdater updater_;

    /// <summary>The running subsystem, null when stopped.</summary>
    public static XRHandSubsystem subsystem { get { return subsystem_; } }

    /// <summary>Creates the subsystem from the "GloveKit-Hands" descriptor and starts it (the
    /// provider opens GloveKitHandsSettings.deviceUri), then XR Hands' updater: a Dynamic update
    /// at the start of each frame (EarlyUpdate.XRUpdate) and a BeforeRender one just before it is
    /// rendered. Returns the running subsystem; a second call returns the same one.</summary>
    public static XRHandSubsystem StartSubsystem() {
      if (subsystem_ != null) return subsystem_;
      var descriptors = new List<XRHandSubsystemDescriptor>();
      SubsystemManager.GetSubsystemDescriptors(descriptors);
      foreach (XRHandSubsystemDescriptor d in descriptors) {
        if (d.id != GloveKitHandProvider.SubsystemId) continue;
        subsystem_ = d.Create();
        break;
      }
      if (subsystem_ == null) {
        Debug.LogError("GloveKit XR Hands: no \"" + GloveKitHandProvider.SubsystemId + "\" descriptor registered");
        return null;
      }
      subsystem_.Start();
      updater_ = new XRHandProviderUtility.SubsystemUpdater(subsystem_);
      updater_.Start();
      return subsystem_;
    }

    /// <summary>Stops the updates and destroys the subsystem (the device is closed).</summary>
    public static void StopSubsystem() {
      if (updater_ != null) {
        updater_.Destroy();
        updater_ = null;
      }
      if (subsystem_ != null) {
        subsystem_.Stop();
        subsystem_.Destroy();
        subsystem_ = null;
      }
    }
  }
}
#endif
