// SPDX-License-Identifier: Apache-2.0
// serial:// through the C API, as a user opens a glove: gk_device_open() on a real pty whose
// master is driven by the simulated glove's controller logic (hello on GET_INFO, frames after
// START), and every error a user can meet with its code and message.
#include <glovekit/glovekit.h>
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <string>

#include "transport/serial_peer.hpp"

namespace {

using gk::test::Pty;
using gk::test::SimGlovePeer;

class SerialApi : public ::testing::Test {
 protected:
  void SetUp() override { ASSERT_EQ(gk_init(nullptr), GK_OK); }
  void TearDown() override { ASSERT_EQ(gk_shutdown(), GK_OK); }
};

gk::sim::SimConfig glove_config() {
  gk::sim::SimConfig c;
  c.rate_hz = 100;
  c.autostart = false;  // a real glove waits for CMD_START
  c.sides = gk::sim::SideSelection::Right;
  return c;
}

gk_frame new_frame() {
  gk_frame f{};
  f.struct_size = sizeof f;
  return f;
}

std::string last_error() { return gk_last_error_message(); }

struct Counter {
  std::atomic<std::uint64_t> frames{0};
  std::atomic<std::uint64_t> seq_breaks{0};   // a frame whose sequence is not the last one + 1
  std::uint32_t last_seq = 0;                 // written on the one stream thread only
  std::atomic<std::uint64_t> valid_units{0};  // units with a valid unit-norm orientation
};

void count_frame(gk_device *, const gk_frame *f, void *payload) {
  auto *c = static_cast<Counter *>(payload);
  if (c->frames.fetch_add(1) > 0 && f->sequence != c->last_seq + 1) c->seq_breaks.fetch_add(1);
  c->last_seq = f->sequence;
  for (std::uint32_t u = 0; u < GK_UNITS_PER_SIDE; ++u) {
    const gk_unit_sample &s = f->units[u];
    if ((s.flags & GK_UNIT_FLAG_ORIENTATION_VALID) == 0) continue;
    const double norm = std::sqrt(double{s.q_world_from_imu[0]} * s.q_world_from_imu[0] +
                                  double{s.q_world_from_imu[1]} * s.q_world_from_imu[1] +
                                  double{s.q_world_from_imu[2]} * s.q_world_from_imu[2] +
                                  double{s.q_world_from_imu[3]} * s.q_world_from_imu[3]);
    if (std::abs(norm - 1.0) < 1e-3) c->valid_units.fetch_add(1);
  }
}

TEST_F(SerialApi, StreamsTheSimulatedGloveOverAPty) {
  Pty pty;
  SimGlovePeer peer(pty.master(), glove_config());
  peer.start();
  gk_device *d = nullptr;
  const std::string uri = "serial://" + pty.slave_path() + "?baud=921600";
  ASSERT_EQ(gk_device_open(&d, uri.c_str()), GK_OK) << last_error();
  EXPECT_EQ(gk_device_has_side(d, GK_SIDE_RIGHT), 1);
  EXPECT_EQ(gk_device_has_side(d, GK_SIDE_LEFT), 0);
  gk_glove_info info{};
  info.struct_size = sizeof info;
  ASSERT_EQ(gk_device_get_glove_info(d, GK_SIDE_RIGHT, &info), GK_OK);
  EXPECT_EQ(info.unit_count, 18u);
  EXPECT_FLOAT_EQ(info.rate_hz, 100.0f);
  EXPECT_GT(std::string(info.serial).size(), 0u);

  Counter counter;
  ASSERT_EQ(gk_device_set_frame_callback(d, count_frame, &counter), GK_OK);
  ASSERT_EQ(gk_device_start(d), GK_OK);
  constexpr std::uint64_t kFrames = 150;  // 1.5 s at 100 Hz
  gk_frame f = new_frame();
  std::uint64_t last = 0;
  while (last < kFrames) {
    ASSERT_EQ(gk_device_wait_frame(d, GK_SIDE_RIGHT, last, 2'000'000'000, &f), GK_OK)
        << last_error();
    last = f.index;  // the newest frame; several may have come in one read
  }
  EXPECT_EQ(f.unit_count, 18u);
  for (std::uint32_t u = 0; u < GK_UNITS_PER_SIDE; ++u) {
    EXPECT_NE(f.units[u].flags & GK_UNIT_FLAG_ORIENTATION_VALID, 0u) << "unit " << u;
  }
  ASSERT_EQ(gk_device_stop(d), GK_OK);
  EXPECT_GE(counter.frames.load(), kFrames);
  EXPECT_EQ(counter.seq_breaks.load(), 0u);  // every frame, in order, none skipped
  EXPECT_GT(counter.valid_units.load(), 100u * GK_UNITS_PER_SIDE);

  gk_stats stats{};
  stats.struct_size = sizeof stats;
  ASSERT_EQ(gk_device_get_stats(d, GK_SIDE_RIGHT, &stats), GK_OK);
  EXPECT_GE(stats.frames, kFrames);
  EXPECT_EQ(stats.crc_errors, 0u);
  EXPECT_EQ(stats.framing_errors, 0u);
  EXPECT_EQ(stats.frames_lost, 0u);
  EXPECT_EQ(stats.disconnects, 0u);
  EXPECT_GE(peer.commands(), 2u);  // GET_INFO and START, answered by the glove model
  gk_device_close(d);
  peer.stop();
}

TEST_F(SerialApi, PeerGoingAwayEndsTheStreamAsDisconnected) {
  Pty pty;
  SimGlovePeer peer(pty.master(), glove_config());
  peer.start();
  gk_device *d = nullptr;
  ASSERT_EQ(gk_device_open(&d, ("serial://" + pty.slave_path()).c_str()), GK_OK) << last_error();
  ASSERT_EQ(gk_device_start(d), GK_OK);
  gk_frame f = new_frame();
  ASSERT_EQ(gk_device_wait_frame(d, GK_SIDE_RIGHT, 0, 2'000'000'000, &f), GK_OK) << last_error();
  peer.stop();
  pty.close_master();  // the glove is switched off
  gk_result r = GK_OK;
  std::uint64_t last = f.index;
  while ((r = gk_device_wait_frame(d, GK_SIDE_RIGHT, last, 2'000'000'000, &f)) == GK_OK) {
    last = f.index;  // frames already in the pipe
  }
  EXPECT_EQ(r, GK_ERROR_DISCONNECTED) << gk_result_string(r);
  gk_stats stats{};
  stats.struct_size = sizeof stats;
  ASSERT_EQ(gk_device_get_stats(d, GK_SIDE_RIGHT, &stats), GK_OK);
  EXPECT_EQ(stats.disconnects, 1u);
  gk_device_close(d);
}

TEST_F(SerialApi, ErrorsNameTheProblem) {
  gk_device *d = nullptr;
  EXPECT_EQ(gk_device_open(&d, "serial:///dev/ttyGLOVEKIT-missing?baud=921600"),
            GK_ERROR_NOT_FOUND);
  EXPECT_EQ(d, nullptr);
  EXPECT_NE(last_error().find("/dev/ttyGLOVEKIT-missing"), std::string::npos) << last_error();

  EXPECT_EQ(gk_device_open(&d, "serial://"), GK_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(last_error().find("needs a port"), std::string::npos) << last_error();

  EXPECT_EQ(gk_device_open(&d, "serial:///dev/null"), GK_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(last_error().find("not a serial port"), std::string::npos) << last_error();

  Pty pty;
  const std::string base = "serial://" + pty.slave_path();
  EXPECT_EQ(gk_device_open(&d, (base + "?baud=12345").c_str()), GK_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(last_error().find("921600"), std::string::npos) << last_error();
  EXPECT_EQ(gk_device_open(&d, (base + "?baud=fast").c_str()), GK_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(last_error().find("not an integer"), std::string::npos) << last_error();
  EXPECT_EQ(gk_device_open(&d, (base + "?flow=xonxoff").c_str()), GK_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(last_error().find("flow=xonxoff is not none or rtscts"), std::string::npos)
      << last_error();
  EXPECT_EQ(gk_device_open(&d, (base + "?parity=even").c_str()), GK_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(last_error().find("baud, flow"), std::string::npos) << last_error();

  // A port that answers nothing: the hello wait ends with a timeout naming the port.
  EXPECT_EQ(gk_device_open(&d, (base + "?baud=115200&flow=none").c_str()), GK_ERROR_TIMEOUT);
  EXPECT_NE(last_error().find(pty.slave_path()), std::string::npos) << last_error();
}

TEST_F(SerialApi, ASecondOpenOfTheSamePortIsBusy) {
  Pty pty;
  SimGlovePeer peer(pty.master(), glove_config());
  peer.start();
  const std::string uri = "serial://" + pty.slave_path();
  gk_device *first = nullptr;
  ASSERT_EQ(gk_device_open(&first, uri.c_str()), GK_OK) << last_error();
  gk_device *second = nullptr;
  EXPECT_EQ(gk_device_open(&second, uri.c_str()), GK_ERROR_IO);
  EXPECT_EQ(second, nullptr);
  EXPECT_NE(last_error().find("busy"), std::string::npos) << last_error();
  gk_device_close(first);
  ASSERT_EQ(gk_device_open(&second, uri.c_str()), GK_OK) << last_error();  // free again
  gk_device_close(second);
  peer.stop();
}

}  // namespace
