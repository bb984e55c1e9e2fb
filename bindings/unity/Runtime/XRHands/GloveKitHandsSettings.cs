// SPDX-License-Identifier: Apache-2.0
// What the GloveKit XR Hands provider reads when it starts (device, calibration, body placement)
// and on every update (how far ahead the frame is shown). Documentation~/xr-hands.md.
#if GLOVEKIT_XR_HANDS
using System;
using UnityEngine;
using UnityEngine.XR.Hands;

namespace GloveKit.Unity.XRHands {
  /// <summary>Settings of the "GloveKit-Hands" subsystem. Set them before the subsystem starts
  /// (GloveKitHandsStarter copies its Inspector fields here); the device, the calibration choice
  /// and the timeout are read by the provider's Start, the rest on every update.</summary>
  public static class GloveKitHandsSettings {
    /// <summary>The device URI (gk_device_open): "sim://" (the simulated gloves, both sides, to
    /// try it out; the default), "auto://" (the GloveKit service if one runs, else sim://),
    /// "serial://PORT", "hid://", "replay://FILE.gkrec".</summary>
    public static string deviceUri = "sim://";

    /// <summary>True (default): run a pose calibration when the subsystem starts (the wearer holds
    /// the N-pose, then the forward pose, about 2 s each; sim:// plays both); the hands are not
    /// tracked until it is done. False: load the stored calibration (Device.LoadCalibration).</summary>
    public static bool calibrateOnStart = true;

    /// <summary>How long the start-up pose calibration may take, seconds.</summary>
    public static float calibrationTimeoutS = 120f;

    /// <summary>Added to the estimated display latency of every update, milliseconds (a headset
    /// compositor's extra frame, a slow display).</summary>
    public static float extraDisplayLatencyMs = 0f;

    /// <summary>The furthest ahead of now a pose is asked for, milliseconds. GloveKit predicts at
    /// most 50 ms past its newest frame (Constants.PosePredictionLimitNs) and that frame is up to one
    /// glove frame old (10 ms at 100 Hz) plus the link's delay, so 30 ms keeps a request inside the
    /// limit on a healthy stream; a stalled stream still gives "not tracked" 50 ms after its last
    /// frame.</summary>
    public static float maxPredictionMs = 30f;

    /// <summary>Where GloveKit's body frame (origin midway between the shoulders, Unity axes after
    /// the frame change) sits in the XR session space (the XR Origin's tracking space). Default:
    /// 1.45 m above the session origin, facing +Z: the shoulders of a standing adult with the
    /// Floor tracking origin mode. With the Device mode (origin at the head at start-up) use about
    /// (0, -0.25, 0).</summary>
    public static Pose bodyInSession = new Pose(new Vector3(0f, 1.45f, 0f), new Quaternion(0f, 0f, 0f, 1f));

    /// <summary>Seconds from the update to the moment the frame it prepares is shown, per update
    /// type, before extraDisplayLatencyMs is added. Default: one frame interval
    /// (Time.smoothDeltaTime) for BeforeRender (rendered now, shown at the next refresh) and two
    /// for Dynamic (the frame's simulation comes first, then its rendering). Replace it with the
    /// XR runtime's own figure where the app has one (e.g. OpenXR's predicted display time minus
    /// now).</summary>
    public static Func<XRHandSubsystem.UpdateType, double> displayLatencyS = DefaultDisplayLatencyS;

    /// <summary>The default of <see cref="displayLatencyS"/>.</summary>
    public static double DefaultDisplayLatencyS(XRHandSubsystem.UpdateType updateType) {
      double frameS = Math.Max(0.0, (double)Time.smoothDeltaTime);
      return updateType == XRHandSubsystem.UpdateType.BeforeRender ? frameS : 2.0 * frameS;
    }
  }
}
#endif
