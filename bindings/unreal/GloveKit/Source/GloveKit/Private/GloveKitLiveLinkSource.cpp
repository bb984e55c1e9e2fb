// SPDX-License-Identifier: Apache-2.0
#include "GloveKitLiveLinkSource.h"

#include "GloveKitLiveLinkSourceSettings.h"
#include "GloveKitModule.h"
#include "HAL/PlatformProcess.h"
#include "HAL/PlatformTime.h"
#include "ILiveLinkClient.h"
#include "Misc/App.h"
#include "Roles/LiveLinkAnimationRole.h"
#include "Roles/LiveLinkAnimationTypes.h"

#include <string>

#define LOCTEXT_NAMESPACE "GloveKitLiveLinkSource"

FGloveKitLiveLinkSource::FGloveKitLiveLinkSource(const FString &InDeviceUri)
    : DeviceUri(InDeviceUri.IsEmpty() ? FString(TEXT("auto://")) : InDeviceUri) {}

FGloveKitLiveLinkSource::~FGloveKitLiveLinkSource() { RequestSourceShutdown(); }

void FGloveKitLiveLinkSource::ReceiveClient(ILiveLinkClient *InClient, FGuid InSourceGuid) {
  Client = InClient;
  SourceGuid = InSourceGuid;
  Reopen();
}

void FGloveKitLiveLinkSource::InitializeSettings(ULiveLinkSourceSettings *InSettings) {
  if (UGloveKitLiveLinkSourceSettings *Settings =
          Cast<UGloveKitLiveLinkSourceSettings>(InSettings)) {
    // The connection string recreates the source from a preset (UGloveKitLiveLinkSourceFactory).
    Settings->DeviceUri = DeviceUri;
    Settings->ConnectionString = DeviceUri;
    Settings->SubjectPrefix = SubjectPrefix;
    Settings->bAutoPoseCalibration = bAutoPoseCalibration;
    Settings->bPoseAtEvaluationTime = bPoseAtEvaluationTime.load();
  }
}

TSubclassOf<ULiveLinkSourceSettings> FGloveKitLiveLinkSource::GetSettingsClass() const {
  return UGloveKitLiveLinkSourceSettings::StaticClass();
}

void FGloveKitLiveLinkSource::OnSettingsChanged(ULiveLinkSourceSettings *InSettings,
                                                const FPropertyChangedEvent &PropertyChangedEvent) {
  ILiveLinkSource::OnSettingsChanged(InSettings, PropertyChangedEvent);
  const UGloveKitLiveLinkSourceSettings *Settings =
      Cast<UGloveKitLiveLinkSourceSettings>(InSettings);
  if (Settings == nullptr) {
    return;
  }
  bPoseAtEvaluationTime = Settings->bPoseAtEvaluationTime;  // no reopen: Update() reads it
  if (Settings->DeviceUri != DeviceUri || Settings->SubjectPrefix != SubjectPrefix ||
      Settings->bAutoPoseCalibration != bAutoPoseCalibration) {
    DeviceUri = Settings->DeviceUri.IsEmpty() ? FString(TEXT("auto://")) : Settings->DeviceUri;
    SubjectPrefix = Settings->SubjectPrefix;
    bAutoPoseCalibration = Settings->bAutoPoseCalibration;
    Reopen();
  }
}

void FGloveKitLiveLinkSource::Reopen() {
  if (Stream) {
    Stream->close();  // no PushFrame runs after this returns
  }
  if (Client != nullptr) {
    for (const FName &Name : SubjectNames) {
      if (!Name.IsNone()) {
        Client->RemoveSubject_AnyThread(FLiveLinkSubjectKey(SourceGuid, Name));
      }
    }
  }
  SubjectNames[GK_SIDE_LEFT] = FName(*(SubjectPrefix + TEXT("Left")));
  SubjectNames[GK_SIDE_RIGHT] = FName(*(SubjectPrefix + TEXT("Right")));
  OpenError.Empty();
  if (!FGloveKitModule::IsLibraryLoaded()) {
    OpenError = FGloveKitModule::GetLibraryError();
    return;
  }
  if (!Stream) {
    Stream = std::make_unique<gk::unreal::DeviceStream>();
  }
  EngineMinusGloveKitClockSeconds =
      FPlatformTime::Seconds() - static_cast<double>(gk_now_ns()) * 1e-9;

  gk::unreal::StreamOptions Options;
  Options.uri = TCHAR_TO_UTF8(*DeviceUri);
  Options.auto_pose_calibration = bAutoPoseCalibration;
  std::string Error;
  // The static data goes out before the first frame: the stream only starts inside open(), and
  // the sink drops frames until bStaticDataPushed is set.
  bStaticDataPushed = false;
  const bool bOpened = Stream->open(
      Options,
      [this](const gk_hand_pose &Raw, const gk::unreal::HandBoneTransforms &Bones) {
        OnSensorPose(Raw, Bones);
      },
      Error);
  if (!bOpened) {
    OpenError = UTF8_TO_TCHAR(Error.c_str());
    UE_LOG(LogGloveKit, Warning, TEXT("%s"), *OpenError);
    return;
  }
  for (const gk_side Side : {GK_SIDE_LEFT, GK_SIDE_RIGHT}) {
    if (Stream->has_side(Side)) {
      PushStaticData(Side);
    }
  }
  bStaticDataPushed = true;
}

FName FGloveKitLiveLinkSource::SubjectName(gk_side Side) const {
  return SubjectNames[Side == GK_SIDE_LEFT ? 0 : 1];
}

void FGloveKitLiveLinkSource::PushStaticData(gk_side Side) {
  if (Client == nullptr) {
    return;
  }
  const gk::unreal::HandSkeleton &Skeleton = Stream->skeleton();
  FLiveLinkStaticDataStruct StaticData(FLiveLinkSkeletonStaticData::StaticStruct());
  FLiveLinkSkeletonStaticData &SkeletonData = *StaticData.Cast<FLiveLinkSkeletonStaticData>();
  TArray<FName> BoneNames;
  TArray<int32> BoneParents;
  BoneNames.Reserve(gk::unreal::kBoneCount);
  BoneParents.Reserve(gk::unreal::kBoneCount);
  for (int32 Bone = 0; Bone < gk::unreal::kBoneCount; ++Bone) {
    BoneNames.Add(FName(UTF8_TO_TCHAR(Skeleton.bone_name[Bone])));
    BoneParents.Add(Skeleton.parent_of_bone[Bone]);
  }
  SkeletonData.SetBoneNames(BoneNames);
  SkeletonData.SetBoneParents(BoneParents);
  Client->PushSubjectStaticData_AnyThread(FLiveLinkSubjectKey(SourceGuid, SubjectName(Side)),
                                          ULiveLinkAnimationRole::StaticClass(),
                                          MoveTemp(StaticData));
}

void FGloveKitLiveLinkSource::OnSensorPose(const gk_hand_pose &Raw,
                                           const gk::unreal::HandBoneTransforms &Bones) {
  if (!bPoseAtEvaluationTime) {
    PushFrame(Raw, Bones);
  }
}

void FGloveKitLiveLinkSource::Update() {
  if (!bPoseAtEvaluationTime || !Stream || !Stream->is_open() || bShuttingDown ||
      !bStaticDataPushed) {
    return;
  }
  // The engine's time of this frame (FPlatformTime::Seconds() at its start), which Live Link
  // evaluates subjects at, on GloveKit's clock.
  const double GloveKitSeconds = FApp::GetCurrentTime() - EngineMinusGloveKitClockSeconds;
  const int64_t EvaluationNs = static_cast<int64_t>(GloveKitSeconds * 1e9);
  for (const gk_side Side : {GK_SIDE_LEFT, GK_SIDE_RIGHT}) {
    gk_hand_pose Raw = GK_HAND_POSE_INIT;
    // No pose for that time (the stream is late or stopped): nothing is pushed, Live Link keeps
    // the subject's last frame rather than a stale one stamped as current.
    if (Stream->has_side(Side) && Stream->pose_at(Side, EvaluationNs, Raw, EvaluationBones[Side])) {
      PushFrame(Raw, EvaluationBones[Side]);
    }
  }
}

void FGloveKitLiveLinkSource::PushFrame(const gk_hand_pose &Raw,
                                        const gk::unreal::HandBoneTransforms &Bones) {
  if (Client == nullptr || bShuttingDown || !bStaticDataPushed) {
    return;
  }
  FLiveLinkFrameDataStruct FrameData(FLiveLinkAnimationFrameData::StaticStruct());
  FLiveLinkAnimationFrameData &Animation = *FrameData.Cast<FLiveLinkAnimationFrameData>();
  Animation.Transforms.Reserve(gk::unreal::kBoneCount);
  for (const gk::unreal::Transform &T : Bones.parent_from_bone_cm) {
    // GloveKitFrame.h has already converted axes, handedness and units; FQuat takes (x, y, z, w).
    Animation.Transforms.Add(
        FTransform(FQuat(T.rotation.x, T.rotation.y, T.rotation.z, T.rotation.w),
                   FVector(T.translation.x, T.translation.y, T.translation.z), FVector::OneVector));
  }
  // The pose's sample time, moved from GloveKit's host clock onto FPlatformTime::Seconds().
  Animation.WorldTime =
      FLiveLinkWorldTime(static_cast<double>(Raw.t_ns) * 1e-9 + EngineMinusGloveKitClockSeconds);
  Animation.MetaData.StringMetaData.Add(
      TEXT("GloveKitFrameIndex"),
      FString::Printf(TEXT("%llu"), static_cast<unsigned long long>(Raw.index)));
  Client->PushSubjectFrameData_AnyThread(FLiveLinkSubjectKey(SourceGuid, SubjectName(Bones.side)),
                                         MoveTemp(FrameData));
}

bool FGloveKitLiveLinkSource::IsSourceStillValid() const { return Stream && Stream->is_valid(); }

bool FGloveKitLiveLinkSource::Recenter(float &OutHeadingChangeRad, FString &OutError) const {
  std::string Error;
  if (!Stream || !Stream->recenter(OutHeadingChangeRad, Error)) {
    OutError = Stream ? FString(UTF8_TO_TCHAR(Error.c_str())) : FString(TEXT("no device is open"));
    return false;
  }
  return true;
}

bool FGloveKitLiveLinkSource::RequestSourceShutdown() {
  bShuttingDown = true;
  if (Stream) {
    Stream->close();
  }
  Client = nullptr;
  return true;
}

FText FGloveKitLiveLinkSource::GetSourceType() const { return LOCTEXT("SourceType", "GloveKit"); }

FText FGloveKitLiveLinkSource::GetSourceMachineName() const { return FText::FromString(DeviceUri); }

FText FGloveKitLiveLinkSource::GetSourceStatus() const {
  if (!OpenError.IsEmpty()) {
    return FText::FromString(OpenError);
  }
  if (!Stream) {
    return LOCTEXT("NotOpen", "Not open");
  }
  return FText::FromString(UTF8_TO_TCHAR(Stream->status_text().c_str()));
}

#undef LOCTEXT_NAMESPACE
