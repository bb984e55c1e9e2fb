// SPDX-License-Identifier: Apache-2.0
// The simulator entry points: wire bytes and ground truth of the built-in simulated glove.
#include <glovekit/glovekit.h>

#include <array>
#include <memory>
#include <stdexcept>

#include "capi/error.hpp"
#include "capi/struct_size.hpp"
#include "sim/sim_stream.hpp"

struct gk_sim {
  gk::sim::SimConfig config;
  std::array<std::unique_ptr<gk::sim::SimGlove>, 2> gloves;  // [left, right]
  std::array<std::unique_ptr<gk::sim::SideFrame>, 2> frames;
};

namespace {

using gk::capi::fail;
using gk::capi::failf;
using gk::capi::guard;

void put_quat(float out[4], const Eigen::Quaterniond &q) {
  out[0] = static_cast<float>(q.w());
  out[1] = static_cast<float>(q.x());
  out[2] = static_cast<float>(q.y());
  out[3] = static_cast<float>(q.z());
}

void put_vec(float out[3], const Eigen::Vector3d &v) {
  for (int i = 0; i < 3; ++i) out[i] = static_cast<float>(v[i]);
}

gk_result glove_of(const char *fn, gk_sim *sim, const gk_side &side, gk::sim::SimGlove *&glove) {
  if (sim == nullptr) return failf(GK_ERROR_INVALID_ARGUMENT, "{}: sim is NULL", fn);
  const std::int32_t bits = gk::capi::enum_bits(side);
  if (bits != GK_SIDE_LEFT && bits != GK_SIDE_RIGHT) {
    return failf(GK_ERROR_INVALID_ARGUMENT, "{}: side {} is not a gk_side", fn, bits);
  }
  glove = sim->gloves[static_cast<std::size_t>(side)].get();
  if (glove == nullptr) {
    return failf(GK_ERROR_NOT_FOUND, "{}: this simulator has no {} glove (see side=)", fn,
                 side == GK_SIDE_LEFT ? "left" : "right");
  }
  return GK_OK;
}

void fill_truth(const gk::sim::SideFrame &f, gk_sim_truth &t) {
  t.side = f.side == gk::skeleton::Side::Left ? GK_SIDE_LEFT : GK_SIDE_RIGHT;
  t.t_s = f.t_s;
  t.device_time_us = static_cast<int64_t>(f.raw.t_us);
  t.sequence = f.raw.seq;
  for (std::size_t u = 0; u < GK_UNITS_PER_SIDE; ++u) {
    const auto &in = f.units[u];
    auto &out = t.units[u];
    put_quat(out.q_world_from_imu, in.q_world_from_imu);
    put_quat(out.q_body_from_imu, in.q_body_from_imu);
    put_vec(out.sample.accel_m_s2, in.sample.accel_m_s2);
    put_vec(out.sample.gyro_rad_s, in.sample.gyro_rad_s);
    put_vec(out.sample.mag_uT, in.sample.mag_uT);
    out.sample.flags = 0;
  }
  for (std::size_t j = 0; j < GK_JOINT_COUNT; ++j) {
    put_vec(t.joints[j].position_m, f.pose.p_body_joint_m[j]);
    put_quat(t.joints[j].orientation, f.pose.q_body_from_joint[j]);
    t.joints[j].radius_m = static_cast<float>(f.pose.joint_radius_m[j]);
    t.joints[j].valid = 1;
  }
  for (std::size_t d = 0; d < GK_DOF_COUNT; ++d) {
    t.joint_angles_rad[d] = static_cast<float>(f.q.rad[d]);
  }
}

}  // namespace

extern "C" {

GK_API gk_result gk_sim_open(gk_sim **out_sim, const char *uri) {
  return guard("gk_sim_open", [&] {
    if (out_sim == nullptr) return fail(GK_ERROR_INVALID_ARGUMENT, "gk_sim_open: out_sim is NULL");
    *out_sim = nullptr;
    if (uri == nullptr) return fail(GK_ERROR_INVALID_ARGUMENT, "gk_sim_open: uri is NULL");
    auto sim = std::make_unique<gk_sim>();
    try {
      sim->config = gk::sim::parse_sim_uri(uri);
      sim->config.autostart = true;
      for (gk::skeleton::Side side : {gk::skeleton::Side::Left, gk::skeleton::Side::Right}) {
        const bool wanted = sim->config.sides == gk::sim::SideSelection::Both ||
                            (side == gk::skeleton::Side::Left) ==
                                (sim->config.sides == gk::sim::SideSelection::Left);
        if (!wanted) continue;
        const auto i = static_cast<std::size_t>(side);
        sim->gloves[i] = std::make_unique<gk::sim::SimGlove>(sim->config, side);
        sim->frames[i] = std::make_unique<gk::sim::SideFrame>();
      }
    } catch (const std::invalid_argument &e) {
      return failf(GK_ERROR_INVALID_ARGUMENT, "gk_sim_open: {}", e.what());
    }
    *out_sim = sim.release();
    return GK_OK;
  });
}

GK_API gk_result gk_sim_close(gk_sim *sim) {
  delete sim;
  return GK_OK;
}

GK_API gk_result gk_sim_hello(gk_sim *sim, gk_side side, uint8_t *buffer, uint32_t capacity,
                              uint32_t *out_length) {
  return guard("gk_sim_hello", [&] {
    gk::sim::SimGlove *glove = nullptr;
    if (gk_result r = glove_of("gk_sim_hello", sim, side, glove); r != GK_OK) return r;
    if (buffer == nullptr || out_length == nullptr) {
      return fail(GK_ERROR_INVALID_ARGUMENT, "gk_sim_hello: buffer or out_length is NULL");
    }
    if (capacity < gk::sim::kMaxFrameBytes) {
      return failf(GK_ERROR_BUFFER_TOO_SMALL, "gk_sim_hello: capacity {} < {}", capacity,
                   gk::sim::kMaxFrameBytes);
    }
    *out_length = static_cast<uint32_t>(glove->encode_device_info(0, {buffer, capacity}));
    return GK_OK;
  });
}

GK_API gk_result gk_sim_next_frame(gk_sim *sim, gk_side side, uint8_t *buffer, uint32_t capacity,
                                   uint32_t *out_length, gk_sim_truth *out_truth) {
  return guard("gk_sim_next_frame", [&] {
    const char *fn = "gk_sim_next_frame";
    gk::sim::SimGlove *glove = nullptr;
    if (gk_result r = glove_of(fn, sim, side, glove); r != GK_OK) return r;
    if (buffer == nullptr || out_length == nullptr) {
      return failf(GK_ERROR_INVALID_ARGUMENT, "{}: buffer or out_length is NULL", fn);
    }
    if (capacity < gk::sim::kMaxFrameBytes) {
      return failf(GK_ERROR_BUFFER_TOO_SMALL, "{}: capacity {} < {}", fn, capacity,
                   gk::sim::kMaxFrameBytes);
    }
    if (out_truth != nullptr) {
      if (gk_result r = gk::capi::check_sized(fn, "out_truth", out_truth); r != GK_OK) return r;
    }
    auto &frame = *sim->frames[static_cast<std::size_t>(side)];
    *out_length = static_cast<uint32_t>(glove->encode_next_frame(frame, {buffer, capacity}));
    if (out_truth != nullptr) {
      gk::capi::fill_out(out_truth, [&](gk_sim_truth &full) { fill_truth(frame, full); });
    }
    return GK_OK;
  });
}

}  // extern "C"
