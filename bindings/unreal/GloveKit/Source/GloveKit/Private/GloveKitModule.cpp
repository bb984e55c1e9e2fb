// SPDX-License-Identifier: Apache-2.0
#include "GloveKitModule.h"

#include "GloveKitSkeleton.h"
#include "HAL/PlatformProcess.h"
#include "Interfaces/IPluginManager.h"
#include "Misc/Paths.h"

#include <string>

DEFINE_LOG_CATEGORY(LogGloveKit);

namespace {
bool GLibraryLoaded = false;
FString GLibraryError;
}  // namespace

void FGloveKitModule::StartupModule() {
  // The library is staged next to the module's binary (GloveKit.Build.cs, RuntimeDependencies).
  // Loading it by full path first makes the delay-loaded import resolve on Windows and gives a
  // clear message when it is missing.
  const TSharedPtr<IPlugin> Plugin = IPluginManager::Get().FindPlugin(TEXT("GloveKit"));
  const FString BinariesDir = Plugin.IsValid()
                                  ? FPaths::Combine(Plugin->GetBaseDir(), TEXT("Binaries"),
                                                    FPlatformProcess::GetBinariesSubdirectory())
                                  : FString();
  const FString LibraryPath = FPaths::Combine(BinariesDir, TEXT(GLOVEKIT_LIBRARY_NAME));
  LibraryHandle = FPlatformProcess::GetDllHandle(*LibraryPath);
  if (LibraryHandle == nullptr) {
    GLibraryError = FString::Printf(
        TEXT("GloveKit: could not load %s (is it staged? see the plugin's README)"), *LibraryPath);
    UE_LOG(LogGloveKit, Error, TEXT("%s"), *GLibraryError);
    return;
  }
  std::string VersionError;
  if (!gk::unreal::library_version_compatible(gk_version(), VersionError)) {
    GLibraryError = UTF8_TO_TCHAR(VersionError.c_str());
    UE_LOG(LogGloveKit, Error, TEXT("%s"), *GLibraryError);
    return;
  }
  GLibraryLoaded = true;
  GLibraryError.Empty();
  UE_LOG(LogGloveKit, Log, TEXT("GloveKit: libglovekit %s loaded from %s"),
         UTF8_TO_TCHAR(gk_version_string()), *LibraryPath);
}

void FGloveKitModule::ShutdownModule() {
  GLibraryLoaded = false;
  if (LibraryHandle != nullptr) {
    FPlatformProcess::FreeDllHandle(LibraryHandle);
    LibraryHandle = nullptr;
  }
}

bool FGloveKitModule::IsLibraryLoaded() { return GLibraryLoaded; }

FString FGloveKitModule::GetLibraryError() { return GLibraryError; }

IMPLEMENT_MODULE(FGloveKitModule, GloveKit)
