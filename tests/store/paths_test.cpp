// SPDX-License-Identifier: Apache-2.0
// Configuration directory resolution and file names.
#include <gtest/gtest.h>

#include <cstdlib>
#include <map>

#include "store/calibration_store.hpp"
#include "store/paths.hpp"

namespace gk::store {
namespace {

std::map<std::string, std::string> g_env;  // the fake environment of FakeEnv

std::optional<std::string> fake_env(const char *name) {
  const auto it = g_env.find(name);
  if (it == g_env.end()) return std::nullopt;
  return it->second;
}

std::string resolve(std::map<std::string, std::string> env) {
  g_env = std::move(env);
  const ConfigDirResult r = config_directory(fake_env);
  return r.directory ? r.directory->string() : "error: " + r.error->message;
}

TEST(StoreConfigDirectory, ResolutionOrderOnLinux) {
  EXPECT_EQ(
      resolve({{"GLOVEKIT_CONFIG_DIR", "/srv/gk"}, {"XDG_CONFIG_HOME", "/x"}, {"HOME", "/home/u"}}),
      "/srv/gk");
  EXPECT_EQ(resolve({{"XDG_CONFIG_HOME", "/x/cfg"}, {"HOME", "/home/u"}}), "/x/cfg/glovekit");
  EXPECT_EQ(resolve({{"HOME", "/home/u"}}), "/home/u/.config/glovekit");
  // Empty counts as unset; a relative XDG_CONFIG_HOME is ignored (XDG Base Directory spec).
  EXPECT_EQ(resolve({{"GLOVEKIT_CONFIG_DIR", ""}, {"XDG_CONFIG_HOME", ""}, {"HOME", "/home/u"}}),
            "/home/u/.config/glovekit");
  EXPECT_EQ(resolve({{"XDG_CONFIG_HOME", "relative/cfg"}, {"HOME", "/home/u"}}),
            "/home/u/.config/glovekit");
  const std::string none = resolve({});
  EXPECT_EQ(none.rfind("error: no configuration directory", 0), 0u) << none;
}

TEST(StoreConfigDirectory, ProcessEnvironment) {
  ASSERT_EQ(::setenv("GLOVEKIT_CONFIG_DIR", "/tmp/gk-env-test", 1), 0);
  auto opened = CalibrationStore::from_environment();
  ASSERT_TRUE(opened.store.has_value());
  EXPECT_EQ(opened.store->directory(), std::filesystem::path("/tmp/gk-env-test"));
  ASSERT_EQ(::unsetenv("GLOVEKIT_CONFIG_DIR"), 0);
  ASSERT_EQ(::setenv("XDG_CONFIG_HOME", "/tmp/gk-xdg-test", 1), 0);
  opened = CalibrationStore::from_environment();
  ASSERT_TRUE(opened.store.has_value());
  EXPECT_EQ(opened.store->directory(), std::filesystem::path("/tmp/gk-xdg-test/glovekit"));
  EXPECT_EQ(opened.store->path_for("GK-1", skeleton::Side::Right),
            std::filesystem::path("/tmp/gk-xdg-test/glovekit/calibration-GK-1-right.json"));
  ASSERT_EQ(::unsetenv("XDG_CONFIG_HOME"), 0);
}

TEST(StoreFileNames, SerialIsSanitised) {
  EXPECT_EQ(sanitize_serial("GK-2026_0001"), "GK-2026_0001");
  EXPECT_EQ(sanitize_serial("GK/01 A.b"), "GK_01_A_b");
  EXPECT_EQ(sanitize_serial("../../etc/passwd"), "______etc_passwd");
  EXPECT_EQ(sanitize_serial("a\\b:c*?\"<>|"), "a_b_c______");
  EXPECT_EQ(calibration_file_name("GK/01", skeleton::Side::Left), "calibration-GK_01-left.json");
  EXPECT_EQ(calibration_file_name("X", skeleton::Side::Right), "calibration-X-right.json");
}

}  // namespace
}  // namespace gk::store
