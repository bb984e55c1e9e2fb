/* SPDX-License-Identifier: Apache-2.0 */
// The GloveKit runtime module: loads libglovekit when the plugin starts and checks that its
// version serves the header the plugin was built against.
#pragma once

#include "CoreMinimal.h"
#include "Modules/ModuleInterface.h"

DECLARE_LOG_CATEGORY_EXTERN(LogGloveKit, Log, All);

class GLOVEKIT_API FGloveKitModule : public IModuleInterface {
 public:
  virtual void StartupModule() override;
  virtual void ShutdownModule() override;

  /** True once libglovekit is loaded and its version is compatible; sources refuse to open
   * otherwise. */
  static bool IsLibraryLoaded();

  /** Why the library is not usable, for the Live Link panel; empty when it is. */
  static FString GetLibraryError();

 private:
  void *LibraryHandle = nullptr;
};
