// SPDX-License-Identifier: Apache-2.0
// The googletest fixture of the C API tests whose devices read and write the calibration store:
// each test gets a fresh GLOVEKIT_CONFIG_DIR (never the user's ~/.config), an initialised
// library and one device that the fixture opens and closes.
#pragma once

#include <glovekit/glovekit.h>
#include <gtest/gtest.h>
#include <stdlib.h>

#include <cstdlib>
#include <filesystem>
#include <string>
#include <system_error>
#include <utility>

namespace gk::test {

class ConfigDirApiTest : public ::testing::Test {
 protected:
  /// @p tag names the directory: <TMPDIR, or /tmp>/gk_<tag>_XXXXXX.
  explicit ConfigDirApiTest(std::string tag) : tag_(std::move(tag)) {}

  void SetUp() override {
    const char *tmp = std::getenv("TMPDIR");
    std::string pattern = std::string(tmp != nullptr ? tmp : "/tmp") + "/gk_" + tag_ + "_XXXXXX";
    ASSERT_NE(::mkdtemp(pattern.data()), nullptr);
    dir_ = pattern;
    // The default directory of every open in this process: never the user's ~/.config.
    ASSERT_EQ(::setenv("GLOVEKIT_CONFIG_DIR", dir_.c_str(), 1), 0);
    ASSERT_EQ(gk_init(nullptr), GK_OK);
  }
  void TearDown() override {
    close();
    EXPECT_EQ(gk_shutdown(), GK_OK);
    std::error_code ec;
    std::filesystem::remove_all(dir_, ec);
  }
  /// Closes the device open before, if any, and opens @p uri.
  void open(const std::string &uri) {
    close();
    ASSERT_EQ(gk_device_open(&device_, uri.c_str()), GK_OK) << gk_last_error_message();
  }
  void close() {
    if (device_ != nullptr) {
      before_close();
      EXPECT_EQ(gk_device_close(device_), GK_OK);
    }
    device_ = nullptr;
  }
  /// Runs on the open device just before it is closed (a test that set callbacks clears them).
  virtual void before_close() {}

  std::filesystem::path dir_;
  gk_device *device_ = nullptr;

 private:
  std::string tag_;
};

}  // namespace gk::test
