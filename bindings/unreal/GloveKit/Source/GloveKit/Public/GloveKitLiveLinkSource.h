/* SPDX-License-Identifier: Apache-2.0 */
// A Live Link source that streams a GloveKit device: each glove is a subject with the animation
// role, its static data the C API's joint list (names and parents), its frames the solved poses
// converted to Unreal's frame (GloveKitFrame.h) as parent-relative bone transforms.
#pragma once

#include "CoreMinimal.h"
#include "ILiveLinkSource.h"
#include "LiveLinkTypes.h"

#include "GloveKitStream.h"

#include <atomic>
#include <memory>

class ILiveLinkClient;
class UGloveKitLiveLinkSourceSettings;

class GLOVEKIT_API FGloveKitLiveLinkSource : public ILiveLinkSource {
 public:
  /** @param InDeviceUri The device to open; empty for the settings' default (auto://). */
  explicit FGloveKitLiveLinkSource(const FString &InDeviceUri);
  virtual ~FGloveKitLiveLinkSource() override;

  // ILiveLinkSource
  virtual void ReceiveClient(ILiveLinkClient *InClient, FGuid InSourceGuid) override;
  virtual void InitializeSettings(ULiveLinkSourceSettings *InSettings) override;
  virtual TSubclassOf<ULiveLinkSourceSettings> GetSettingsClass() const override;
  virtual void OnSettingsChanged(ULiveLinkSourceSettings *InSettings,
                                 const FPropertyChangedEvent &PropertyChangedEvent) override;
  virtual bool IsSourceStillValid() const override;
  virtual bool RequestSourceShutdown() override;
  virtual FText GetSourceType() const override;
  virtual FText GetSourceMachineName() const override;
  virtual FText GetSourceStatus() const override;
  /** Game thread, every engine frame: with bPoseAtEvaluationTime, pushes each glove's pose at the
   * engine's frame time (FApp::GetCurrentTime()), the time Live Link evaluates its subjects at. */
  virtual void Update() override;

  /** Re-centre (docs/calibration.md "Re-centre"): the wearer faces forward, arms hanging, and keeps
   * still about 1 s; blocks for that second, so call it off the game thread (e.g. AsyncTask).
   * True with OutHeadingChangeRad (how far the facing turned, clockwise seen from above); else
   * false and OutError says why (no pose calibration yet, the unit that moved). */
  bool Recenter(float &OutHeadingChangeRad, FString &OutError) const;

 private:
  /** Closes, then opens the device with the current settings and publishes the static data. */
  void Reopen();
  void PushStaticData(gk_side Side);
  /** On a stream thread, for every pose (skipped with bPoseAtEvaluationTime). */
  void OnSensorPose(const gk_hand_pose &Raw, const gk::unreal::HandBoneTransforms &Bones);
  /** Pushes one frame with the pose's time as its world time. */
  void PushFrame(const gk_hand_pose &Raw, const gk::unreal::HandBoneTransforms &Bones);
  FName SubjectName(gk_side Side) const;

  ILiveLinkClient *Client = nullptr;
  FGuid SourceGuid;
  FString DeviceUri;
  FString SubjectPrefix = TEXT("GloveKit");
  bool bAutoPoseCalibration = true;
  /** Read by the stream threads (PushFrame skips sensor-time frames when set) and Update(). */
  std::atomic<bool> bPoseAtEvaluationTime{true};
  /** Update()'s conversion buffers, one per side (game thread only). */
  gk::unreal::HandBoneTransforms EvaluationBones[2];
  FName SubjectNames[2];
  std::unique_ptr<gk::unreal::DeviceStream> Stream;
  FString OpenError;
  /** FPlatformTime::Seconds() minus gk_now_ns() at open, seconds, to put pose times on the engine's
   * clock. */
  double EngineMinusGloveKitClockSeconds = 0.0;
  std::atomic<bool> bShuttingDown{false};
  /** Set once the subjects' static data is pushed; frames before it are dropped. */
  std::atomic<bool> bStaticDataPushed{false};
};
