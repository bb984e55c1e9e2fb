// SPDX-License-Identifier: Apache-2.0
// The staged plugin (target gk_unreal_stage) has the files GloveKit.Build.cs looks for, and the
// staged libglovekit loads and is the version of the header the plugin compiles against.
#include <dlfcn.h>
#include <glovekit/glovekit.h>
#include <gtest/gtest.h>

#include <cstdint>
#include <filesystem>
#include <string>

#ifndef GK_UNREAL_STAGE_DIR
#error "GK_UNREAL_STAGE_DIR: the staged plugin (bindings/unreal/CMakeLists.txt)"
#endif

namespace {

namespace fs = std::filesystem;

TEST(UnrealStage, ThePluginIsStagedWithTheSdkWhereBuildCsLooks) {
  const fs::path plugin(GK_UNREAL_STAGE_DIR);
  const fs::path sdk = plugin / "Source" / "ThirdParty" / "GloveKit";
  const fs::path lib = sdk / "lib" / "Linux" / "x86_64-unknown-linux-gnu";
  for (const fs::path &p :
       {plugin / "GloveKit.uplugin", plugin / "Source" / "GloveKit" / "GloveKit.Build.cs",
        plugin / "Source" / "GloveKit" / "Public" / "GloveKitFrame.h",
        sdk / "include" / "glovekit" / "glovekit.h", sdk / "include" / "glovekit" / "firmware.h",
        lib / "libglovekit.so", lib / "libglovekit.so.0"}) {
    EXPECT_TRUE(fs::is_regular_file(p)) << p;
  }
}

TEST(UnrealStage, TheStagedLibraryLoadsAndIsTheHeadersVersion) {
  // Appended, not `std::string(...) + "..."`: GCC 12 warns falsely (-Warray-bounds) about the
  // inlined copy of that temporary.
  std::string path = GK_UNREAL_STAGE_DIR;
  path += "/Source/ThirdParty/GloveKit/lib/Linux/x86_64-unknown-linux-gnu/libglovekit.so.0";
  void *handle = dlopen(path.c_str(), RTLD_NOW | RTLD_LOCAL);
  ASSERT_NE(handle, nullptr) << dlerror();
  using VersionFn = uint32_t (*)();
  const auto version = reinterpret_cast<VersionFn>(dlsym(handle, "gk_version"));
  ASSERT_NE(version, nullptr) << dlerror();
  EXPECT_EQ(version(), static_cast<uint32_t>(GK_VERSION));
  dlclose(handle);
}

}  // namespace
