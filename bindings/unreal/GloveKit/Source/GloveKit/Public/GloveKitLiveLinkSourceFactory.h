/* SPDX-License-Identifier: Apache-2.0 */
// Puts "GloveKit" in the Live Link panel's Add Source menu, and recreates sources from presets
// (the connection string is the device URI).
#pragma once

#include "CoreMinimal.h"
#include "LiveLinkSourceFactory.h"

#include "GloveKitLiveLinkSourceFactory.generated.h"

UCLASS()
class GLOVEKIT_API UGloveKitLiveLinkSourceFactory : public ULiveLinkSourceFactory {
  GENERATED_BODY()

 public:
  virtual FText GetSourceDisplayName() const override;
  virtual FText GetSourceTooltip() const override;
  virtual EMenuType GetMenuType() const override;
  virtual TSharedPtr<ILiveLinkSource> CreateSource(const FString &ConnectionString) const override;
};
