/* SPDX-License-Identifier: Apache-2.0 */
// Settings of a GloveKit Live Link source, shown in the Live Link panel's details view. Changing
// the device URI or the subject names reopens the device.
#pragma once

#include "CoreMinimal.h"
#include "LiveLinkSourceSettings.h"

#include "GloveKitLiveLinkSourceSettings.generated.h"

UCLASS()
class GLOVEKIT_API UGloveKitLiveLinkSourceSettings : public ULiveLinkSourceSettings {
  GENERATED_BODY()

 public:
  /** The device to open: auto:// (the local GloveKit service if one runs, else sim://), sim://
   * (the built-in simulated gloves), service://, replay://PATH, serial://PATH?baud=N or
   * hid://VID:PID. */
  UPROPERTY(EditAnywhere, Category = "GloveKit")
  FString DeviceUri = TEXT("auto://");

  /** Subjects are named <prefix>Left and <prefix>Right. */
  UPROPERTY(EditAnywhere, Category = "GloveKit")
  FString SubjectPrefix = TEXT("GloveKit");

  /** Start a pose calibration (hold the N-pose, then the forward pose) when a glove has none
   * stored. */
  UPROPERTY(EditAnywhere, Category = "GloveKit")
  bool bAutoPoseCalibration = true;

  /** Push, every engine frame, the pose at Live Link's evaluation time (the engine's frame time,
   * gk_device_get_pose_at: interpolated or predicted up to 50 ms, docs/pose.md) rather than each
   * sensor frame's pose at its sample time. */
  UPROPERTY(EditAnywhere, Category = "GloveKit")
  bool bPoseAtEvaluationTime = true;
};
