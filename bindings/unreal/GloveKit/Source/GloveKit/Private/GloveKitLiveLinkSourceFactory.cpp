// SPDX-License-Identifier: Apache-2.0
#include "GloveKitLiveLinkSourceFactory.h"

#include "GloveKitLiveLinkSource.h"

#define LOCTEXT_NAMESPACE "GloveKitLiveLinkSourceFactory"

FText UGloveKitLiveLinkSourceFactory::GetSourceDisplayName() const {
  return LOCTEXT("SourceDisplayName", "GloveKit");
}

FText UGloveKitLiveLinkSourceFactory::GetSourceTooltip() const {
  return LOCTEXT("SourceTooltip",
                 "GloveKit gloves: one animation subject per hand. Opens auto:// (the local "
                 "GloveKit service if one runs, else the simulated gloves); set the device URI "
                 "in the source's settings.");
}

ULiveLinkSourceFactory::EMenuType UGloveKitLiveLinkSourceFactory::GetMenuType() const {
  // A plain entry: the source opens auto:// at once and its details panel edits the URI.
  return EMenuType::MenuEntry;
}

TSharedPtr<ILiveLinkSource> UGloveKitLiveLinkSourceFactory::CreateSource(
    const FString &ConnectionString) const {
  // The connection string is the device URI (empty: auto://), as InitializeSettings stores it.
  return MakeShared<FGloveKitLiveLinkSource>(ConnectionString.TrimStartAndEnd());
}

#undef LOCTEXT_NAMESPACE
