// SPDX-License-Identifier: Apache-2.0
// hid:// through hidapi and the C API on a machine with no HID glove (none can be presented
// here: no USB in the kernel, no uhid): enumeration finds nothing, opening says what was looked
// for and what to check, malformed URIs are refused naming the problem.
#include <glovekit/glovekit.h>
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "transport/hid_stream.hpp"

namespace {

class HidApi : public ::testing::Test {
 protected:
  void SetUp() override { ASSERT_EQ(gk_init(nullptr), GK_OK); }
  void TearDown() override { ASSERT_EQ(gk_shutdown(), GK_OK); }
};

bool contains(const std::string &text, const std::string &part) {
  return text.find(part) != std::string::npos;
}

TEST(HidEnumerate, NoGloveGivesAnEmptyList) {
  ASSERT_TRUE(gk::transport::hid_backend_available());
  EXPECT_TRUE(gk::transport::enumerate_hid(GK_HID_VENDOR_ID, GK_HID_PRODUCT_ID).empty());
  // The whole bus, filtered to GloveKit interfaces: none either (and no crash on a machine
  // without /dev/hidraw).
  EXPECT_TRUE(gk::transport::enumerate_hid(0, 0).empty());
}

TEST_F(HidApi, EnumerateDevicesListsNoHidGlove) {
  std::uint32_t count = 0;
  ASSERT_EQ(gk_enumerate_devices(nullptr, 0, &count), GK_OK);
  std::vector<gk_device_info> infos(count);
  for (auto &i : infos) i.struct_size = sizeof i;
  ASSERT_EQ(gk_enumerate_devices(infos.data(), count, &count), GK_OK);
  for (std::uint32_t i = 0; i < count; ++i) {
    EXPECT_NE(std::string(infos[i].uri).rfind("hid://", 0), 0u) << infos[i].uri;
  }
}

TEST_F(HidApi, OpenWithNoGloveIsNotFoundWithWhatToCheck) {
  for (const char *uri : {"hid://1209:0001", "hid://", "hid://1209:7e57", "hid://1209:0001/GK-1"}) {
    gk_device *device = reinterpret_cast<gk_device *>(1);
    EXPECT_EQ(gk_device_open(&device, uri), GK_ERROR_NOT_FOUND) << uri;
    EXPECT_EQ(device, nullptr);
    const std::string message = gk_last_error_message();
    const std::string ids = std::string(uri) == "hid://1209:7e57" ? "1209:7e57" : "1209:0001";
    EXPECT_TRUE(contains(message, "no GloveKit glove with USB ID " + ids + " is connected"))
        << message;
    EXPECT_TRUE(contains(message, "plugged in")) << message;
#if defined(__linux__)
    EXPECT_TRUE(contains(message, "udev rule 70-glovekit.rules installed")) << message;
#endif
  }
}

TEST_F(HidApi, MalformedUrisAreInvalidArguments) {
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"hid://1209", "no ':' between vendor and product ID"},
      {"hid://zz:0001", "vendor ID 'zz' is not 1 to 4 hex digits"},
      {"hid://1209:10000", "product ID '10000' is not 1 to 4 hex digits"},
      {"hid://0:1", "vendor ID 0 names no device"},
      {"hid://1209:0001/", "empty serial number after '/'"},
      {"hid://1209:0001?baud=115200", "hid:// does not take the parameter 'baud'"},
      {"hid://1209:0001/%zz", "bad percent escape"},
  };
  for (const auto &[uri, expected] : cases) {
    gk_device *device = nullptr;
    EXPECT_EQ(gk_device_open(&device, uri.c_str()), GK_ERROR_INVALID_ARGUMENT) << uri;
    EXPECT_EQ(device, nullptr);
    const std::string message = gk_last_error_message();
    EXPECT_TRUE(contains(message, expected)) << uri << " -> " << message;
  }
}

TEST_F(HidApi, UnknownSchemeListsHid) {
  gk_device *device = nullptr;
  EXPECT_EQ(gk_device_open(&device, "usb://1209:0001"), GK_ERROR_INVALID_ARGUMENT);
  EXPECT_TRUE(contains(gk_last_error_message(), "hid://")) << gk_last_error_message();
}

}  // namespace
