// SPDX-License-Identifier: Apache-2.0
// The thread-free FramePipeline (device/frame_pipeline.hpp) fed the simulated glove's wire packets
// (its own firmware's encoder, realistic sensor errors): its frames are the maths it replaced in
// the link, step by step (counts to SI with each unit's nominal calibration and the hello's ASA,
// the clock mapping, the gyro bias and QEKF of UnitFilters), and a Link given the same bytes
// publishes the very same frames and poses (its hand-off adds nothing to the numbers). Refused
// frames (a device time past kMaxDeviceTimeUs, compact frames of the wrong unit count or with a
// quaternion that is no rotation) change nothing and are counted.
#include "device/frame_pipeline.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstring>
#include <memory>
#include <vector>

#include "device/link.hpp"
#include "device/link_detail.hpp"
#include "engine_compare.hpp"
#include "protocol/gk_protocol.h"
#include "sim/sim_stream.hpp"
#include "skeleton/solver.hpp"
#include "util/clock.hpp"

namespace {

using namespace gk;
using gk::device::FramePipeline;

constexpr int kFrames = 300;

// The simulated glove's hello and its first kFrames sample packets, decoded.
struct Capture {
  std::vector<std::uint8_t> bytes;  // the whole wire stream
  gk_proto_device_info info{};
  std::vector<gk_proto_packet> samples;
};

std::unique_ptr<Capture> capture(gk_proto_mode mode) {
  auto c = std::make_unique<Capture>();
  sim::SimConfig config;  // realistic sensor errors: the default
  config.realtime = false;
  config.mode = mode;
  config.motion_duration_s = 30.0;
  sim::SimGlove glove(config, skeleton::Side::Right);
  std::vector<std::uint8_t> buf(sim::kMaxFrameBytes);
  std::size_t n = glove.encode_device_info(0, buf);
  c->bytes.insert(c->bytes.end(), buf.begin(), buf.begin() + static_cast<std::ptrdiff_t>(n));
  auto frame = std::make_unique<sim::SideFrame>();
  for (int i = 0; i < kFrames; ++i) {
    n = glove.encode_next_frame(*frame, buf);
    c->bytes.insert(c->bytes.end(), buf.begin(), buf.begin() + static_cast<std::ptrdiff_t>(n));
  }
  gk_proto_decoder decoder;
  gk_proto_decoder_init(&decoder);
  const std::uint8_t *p = c->bytes.data();
  std::size_t left = c->bytes.size();
  auto packet = std::make_unique<gk_proto_packet>();
  while (gk_proto_decoder_next(&decoder, &p, &left, packet.get())) {
    if (packet->type == GK_PROTO_PKT_DEVICE_INFO) c->info = packet->body.device_info;
    if (packet->type == GK_PROTO_PKT_RAW_SAMPLES || packet->type == GK_PROTO_PKT_COMPACT_SAMPLES) {
      c->samples.push_back(*packet);
    }
  }
  return c;
}

// Host arrival of frame @p i: 10 ms apart with a jitter, as a serial port delivers them.
std::int64_t received_ns(std::size_t i) {
  return 5'000'000'000 + static_cast<std::int64_t>(i) * 10'000'000 +
         static_cast<std::int64_t>((i * 7919) % 1'500'000);
}

calibration::SensorRanges ranges_of(const gk_proto_device_info &info) {
  calibration::SensorRanges r;
  r.gyro = device::detail::gyro_range(info.gyro_range_dps);
  r.accel = device::detail::accel_range(info.accel_range_g);
  return r;
}

device::MagAsa asa_of(const gk_proto_device_info &info) {
  device::MagAsa asa;
  for (auto &a : asa) a = {128, 128, 128};
  if (gk_proto_device_info_has_unit_state(&info)) {
    for (std::uint8_t u = 0; u < info.unit_count; ++u) {
      if (info.unit_state[u].flags & GK_PROTO_UNIT_STATE_ASA_VALID) {
        const auto *m = info.unit_state[u].mag_asa;
        asa[info.units[u].segment] = {m[0], m[1], m[2]};
      }
    }
  }
  return asa;
}

gk_side side_of(const gk_proto_device_info &info) {
  return info.side == GK_PROTO_SIDE_LEFT ? GK_SIDE_LEFT : GK_SIDE_RIGHT;
}

void expect_same_frame(const device::Frame &a, const device::Frame &b, std::size_t i) {
  EXPECT_EQ(a.index, b.index) << "frame " << i;
  EXPECT_EQ(a.sequence, b.sequence) << "frame " << i;
  EXPECT_EQ(a.t_ns, b.t_ns) << "frame " << i;
  EXPECT_EQ(a.device_time_us, b.device_time_us) << "frame " << i;
  EXPECT_EQ(a.received_ns, b.received_ns) << "frame " << i;
  for (std::size_t s = 0; s < GK_UNITS_PER_SIDE; ++s) {
    EXPECT_TRUE(device::test::same_unit(a.units[s], b.units[s])) << "frame " << i << " unit " << s;
  }
  EXPECT_TRUE(device::test::same_frame(a, b)) << "frame " << i;
}

TEST(FramePipeline, RawFramesAreTheConversionsClockAndFilters) {
  const auto cap = capture(GK_PROTO_MODE_RAW);
  ASSERT_EQ(cap->samples.size(), static_cast<std::size_t>(kFrames));
  const gk_proto_device_info &info = cap->info;
  ASSERT_EQ(info.unit_count, GK_UNITS_PER_SIDE);
  device::PoseTracker poses;
  FramePipeline pipeline(poses, "test", {});
  const calibration::SensorRanges ranges = ranges_of(info);
  const device::MagAsa asa = asa_of(info);
  pipeline.configure(info, side_of(info), ranges, asa, false, false);

  // The maths written out: per wire unit its segment's nominal conversion (the hello's ASA),
  // the host clock mapping, the step and each unit's gyro bias and QEKF.
  std::array<calibration::UnitConversion, GK_UNITS_PER_SIDE> conversion{};
  for (std::size_t u = 0; u < info.unit_count; ++u) {
    calibration::SensorRanges r = ranges;
    r.mag_asa = asa[info.units[u].segment];
    conversion[u] = calibration::UnitConversion::from(calibration::nominal_calibration(r));
  }
  util::ClockMapper clock;
  device::UnitFilters filters{device::EngineConfig{}};
  filters.restart_gyro_bias(info.sample_rate_hz, {});

  bool any_valid = false;
  for (std::size_t i = 0; i < cap->samples.size(); ++i) {
    const gk_proto_raw_samples &raw = cap->samples[i].body.raw;
    ASSERT_TRUE(pipeline.device_time_usable(raw.t_us, raw.seq));
    pipeline.raw(raw, i + 1, received_ns(i), false);
    const device::Frame &f = pipeline.frame();
    const auto t_us = static_cast<std::int64_t>(raw.t_us);
    const std::int64_t t_ns = clock.update(t_us * 1000, received_ns(i));
    const float dt_s = filters.step(t_us);
    EXPECT_EQ(f.index, i + 1);
    EXPECT_EQ(f.side, side_of(info));
    EXPECT_EQ(f.sequence, raw.seq);
    EXPECT_EQ(f.device_time_us, t_us);
    EXPECT_EQ(f.t_ns, t_ns);
    // Every unit staged, the frame fused (one batch update), then each unit compared.
    std::array<device::FrameUnit, GK_UNITS_PER_SIDE> want{};
    for (std::size_t u = 0; u < info.unit_count; ++u) {
      const std::size_t seg = info.units[u].segment;
      calibration::RawUnitSample counts;
      std::copy(raw.units[u].accel_lsb, raw.units[u].accel_lsb + 3, counts.accel.begin());
      std::copy(raw.units[u].gyro_lsb, raw.units[u].gyro_lsb + 3, counts.gyro.begin());
      std::copy(raw.units[u].mag_lsb, raw.units[u].mag_lsb + 3, counts.mag.begin());
      calibration::UnitSample si;
      calibration::convert_unit(counts, conversion[u], si);
      // The frame carries the conversion's doubles as they are (no rounding to the C floats).
      want[u].accel_m_s2 = si.accel_m_s2;
      want[u].mag_uT = si.mag_uT;
      want[u].flags =
          f.units[seg].flags & ~std::uint32_t{GK_UNIT_FLAG_ORIENTATION_VALID |
                                              GK_UNIT_FLAG_MAG_DISTURBED | GK_UNIT_FLAG_AT_REST};
      EXPECT_NE(f.units[seg].flags & GK_UNIT_FLAG_UNCALIBRATED, 0u);  // nominal scales
      filters.stage(u, si, want[u]);
    }
    filters.fuse(dt_s);
    for (std::size_t u = 0; u < info.unit_count; ++u) {
      const std::size_t seg = info.units[u].segment;
      EXPECT_TRUE(device::test::same_unit(want[u], f.units[seg])) << "frame " << i << " unit " << u;
      any_valid |= (f.units[seg].flags & GK_UNIT_FLAG_ORIENTATION_VALID) != 0;
    }
  }
  EXPECT_TRUE(any_valid);
  EXPECT_EQ(pipeline.refused_frames(), 0u);
}

// A stream that is never read (the test drives Link::process itself) and answers no command.
class SilentStream final : public transport::ByteStream {
 public:
  transport::IoResult read(std::span<std::uint8_t>, std::chrono::nanoseconds) override {
    return {transport::IoStatus::Timeout, 0};
  }
  transport::IoResult write(std::span<const std::uint8_t> bytes) override {
    return {transport::IoStatus::Ok, bytes.size()};
  }
  void close() override {}
  std::string describe() const override { return "silent"; }
  bool answers_commands() const override { return false; }
};

struct Collect final : device::LinkEvents {
  std::vector<device::Frame> frames;
  std::vector<device::HandPose> poses;
  void link_bytes(std::size_t, std::int64_t, std::span<const std::uint8_t>) override {}
  void link_calibration_changed(const device::Link &, std::uint64_t, std::int64_t, std::uint8_t,
                                const std::optional<skeleton::SideCalibration> *) override {}
  void link_frame(const device::Frame &frame) override { frames.push_back(frame); }
  void link_pose(const device::HandPose &pose) override { poses.push_back(pose); }
  void link_state_changed(gk_side, gk_link_state, const std::string &) override {}
};

// The Link fed the wire bytes, one frame's bytes per call, against the pipeline fed the packets.
void expect_link_matches_pipeline(gk_proto_mode mode) {
  const auto cap = capture(mode);
  ASSERT_EQ(cap->samples.size(), static_cast<std::size_t>(kFrames));
  const gk_side side = side_of(cap->info);
  device::PoseTracker link_poses;
  device::PoseTracker pipeline_poses;
  for (device::PoseTracker *t : {&link_poses, &pipeline_poses}) {
    t->set_present(side, true);
    t->set_streaming(side, true);
    t->set_calibration(side, skeleton::SideCalibration::identity());
  }
  Collect events;
  device::Link link(events, link_poses, 0, std::make_unique<SilentStream>());
  // The hello, then each sample frame with its arrival time.
  gk_proto_decoder decoder;
  gk_proto_decoder_init(&decoder);
  const std::uint8_t *p = cap->bytes.data();
  std::size_t left = cap->bytes.size();
  auto packet = std::make_unique<gk_proto_packet>();
  std::size_t frame = 0;
  while (left > 0) {
    const std::uint8_t *start = p;
    if (!gk_proto_decoder_next(&decoder, &p, &left, packet.get())) break;
    const bool sample = packet->type != GK_PROTO_PKT_DEVICE_INFO;
    link.process({start, static_cast<std::size_t>(p - start)}, received_ns(sample ? frame++ : 0));
  }
  ASSERT_EQ(events.frames.size(), cap->samples.size());

  FramePipeline pipeline(pipeline_poses, "test", {});
  pipeline.configure(cap->info, side, ranges_of(cap->info), asa_of(cap->info), false, false);
  std::size_t poses = 0;
  for (std::size_t i = 0; i < cap->samples.size(); ++i) {
    const gk_proto_packet &s = cap->samples[i];
    if (mode == GK_PROTO_MODE_RAW) {
      pipeline.raw(s.body.raw, i + 1, received_ns(i), false);
    } else {
      ASSERT_TRUE(pipeline.compact_usable(s.body.compact, cap->info));
      pipeline.compact(s.body.compact, i + 1, received_ns(i));
    }
    expect_same_frame(pipeline.frame(), events.frames[i], i);
    const device::HandPose *pose = pipeline.pose(nullptr);
    if (pose == nullptr) continue;
    ASSERT_LT(poses, events.poses.size());
    EXPECT_TRUE(device::test::same_pose(*pose, events.poses[poses])) << "frame " << i;
    ++poses;
  }
  EXPECT_EQ(poses, events.poses.size());
  EXPECT_GT(poses, static_cast<std::size_t>(kFrames / 2));
}

TEST(FramePipeline, LinkPublishesThePipelinesRawFramesAndPoses) {
  expect_link_matches_pipeline(GK_PROTO_MODE_RAW);
}

TEST(FramePipeline, LinkPublishesThePipelinesCompactFramesAndPoses) {
  expect_link_matches_pipeline(GK_PROTO_MODE_COMPACT);
}

TEST(FramePipeline, CompactFramesAreTheGlovesOrientations) {
  const auto cap = capture(GK_PROTO_MODE_COMPACT);
  device::PoseTracker poses;
  FramePipeline pipeline(poses, "test", {});
  pipeline.configure(cap->info, side_of(cap->info), ranges_of(cap->info), asa_of(cap->info), false,
                     false);
  const gk_proto_compact_samples &c = cap->samples.back().body.compact;
  ASSERT_TRUE(pipeline.compact_usable(c, cap->info));
  pipeline.compact(c, 1, received_ns(0));
  for (std::size_t u = 0; u < c.unit_count; ++u) {
    const device::FrameUnit &out = pipeline.frame().units[cap->info.units[u].segment];
    EXPECT_NE(out.flags & GK_UNIT_FLAG_NO_SENSOR_DATA, 0u);
    if ((out.flags & GK_UNIT_FLAG_ORIENTATION_VALID) == 0) continue;
    const Eigen::Vector4d q = out.q_world_from_imu.coeffs();  // (x, y, z, w)
    for (int k = 0; k < 4; ++k) {
      // The wire's (w, x, y, z) in Q14, renormalised in double.
      EXPECT_NEAR(q[(k + 3) % 4], gk_proto_q14_to_double(c.units[u].q_nav_from_imu_q14[k]), 1e-4);
    }
    EXPECT_NEAR(q.norm(), 1.0, 1e-12);
  }
}

TEST(FramePipeline, RefusedFramesChangeNothingAndAreCounted) {
  const auto raw_cap = capture(GK_PROTO_MODE_RAW);
  device::PoseTracker poses;
  FramePipeline pipeline(poses, "test", {});
  pipeline.configure(raw_cap->info, side_of(raw_cap->info), ranges_of(raw_cap->info),
                     asa_of(raw_cap->info), false, false);
  pipeline.raw(raw_cap->samples[0].body.raw, 1, received_ns(0), false);
  const device::Frame before = pipeline.frame();
  gk_proto_raw_samples late = raw_cap->samples[1].body.raw;
  late.t_us = static_cast<std::uint64_t>(device::kMaxDeviceTimeUs) + 1;
  EXPECT_FALSE(pipeline.device_time_usable(late.t_us, late.seq));
  EXPECT_EQ(pipeline.refused_frames(), 1u);
  EXPECT_TRUE(device::test::same_frame(before, pipeline.frame()));

  const auto cap = capture(GK_PROTO_MODE_COMPACT);
  gk_proto_compact_samples fewer = cap->samples[0].body.compact;
  fewer.unit_count = static_cast<std::uint8_t>(fewer.unit_count - 1);
  EXPECT_FALSE(pipeline.compact_usable(fewer, cap->info));
  gk_proto_compact_samples zero = cap->samples[0].body.compact;
  zero.units[3].status = 0;
  std::fill(std::begin(zero.units[3].q_nav_from_imu_q14),
            std::end(zero.units[3].q_nav_from_imu_q14), std::int16_t{0});
  EXPECT_FALSE(pipeline.compact_usable(zero, cap->info));
  gk_proto_compact_samples doubled = cap->samples[0].body.compact;
  doubled.units[0].status = 0;
  for (auto &q : doubled.units[0].q_nav_from_imu_q14) q = static_cast<std::int16_t>(q / 2);
  EXPECT_FALSE(pipeline.compact_usable(doubled, cap->info));
  EXPECT_EQ(pipeline.refused_frames(), 4u);
  EXPECT_TRUE(device::test::same_frame(before, pipeline.frame()));
  EXPECT_TRUE(pipeline.compact_usable(cap->samples[0].body.compact, cap->info));
}

}  // namespace
