// SPDX-License-Identifier: Apache-2.0
// Issue 18: numbers and hellos from outside (a recording's bytes and times, C API arguments) that
// crashed, hung, relabelled a glove or were undefined behaviour. Run under the asan preset
// (ASan + UBSan with -fno-sanitize-recover=all: any report aborts the test).
#include <glovekit/firmware.h>
#include <glovekit/glovekit.h>
#include <gtest/gtest.h>

#include <array>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "protocol/gk_protocol.h"
#include "sim/sim_stream.hpp"
#include "transport/gkrec.hpp"

namespace {

constexpr std::int64_t kSecondNs = 1'000'000'000;

gk::sim::SimConfig glove_config(std::uint64_t seed) {
  gk::sim::SimConfig c;
  c.seed = seed;
  c.rate_hz = 100;
  c.autostart = true;
  c.sides = gk::sim::SideSelection::Right;
  return c;
}

/// Builds a .gkrec by hand: each record a link's wire bytes at a host time of our choosing.
class Recording {
 public:
  explicit Recording(std::string name) : path_(::testing::TempDir() + name) {}
  ~Recording() { std::remove(path_.c_str()); }

  /// A glove's frames, each with a device time and a host time the caller may set.
  struct Glove {
    explicit Glove(std::uint64_t seed, gk::skeleton::Side side = gk::skeleton::Side::Right)
        : sim(glove_config(seed), side), frame(std::make_unique<gk::sim::SideFrame>()) {}
    std::vector<std::uint8_t> hello(std::uint16_t token = 0) const {
      std::array<std::uint8_t, gk::sim::kMaxFrameBytes> out{};
      return {out.begin(), out.begin() + static_cast<long>(sim.encode_device_info(token, out))};
    }
    /// The next sample frame, its device time replaced by @p t_us unless it is 0.
    std::vector<std::uint8_t> frame_bytes(std::uint64_t t_us = 0) {
      std::array<std::uint8_t, gk::sim::kMaxFrameBytes> out{};
      const std::size_t n = sim.encode_next_frame(*frame, out);
      if (t_us == 0) return {out.begin(), out.begin() + static_cast<long>(n)};
      gk_proto_decoder d;
      gk_proto_decoder_init(&d);
      const std::uint8_t *p = out.data();
      std::size_t left = n;
      gk_proto_packet packet{};
      EXPECT_TRUE(gk_proto_decoder_next(&d, &p, &left, &packet));
      packet.body.raw.t_us = t_us;
      std::vector<std::uint8_t> bytes(GK_PROTO_MAX_FRAME_BYTES);
      std::size_t len = 0;
      EXPECT_EQ(gk_proto_encode(bytes.data(), bytes.size(), &len, &packet), GK_PROTO_OK);
      bytes.resize(len);
      return bytes;
    }
    gk::sim::SimGlove sim;
    std::unique_ptr<gk::sim::SideFrame> frame;
  };

  void begin(const std::vector<gk::transport::GkrecLink> &links) {
    gk::transport::GkrecHeader header;
    header.start_host_ns = 1'000;
    header.links = links;
    std::string error;
    ASSERT_TRUE(writer_.open(path_, header, error)) << error;
  }
  void add(std::uint8_t link, std::int64_t host_ns, const std::vector<std::uint8_t> &bytes) {
    ASSERT_TRUE(writer_.write(link, host_ns, bytes)) << writer_.error();
  }
  void end() { ASSERT_TRUE(writer_.close()) << writer_.error(); }
  std::string uri(bool realtime = false) const {
    return "replay://" + path_ + (realtime ? "" : "?realtime=0");
  }

 private:
  std::string path_;
  gk::transport::GkrecWriter writer_;
};

class UntrustedInput : public ::testing::Test {
 protected:
  void SetUp() override { ASSERT_EQ(gk_init(nullptr), GK_OK); }
  void TearDown() override { ASSERT_EQ(gk_shutdown(), GK_OK); }

  /// Opens @p uri, streams it to its end; returns the frames of @p side and the link state.
  std::uint64_t stream_to_end(const std::string &uri, gk_side side, gk_link_state &state,
                              gk_stats &stats, std::int64_t *took_ns = nullptr) {
    gk_device *d = nullptr;
    EXPECT_EQ(gk_device_open(&d, uri.c_str()), GK_OK) << gk_last_error_message();
    if (d == nullptr) return 0;
    const std::int64_t t0 = gk_now_ns();
    EXPECT_EQ(gk_device_start(d), GK_OK) << gk_last_error_message();
    gk_frame f{};
    f.struct_size = sizeof f;
    std::uint64_t last = 0;
    for (;;) {
      const gk_result r = gk_device_wait_frame(d, side, last, 5 * kSecondNs, &f);
      if (r != GK_OK) {
        EXPECT_EQ(r, GK_ERROR_DISCONNECTED) << gk_last_error_message();
        break;
      }
      last = f.index;
    }
    if (took_ns != nullptr) *took_ns = gk_now_ns() - t0;
    EXPECT_EQ(gk_device_get_link_state(d, side, &state), GK_OK);
    stats = gk_stats{};
    stats.struct_size = sizeof stats;
    EXPECT_EQ(gk_device_get_stats(d, side, &stats), GK_OK);
    gk_glove_info info{};
    info.struct_size = sizeof info;
    EXPECT_EQ(gk_device_get_glove_info(d, side, &info), GK_OK);
    serial_ = info.serial;
    both_sides_ = gk_device_has_side(d, GK_SIDE_LEFT) + gk_device_has_side(d, GK_SIDE_RIGHT);
    EXPECT_EQ(gk_device_close(d), GK_OK);
    return last;
  }

  std::string serial_;
  int both_sides_ = 0;
};

// Item 4 in a recording: glove 2's hello and frames spliced after glove 1's. Before, glove 2's
// frames were delivered as glove 1's (the link took the new serial): 20 frames, ENDED, serial
// SIM-R-0002. Now the link stops at the foreign hello: glove 1's 10 frames, WRONG_GLOVE.
TEST_F(UntrustedInput, AForeignHelloInARecordingEndsTheLinkAsWrongGlove) {
  Recording rec("gk-foreign-hello.gkrec");
  Recording::Glove one(1), two(2);
  rec.begin({{"glove one", one.hello()}});
  std::int64_t t = 10'000'000;
  for (int i = 0; i < 10; ++i) rec.add(0, t += 10'000'000, one.frame_bytes());
  rec.add(0, t += 10'000'000, two.hello());
  for (int i = 0; i < 10; ++i) rec.add(0, t += 10'000'000, two.frame_bytes());
  rec.end();
  gk_link_state state{};
  gk_stats stats{};
  EXPECT_EQ(stream_to_end(rec.uri(), GK_SIDE_RIGHT, state, stats), 10u);
  EXPECT_EQ(state, GK_LINK_STATE_WRONG_GLOVE);
  EXPECT_EQ(serial_, "SIM-R-0001");
}

// A right glove's hello on the left link of a two-glove recording: before, both links were
// "right" and the left glove vanished (gk_device_has_side(LEFT) 0).
TEST_F(UntrustedInput, ARightHelloOnTheLeftLinkKeepsBothSides) {
  Recording rec("gk-side-swap.gkrec");
  Recording::Glove left(1, gk::skeleton::Side::Left), right(1), intruder(3);
  rec.begin({{"left", left.hello()}, {"right", right.hello()}});
  std::int64_t t = 10'000'000;
  for (int i = 0; i < 10; ++i) {
    rec.add(0, t += 5'000'000, left.frame_bytes());
    rec.add(1, t += 5'000'000, right.frame_bytes());
  }
  rec.add(0, t += 5'000'000, intruder.hello());
  for (int i = 0; i < 10; ++i) {
    rec.add(0, t += 5'000'000, intruder.frame_bytes());
    rec.add(1, t += 5'000'000, right.frame_bytes());
  }
  rec.end();
  gk_link_state state{};
  gk_stats stats{};
  EXPECT_EQ(stream_to_end(rec.uri(), GK_SIDE_LEFT, state, stats), 10u);
  EXPECT_EQ(state, GK_LINK_STATE_WRONG_GLOVE);
  EXPECT_EQ(serial_, "SIM-L-0001");
  EXPECT_EQ(both_sides_, 2);
}

// The same glove's hello again (it rebooted) is fine: every frame is delivered.
TEST_F(UntrustedInput, TheSameGlovesHelloInARecordingStreamsOn) {
  Recording rec("gk-reboot-hello.gkrec");
  Recording::Glove one(1);
  rec.begin({{"glove one", one.hello()}});
  std::int64_t t = 10'000'000;
  for (int i = 0; i < 10; ++i) rec.add(0, t += 10'000'000, one.frame_bytes());
  rec.add(0, t += 10'000'000, one.hello());
  for (int i = 0; i < 10; ++i) rec.add(0, t += 10'000'000, one.frame_bytes());
  rec.end();
  gk_link_state state{};
  gk_stats stats{};
  EXPECT_EQ(stream_to_end(rec.uri(), GK_SIDE_RIGHT, state, stats), 20u);
  EXPECT_EQ(state, GK_LINK_STATE_ENDED);
}

// Item 7: t_us * 1000 overflowed int64_t for a wire time above INT64_MAX / 1000 (UBSan: signed
// integer overflow in Link::on_raw). Such frames are refused and counted; the others stream.
TEST_F(UntrustedInput, DeviceTimesPastTwoToTheSixtyNanosecondsAreRefused) {
  Recording rec("gk-huge-device-time.gkrec");
  Recording::Glove one(1);
  rec.begin({{"glove one", one.hello()}});
  std::int64_t t = 10'000'000;
  const std::uint64_t times[] = {std::numeric_limits<std::uint64_t>::max(),
                                 static_cast<std::uint64_t>(INT64_MAX / 1000) + 1,
                                 (std::uint64_t{1} << 60) / 1000 + 1};
  for (int i = 0; i < 5; ++i) rec.add(0, t += 10'000'000, one.frame_bytes());
  for (const std::uint64_t bad : times) rec.add(0, t += 10'000'000, one.frame_bytes(bad));
  // The largest time taken, then back to the glove's own: a jump ahead and back, mapped.
  rec.add(0, t += 10'000'000, one.frame_bytes((std::uint64_t{1} << 60) / 1000));
  for (int i = 0; i < 5; ++i) rec.add(0, t += 10'000'000, one.frame_bytes());
  rec.end();
  gk_link_state state{};
  gk_stats stats{};
  EXPECT_EQ(stream_to_end(rec.uri(), GK_SIDE_RIGHT, state, stats), 11u);
  EXPECT_EQ(state, GK_LINK_STATE_ENDED);
  EXPECT_EQ(stats.framing_errors, 3u);
}

// Item 7: recorded host times that jump by 1e18 ns, go back, and sit at both ends of int64_t.
// Before: the real-time replay subtracted them in int64_t (overflow) and waited out the jump
// (30 years). Now each pause is replayed as at most 1 s.
TEST_F(UntrustedInput, ARealTimeReplayCapsEveryPauseAtOneSecond) {
  Recording rec("gk-host-time-jumps.gkrec");
  Recording::Glove one(1);
  rec.begin({{"glove one", one.hello()}});
  const std::int64_t times[] = {
      INT64_MIN,  INT64_MIN + 10'000'000, 0,        1'000'000'000'000'000'000,
      10'000'000, INT64_MAX - 10,         INT64_MAX};
  for (const std::int64_t host_ns : times) rec.add(0, host_ns, one.frame_bytes());
  rec.end();
  gk_link_state state{};
  gk_stats stats{};
  std::int64_t took_ns = 0;
  EXPECT_EQ(stream_to_end(rec.uri(true), GK_SIDE_RIGHT, state, stats, &took_ns), 7u);
  std::printf("[figure] real-time replay of 7 frames with jumps of up to 2^64 ns: %.2f s\n",
              static_cast<double>(took_ns) * 1e-9);
  // Three pauses longer than 1 s (the jump from INT64_MIN + 10 ms to 0, 0 to 1e18, 10 ms to
  // INT64_MAX - 10), one that goes back (none), and small ones.
  EXPECT_GE(took_ns, 3 * kSecondNs - 100'000'000);
  EXPECT_LT(took_ns, 5 * kSecondNs);
  EXPECT_EQ(state, GK_LINK_STATE_ENDED);
}

// A recording of a glove without a serial number still replays (nothing is kept or
// reconnected there); a live one is refused (tests/device/reconnect_test.cpp).
TEST_F(UntrustedInput, ARecordingOfAGloveWithoutASerialReplays) {
  Recording rec("gk-no-serial.gkrec");
  Recording::Glove one(1);
  auto blank = [](std::vector<std::uint8_t> hello) {
    gk_proto_decoder d;
    gk_proto_decoder_init(&d);
    const std::uint8_t *p = hello.data();
    std::size_t n = hello.size();
    gk_proto_packet packet{};
    EXPECT_TRUE(gk_proto_decoder_next(&d, &p, &n, &packet));
    std::memset(packet.body.device_info.serial, 0, sizeof packet.body.device_info.serial);
    std::vector<std::uint8_t> out(GK_PROTO_MAX_FRAME_BYTES);
    std::size_t len = 0;
    EXPECT_EQ(gk_proto_encode(out.data(), out.size(), &len, &packet), GK_PROTO_OK);
    out.resize(len);
    return out;
  };
  rec.begin({{"glove one", blank(one.hello())}});
  std::int64_t t = 10'000'000;
  for (int i = 0; i < 10; ++i) rec.add(0, t += 10'000'000, one.frame_bytes());
  rec.end();
  gk_link_state state{};
  gk_stats stats{};
  EXPECT_EQ(stream_to_end(rec.uri(), GK_SIDE_RIGHT, state, stats), 10u);
  EXPECT_EQ(state, GK_LINK_STATE_ENDED);
  EXPECT_EQ(serial_, "");
}

// Item 7: device_time_us * 1000 in gk_device_push_samples(INT64_MAX) overflowed.
TEST_F(UntrustedInput, PushedDeviceTimesPastTwoToTheSixtyNanosecondsAreRefused) {
  gk_device *d = nullptr;
  ASSERT_EQ(gk_device_open(&d, "feed://?side=right"), GK_OK) << gk_last_error_message();
  ASSERT_EQ(gk_device_start(d), GK_OK);
  gk_unit_sample units[GK_UNITS_PER_SIDE]{};
  for (auto &u : units) u.accel_m_s2[2] = 9.81f;
  ASSERT_EQ(gk_device_push_samples(d, GK_SIDE_RIGHT, 0, units, GK_UNITS_PER_SIDE), GK_OK);
  for (const std::int64_t t_us :
       {INT64_MAX, INT64_MAX / 1000 + 1, (std::int64_t{1} << 60) / 1000 + 1}) {
    EXPECT_EQ(gk_device_push_samples(d, GK_SIDE_RIGHT, t_us, units, GK_UNITS_PER_SIDE),
              GK_ERROR_INVALID_ARGUMENT);
    EXPECT_NE(std::string(gk_last_error_message()).find("past the largest device time"),
              std::string::npos)
        << gk_last_error_message();
  }
  EXPECT_EQ(gk_device_push_samples(d, GK_SIDE_RIGHT, (std::int64_t{1} << 60) / 1000, units,
                                   GK_UNITS_PER_SIDE),
            GK_OK)
      << gk_last_error_message();
  gk_frame f{};
  f.struct_size = sizeof f;
  ASSERT_EQ(gk_device_get_latest_frame(d, GK_SIDE_RIGHT, &f), GK_OK);
  EXPECT_EQ(f.index, 2u);
  EXPECT_GT(f.t_ns, 0);
  EXPECT_EQ(gk_device_close(d), GK_OK);
}

/// An enum argument with a value outside its enumerators, as a C caller can pass it: made
/// through its bytes, never by a conversion (which would itself be the undefined behaviour).
/// Returning it loads it as E, which clang's UBSan (-fsanitize=enum, the ASan preset) reports:
/// this one load is the C caller's doing, not the library's, so it is exempt here; the library's
/// own loads stay checked.
template <typename E>
#if defined(__clang__)
__attribute__((no_sanitize("enum")))
#endif
E bad_enum(std::int32_t bits) {
  E e;
  std::memcpy(&e, &bits, sizeof e);
  return e;
}

/// Every public function taking an enum, given @p bits as that enum. The arguments are loaded
/// as their enum types here, as a C caller passes them; clang's -fsanitize=enum would report
/// those loads, which are the caller's doing, so this function is exempt. The library's own
/// loads stay checked: what the test is for.
#if defined(__clang__)
__attribute__((no_sanitize("enum")))
#endif
void expect_every_enum_refused(gk_device *d, std::int32_t bits) {
  const auto side = bad_enum<gk_side>(bits);
  gk_glove_info info{};
  info.struct_size = sizeof info;
  gk_frame frame{};
  frame.struct_size = sizeof frame;
  gk_stats stats{};
  stats.struct_size = sizeof stats;
  gk_link_state state{};
  gk_hand_pose pose{};
  pose.struct_size = sizeof pose;
  gk_calibration_status status{};
  status.struct_size = sizeof status;
  gk_calibration_unit_detail detail{};
  detail.struct_size = sizeof detail;
  gk_calibration_info cinfo{};
  cinfo.struct_size = sizeof cinfo;
  gk_unit_sample units[GK_UNITS_PER_SIDE]{};
  EXPECT_EQ(gk_device_has_side(d, side), 0);
  EXPECT_EQ(gk_device_get_glove_info(d, side, &info), GK_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(gk_device_get_latest_frame(d, side, &frame), GK_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(gk_device_wait_frame(d, side, 0, 0, &frame), GK_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(gk_device_get_stats(d, side, &stats), GK_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(gk_device_get_link_state(d, side, &state), GK_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(gk_device_push_samples(d, side, 0, units, GK_UNITS_PER_SIDE),
            GK_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(gk_device_get_latest_pose(d, side, &pose), GK_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(gk_device_wait_pose(d, side, 0, 0, &pose), GK_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(gk_calibration_get_status(d, side, &status), GK_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(gk_calibration_get_unit_detail(d, side, GK_SEGMENT_HAND, &detail),
            GK_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(gk_calibration_get_unit_detail(d, GK_SIDE_RIGHT, bad_enum<gk_segment>(bits), &detail),
            GK_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(gk_calibration_get_info(d, side, &cinfo), GK_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(gk_calibration_start(d, bad_enum<gk_calibration_kind>(bits), 0),
            GK_ERROR_INVALID_ARGUMENT);
  EXPECT_STREQ(gk_segment_name(bad_enum<gk_segment>(bits)), "");
  EXPECT_STREQ(gk_joint_name(bad_enum<gk_joint>(bits)), "");
  EXPECT_EQ(gk_joint_parent(bad_enum<gk_joint>(bits)), -1);
  EXPECT_STREQ(gk_link_state_string(bad_enum<gk_link_state>(bits)), "GK_LINK_STATE_UNRECOGNIZED");
  if (bits != GK_ERROR_UNKNOWN) {  // -1 is a gk_result
    EXPECT_STREQ(gk_result_string(bad_enum<gk_result>(bits)), "GK_ERROR_UNRECOGNIZED");
  }
  EXPECT_EQ(gk_set_log_callback(nullptr, bad_enum<gk_log_level>(bits), nullptr),
            GK_ERROR_INVALID_ARGUMENT);
  gk_init_options options = GK_INIT_OPTIONS_INIT;
  options.log_level = bad_enum<gk_log_level>(bits);
  EXPECT_EQ(gk_init(&options), GK_ERROR_INVALID_ARGUMENT);
}

// Item 7: out-of-range enums were loaded as the enum type before they were checked (clang's
// UBSan: "load of value 4294967295, which is not a valid value for type 'gk_side'"). Every
// public function taking an enum refuses them with its documented result.
TEST_F(UntrustedInput, EveryEnumArgumentOutsideItsValuesIsRefused) {
  gk_device *d = nullptr;
  ASSERT_EQ(gk_device_open(&d, "sim://?side=right&realtime=0"), GK_OK) << gk_last_error_message();
  // Invalid for every one of these enums (99 is past each one's last value) but -1 for gk_result.
  for (const std::int32_t bits : {-1, 99, 1000, INT32_MIN, std::int32_t{1} << 30, INT32_MAX - 1}) {
    SCOPED_TRACE(bits);
    expect_every_enum_refused(d, bits);
  }
  EXPECT_EQ(gk_device_close(d), GK_OK);
}

#if GK_HAS_FIRMWARE_UPDATE
// docs/formats.md ".gkfw": a file larger than any image (128 + 786432 + 64 bytes) is refused
// before it is read, as a malformed image. It was GK_ERROR_CORRUPT_DATA with failure NONE, so
// the CLI exited 1 (a file that cannot be read) instead of 3 (image refused), unlike a file one
// byte too long by its own header ("bytes after the signature": 3).
TEST_F(UntrustedInput, AnImageFileLargerThanAnyImageIsAMalformedImage) {
  // (std::filesystem, not the POSIX scratch helpers: this program is built for Windows too.)
  const std::string path =
      (std::filesystem::temp_directory_path() / "gk_untrusted_huge_image.gkfw").string();
  {
    std::FILE *f = std::fopen(path.c_str(), "wb");  // NOLINT: test scratch, not a product writer
    ASSERT_NE(f, nullptr);
    const std::vector<char> zeros(128 + 786432 + 64 + 1, 0);
    ASSERT_EQ(std::fwrite(zeros.data(), 1, zeros.size(), f), zeros.size());
    ASSERT_EQ(std::fclose(f), 0);
  }
  gk_firmware_info info = GK_FIRMWARE_INFO_INIT;
  EXPECT_EQ(gk_firmware_verify(&info, path.c_str(), ""), GK_ERROR_CORRUPT_DATA);
  EXPECT_EQ(info.failure, GK_FIRMWARE_FAILURE_MALFORMED);
  EXPECT_NE(std::string(gk_last_error_message()).find("larger than any image (786624 bytes)"),
            std::string::npos)
      << gk_last_error_message();

  gk_firmware_update_options options = GK_FIRMWARE_UPDATE_OPTIONS_INIT;
  options.device_uri = "dfu://";
  gk_firmware_report report = GK_FIRMWARE_REPORT_INIT;
  report.failure = -1;  // overwritten by the refusal
  EXPECT_EQ(gk_firmware_update(&report, path.c_str(), &options), GK_ERROR_CORRUPT_DATA);
  EXPECT_EQ(report.failure, GK_FIRMWARE_FAILURE_MALFORMED);
  EXPECT_EQ(report.device_touched, 0);
  std::filesystem::remove(path);
}
#endif

}  // namespace
