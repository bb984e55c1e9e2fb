// SPDX-License-Identifier: Apache-2.0
// The device API against real recordings made with the real encoder: every value is known.
#include <glovekit/glovekit.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <string>
#include <thread>
#include <vector>

#include "support/synthetic_recording.hpp"

namespace {

class DeviceApi : public ::testing::Test {
 protected:
  void SetUp() override { ASSERT_EQ(gk_init(nullptr), GK_OK); }
  void TearDown() override { ASSERT_EQ(gk_shutdown(), GK_OK); }
};

gk_frame new_frame() {
  gk_frame f{};
  f.struct_size = sizeof f;
  return f;
}

TEST_F(DeviceApi, InvalidUrisFailWithTheRightCodeAndAMessage) {
  gk_device *d = reinterpret_cast<gk_device *>(0x1);
  EXPECT_EQ(gk_device_open(&d, "nonsense"), GK_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(d, nullptr);
  EXPECT_NE(std::string(gk_last_error_message()).find("not a device URI"), std::string::npos);
  EXPECT_EQ(gk_device_open(&d, "warp://x"), GK_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(std::string(gk_last_error_message()).find("warp"), std::string::npos);
  EXPECT_EQ(gk_device_open(&d, "replay://"), GK_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(gk_device_open(&d, "replay:///nonexistent/x.gkrec"), GK_ERROR_NOT_FOUND);
  EXPECT_NE(std::string(gk_last_error_message()).find("/nonexistent/x.gkrec"), std::string::npos);
  EXPECT_EQ(gk_device_open(&d, "replay:///tmp/x.gkrec?speed=2"), GK_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(gk_device_open(&d, nullptr), GK_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(gk_device_open(nullptr, "sim://"), GK_ERROR_INVALID_ARGUMENT);
}

TEST_F(DeviceApi, CorruptRecordingIsRefusedNamingTheOffset) {
  const auto path = gk::test::temp_path("api_corrupt.gkrec");
  ASSERT_TRUE(gk::test::write_recording(path, 10));
  auto bytes = gk::test::read_file(path);
  ASSERT_GT(bytes.size(), 7u);
  bytes.erase(bytes.end() - 7, bytes.end());  // a record cut short
  gk::test::write_file(path, bytes);
  gk_device *d = nullptr;
  EXPECT_EQ(gk_device_open(&d, ("replay://" + path).c_str()), GK_ERROR_CORRUPT_DATA);
  EXPECT_NE(std::string(gk_last_error_message()).find("byte offset"), std::string::npos)
      << gk_last_error_message();
  EXPECT_EQ(gk::test::read_file(path).size(), bytes.size());  // the file is left as it was
  std::remove(path.c_str());
}

TEST_F(DeviceApi, ReplayDeliversEveryFrameInSIUnits) {
  const auto path = gk::test::temp_path("api_replay.gkrec");
  ASSERT_TRUE(gk::test::write_recording(path, 50));
  gk_device *d = nullptr;
  ASSERT_EQ(gk_device_open(&d, ("replay://" + path + "?realtime=0").c_str()), GK_OK)
      << gk_last_error_message();
  EXPECT_EQ(gk_device_has_side(d, GK_SIDE_RIGHT), 1);
  EXPECT_EQ(gk_device_has_side(d, GK_SIDE_LEFT), 0);
  gk_glove_info info{};
  info.struct_size = sizeof info;
  ASSERT_EQ(gk_device_get_glove_info(d, GK_SIDE_RIGHT, &info), GK_OK);
  EXPECT_STREQ(info.serial, "TEST-R");
  EXPECT_EQ(info.firmware_version, GK_MAKE_VERSION(1, 2, 3));
  EXPECT_EQ(info.unit_count, 18u);
  EXPECT_FLOAT_EQ(info.rate_hz, 100.0f);
  gk_frame f = new_frame();
  EXPECT_EQ(gk_device_get_latest_frame(d, GK_SIDE_RIGHT, &f), GK_ERROR_TIMEOUT);
  EXPECT_EQ(gk_device_get_latest_frame(d, GK_SIDE_LEFT, &f), GK_ERROR_NOT_FOUND);

  ASSERT_EQ(gk_device_start(d), GK_OK);
  EXPECT_EQ(gk_device_start(d), GK_ERROR_BAD_STATE);
  std::uint64_t last = 0;
  std::vector<gk_frame> frames;
  for (;;) {
    const gk_result r = gk_device_wait_frame(d, GK_SIDE_RIGHT, last, 2'000'000'000, &f);
    if (r == GK_ERROR_DISCONNECTED) break;
    ASSERT_EQ(r, GK_OK) << gk_last_error_message();
    // A fast replay may overwrite frames between waits: indices only grow.
    EXPECT_GT(f.index, last);
    last = f.index;
    frames.push_back(f);
  }
  EXPECT_EQ(last, 50u);
  const gk_frame &final_frame = frames.back();
  EXPECT_EQ(final_frame.sequence, 49u);
  EXPECT_EQ(final_frame.device_time_us, 1'000'000 + 49 * 10'000);
  EXPECT_EQ(final_frame.unit_count, 18u);
  const gk_unit_sample &hand = final_frame.units[GK_SEGMENT_HAND];
  EXPECT_NEAR(hand.accel_m_s2[2], 9.80665, 1e-3);  // 2048 counts at +-16 g
  EXPECT_NEAR(hand.accel_m_s2[0], 2 * 9.80665 / 2048, 1e-5);
  // The gyro: 49 counts at 16.4 LSB per deg/s, less the engine's online gyro bias
  // (docs/calibration.md, "What counts as still"): the synthetic ramp of 1 count per frame under
  // a constant accelerometer passes the stillness tests, so part of it is taken for an offset,
  // never more than the largest plausible one (10 deg/s); the axes that read 0 stay 0.
  const double converted_rad_s = 49 / 16.4 * 3.14159265 / 180;
  EXPECT_LE(hand.gyro_rad_s[0], converted_rad_s + 1e-5);
  EXPECT_GE(hand.gyro_rad_s[0], converted_rad_s - 10.0 * 3.14159265 / 180);
  EXPECT_NEAR(hand.gyro_rad_s[1], 0.0, 1e-7);
  EXPECT_NEAR(hand.gyro_rad_s[2], 0.0, 1e-7);
  // AK8963 y (200 counts * 0.15 uT) is the accelerometer's x axis.
  EXPECT_NEAR(hand.mag_uT[0], 30.0, 1e-4);
  EXPECT_NEAR(hand.mag_uT[1], 0.0, 1e-4);
  EXPECT_TRUE(hand.flags & GK_UNIT_FLAG_UNCALIBRATED);
  EXPECT_FALSE(hand.flags & GK_UNIT_FLAG_MISSING);

  gk_stats s{};
  s.struct_size = sizeof s;
  ASSERT_EQ(gk_device_get_stats(d, GK_SIDE_RIGHT, &s), GK_OK);
  EXPECT_EQ(s.frames, 50u);
  EXPECT_EQ(s.crc_errors, 0u);
  EXPECT_EQ(s.gaps, 0u);
  EXPECT_GT(s.bytes, 50u * 300u);
  EXPECT_EQ(gk_device_stop(d), GK_OK);
  EXPECT_EQ(gk_device_close(d), GK_OK);
  std::remove(path.c_str());
}

struct CallbackLog {
  std::atomic<int> frames{0};
  std::atomic<std::uint64_t> last_index{0};
  gk_device *device = nullptr;
  std::atomic<bool> right_device{true};
};

void on_frame(gk_device *device, const gk_frame *frame, void *payload) {
  auto *log = static_cast<CallbackLog *>(payload);
  if (device != log->device) log->right_device = false;
  log->last_index = frame->index;
  ++log->frames;
}

TEST_F(DeviceApi, CallbackSeesEveryFrameAndRecordingReplaysIdentically) {
  const auto path = gk::test::temp_path("api_cb.gkrec");
  const auto copy = gk::test::temp_path("api_cb_copy.gkrec");
  ASSERT_TRUE(gk::test::write_recording(path, 40));
  gk_device *d = nullptr;
  ASSERT_EQ(gk_device_open(&d, ("replay://" + path + "?realtime=0").c_str()), GK_OK);
  CallbackLog log;
  log.device = d;
  ASSERT_EQ(gk_device_set_frame_callback(d, &on_frame, &log), GK_OK);
  ASSERT_EQ(gk_device_record_start(d, copy.c_str()), GK_OK);
  EXPECT_EQ(gk_device_record_start(d, copy.c_str()), GK_ERROR_BAD_STATE);
  ASSERT_EQ(gk_device_start(d), GK_OK);
  gk_frame f = new_frame();
  while (gk_device_wait_frame(d, GK_SIDE_RIGHT, 40 - 1, 2'000'000'000, &f) == GK_ERROR_TIMEOUT) {
  }
  ASSERT_EQ(gk_device_stop(d), GK_OK);
  ASSERT_EQ(gk_device_record_stop(d), GK_OK);
  EXPECT_EQ(gk_device_record_stop(d), GK_ERROR_BAD_STATE);
  EXPECT_EQ(log.frames.load(), 40);
  EXPECT_TRUE(log.right_device.load());
  ASSERT_EQ(gk_device_close(d), GK_OK);

  // The copy replays to the same frames (values and device times) as the original.
  gk_device *again = nullptr;
  ASSERT_EQ(gk_device_open(&again, ("replay://" + copy + "?realtime=0").c_str()), GK_OK)
      << gk_last_error_message();
  CallbackLog log2;
  log2.device = again;
  ASSERT_EQ(gk_device_set_frame_callback(again, &on_frame, &log2), GK_OK);
  ASSERT_EQ(gk_device_start(again), GK_OK);
  while (gk_device_wait_frame(again, GK_SIDE_RIGHT, 0, 2'000'000'000, &f) == GK_OK &&
         f.index < 40) {
  }
  gk_frame last = new_frame();
  ASSERT_EQ(gk_device_get_latest_frame(again, GK_SIDE_RIGHT, &last), GK_OK);
  EXPECT_EQ(last.sequence, 39u);
  // A frame is visible to gk_device_wait_frame() before its callback has returned; stop() joins
  // the stream thread, so every callback has counted (as in the first half above).
  ASSERT_EQ(gk_device_stop(again), GK_OK);
  EXPECT_EQ(log2.frames.load(), 40);
  gk_device_close(again);
  std::remove(path.c_str());
  std::remove(copy.c_str());
}

TEST_F(DeviceApi, ArgumentChecks) {
  gk_frame f = new_frame();
  EXPECT_EQ(gk_device_get_latest_frame(nullptr, GK_SIDE_RIGHT, &f), GK_ERROR_INVALID_ARGUMENT);
  const auto path = gk::test::temp_path("api_args.gkrec");
  ASSERT_TRUE(gk::test::write_recording(path, 2));
  gk_device *d = nullptr;
  ASSERT_EQ(gk_device_open(&d, ("replay://" + path).c_str()), GK_OK);
  gk_frame small = new_frame();
  small.struct_size = 8;
  EXPECT_EQ(gk_device_get_latest_frame(d, GK_SIDE_RIGHT, &small), GK_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(std::string(gk_last_error_message()).find("struct_size"), std::string::npos);
  EXPECT_EQ(gk_device_get_latest_frame(d, static_cast<gk_side>(7), &f), GK_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(gk_device_wait_frame(d, GK_SIDE_RIGHT, 0, -1, &f), GK_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(gk_device_wait_frame(d, GK_SIDE_RIGHT, 0, 1000, &f), GK_ERROR_TIMEOUT);
  EXPECT_EQ(gk_device_record_start(d, ""), GK_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(gk_device_record_start(d, "/nonexistent-dir/x.gkrec"), GK_ERROR_IO);
  EXPECT_NE(std::string(gk_last_error_message()).find("/nonexistent-dir/x.gkrec"),
            std::string::npos);
  EXPECT_EQ(gk_device_close(d), GK_OK);
  EXPECT_EQ(gk_device_close(nullptr), GK_OK);
  std::remove(path.c_str());
}

TEST_F(DeviceApi, EnumerateUsesTheTwoCallIdiom) {
  uint32_t count = 0;
  ASSERT_EQ(gk_enumerate_devices(nullptr, 0, &count), GK_OK);
  ASSERT_GE(count, 1u);
  std::vector<gk_device_info> infos(count);
  for (auto &i : infos) i.struct_size = sizeof i;
  ASSERT_EQ(gk_enumerate_devices(infos.data(), count, &count), GK_OK);
  // Gloves found on this machine come first; the simulator is always there.
  EXPECT_TRUE(std::any_of(infos.begin(), infos.end(),
                          [](const gk_device_info &i) { return std::string(i.uri) == "sim://"; }));
  EXPECT_EQ(gk_enumerate_devices(nullptr, 0, nullptr), GK_ERROR_INVALID_ARGUMENT);
}

TEST(DeviceApiUninitialised, OpenNeedsInit) {
  gk_device *d = nullptr;
  EXPECT_EQ(gk_device_open(&d, "sim://"), GK_ERROR_NOT_INITIALIZED);
}

}  // namespace

namespace {

std::string uri_of(const gk_device *d) {
  uint32_t length = 0;
  char buffer[GK_URI_CAPACITY] = {};
  EXPECT_EQ(gk_device_get_uri(d, buffer, sizeof buffer, &length), GK_OK) << gk_last_error_message();
  EXPECT_EQ(std::string(buffer).size(), length);
  return buffer;
}

// gk_stats::rate_hz is the rate over the last second; a stream shorter than one second (a
// `glovekit stream --frames 30`) used to end with 0 Hz in its statistics. Now it is the rate over
// the frames so far: not 0, and no faster than the simulator's 100 Hz real-time pace allows.
TEST_F(DeviceApi, TheRateIsKnownBeforeTheFirstSecond) {
  gk_device *d = nullptr;
  ASSERT_EQ(gk_device_open(&d, "sim://?side=left&rate=100"), GK_OK) << gk_last_error_message();
  ASSERT_EQ(gk_device_start(d), GK_OK);
  gk_frame f = new_frame();
  std::uint64_t last = 0;
  while (last < 30) {
    ASSERT_EQ(gk_device_wait_frame(d, GK_SIDE_LEFT, last, 5'000'000'000, &f), GK_OK);
    last = f.index;
  }
  gk_stats s{};
  s.struct_size = sizeof s;
  ASSERT_EQ(gk_device_get_stats(d, GK_SIDE_LEFT, &s), GK_OK);
  // (The statistics are updated after the read that brought frame 30 is processed, so they may
  // still count 29: the count is not what this test is about.)
  EXPECT_GT(s.rate_hz, 0.0);
  EXPECT_LT(s.rate_hz, 150.0);
  EXPECT_EQ(gk_device_stop(d), GK_OK);
  EXPECT_EQ(gk_device_close(d), GK_OK);
}

TEST_F(DeviceApi, GetUriSaysWhatWasOpenedAndChecksItsArguments) {
  gk_device *d = nullptr;
  const std::string uri = "sim://?realtime=0&side=left&seed=3";
  ASSERT_EQ(gk_device_open(&d, uri.c_str()), GK_OK) << gk_last_error_message();
  EXPECT_EQ(uri_of(d), uri);
  uint32_t length = 7;
  char small[8] = "xxxxxxx";
  EXPECT_EQ(gk_device_get_uri(nullptr, small, sizeof small, &length), GK_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(std::string(gk_last_error_message()).find("device"), std::string::npos);
  EXPECT_EQ(gk_device_get_uri(d, small, sizeof small, nullptr), GK_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(std::string(gk_last_error_message()).find("out_length"), std::string::npos);
  EXPECT_EQ(gk_device_get_uri(d, nullptr, 8, &length), GK_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(std::string(gk_last_error_message()).find("buffer"), std::string::npos);
  // Too small: the length it needs, nothing written (also the length query with capacity 0).
  EXPECT_EQ(gk_device_get_uri(d, small, sizeof small, &length), GK_ERROR_BUFFER_TOO_SMALL);
  EXPECT_EQ(length, uri.size());
  EXPECT_STREQ(small, "xxxxxxx");
  EXPECT_EQ(gk_device_get_uri(d, nullptr, 0, &length), GK_ERROR_BUFFER_TOO_SMALL);
  EXPECT_EQ(length, uri.size());
  // Exactly the length is one short (the NUL); one more fits.
  std::vector<char> exact(uri.size() + 1, 'x');
  EXPECT_EQ(gk_device_get_uri(d, exact.data(), static_cast<uint32_t>(uri.size()), &length),
            GK_ERROR_BUFFER_TOO_SMALL);
  EXPECT_EQ(gk_device_get_uri(d, exact.data(), static_cast<uint32_t>(exact.size()), &length),
            GK_OK);
  EXPECT_EQ(std::string(exact.data()), uri);
  EXPECT_EQ(gk_device_close(d), GK_OK);
}

TEST_F(DeviceApi, AutoWithoutAServiceOpensTheSimulatorWithItsKeys) {
  // A private socket nobody listens on: never the user's own service (docs/transports.md).
  const std::string socket = ::testing::TempDir() + "gk-auto-nobody.sock";
  gk_device *d = nullptr;
  const std::string uri = "auto://?side=left&socket=" + socket + "&realtime=0&seed=2";
  ASSERT_EQ(gk_device_open(&d, uri.c_str()), GK_OK) << gk_last_error_message();
  EXPECT_EQ(uri_of(d), "sim://?side=left&realtime=0&seed=2");
  EXPECT_EQ(gk_device_has_side(d, GK_SIDE_LEFT), 1);
  EXPECT_EQ(gk_device_has_side(d, GK_SIDE_RIGHT), 0);
  EXPECT_EQ(gk_device_close(d), GK_OK);
  // The simulator's keys are checked by the simulator; what is not a query is refused.
  EXPECT_EQ(gk_device_open(&d, ("auto://?bogus=1&socket=" + socket).c_str()),
            GK_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(std::string(gk_last_error_message()).find("bogus"), std::string::npos)
      << gk_last_error_message();
  EXPECT_EQ(gk_device_open(&d, "auto://somewhere"), GK_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(std::string(gk_last_error_message()).find("not a query"), std::string::npos);
  EXPECT_EQ(gk_device_open(&d, "auto://?socket="), GK_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(gk_device_open(&d, "auto://?socket=%zz"), GK_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(d, nullptr);
}

}  // namespace
