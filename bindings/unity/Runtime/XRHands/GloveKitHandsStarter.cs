// SPDX-License-Identifier: Apache-2.0
// A component that runs GloveKit's XR Hands subsystem while it is enabled: the no-code way in.
#if GLOVEKIT_XR_HANDS
using UnityEngine;

namespace GloveKit.Unity.XRHands {
  /// <summary>Put it on one GameObject of the first scene: on enable it copies its fields into
  /// GloveKitHandsSettings and starts the "GloveKit-Hands" subsystem, on disable it stops it.</summary>
  public sealed class GloveKitHandsStarter : MonoBehaviour {
    [Tooltip("sim:// (the simulated gloves, to try it), auto://, serial://PORT, hid://, replay://FILE.gkrec")]
    public string deviceUri = "sim://";
    [Tooltip("Run a pose calibration on start (N-pose, then forward pose); off: load the stored one.")]
    public bool calibrateOnStart = true;
    [Tooltip("Added to the estimated time until the frame is shown, ms.")]
    [Range(0f, 50f)] public float extraDisplayLatencyMs = 0f;
    [Tooltip("Where the shoulders' midpoint sits in the XR session space, metres (1.45 m up: Floor origin mode).")]
    public Vector3 bodyPositionInSession = new Vector3(0f, 1.45f, 0f);

    [Header("Read only")]
    public string status = "";

    private void OnEnable() {
      GloveKitHandsSettings.deviceUri = deviceUri;
      GloveKitHandsSettings.calibrateOnStart = calibrateOnStart;
      GloveKitHandsSettings.extraDisplayLatencyMs = extraDisplayLatencyMs;
      GloveKitHandsSettings.bodyInSession = new Pose(bodyPositionInSession, GloveKitHandsSettings.bodyInSession.rotation);
      GloveKitHands.StartSubsystem();
    }

    private void Update() {
      GloveKitHandProvider provider = GloveKitHandProvider.current;
      status = provider != null ? provider.status : "not running";
    }

    private void OnDisable() { GloveKitHands.StopSubsystem(); }
  }
}
#endif
