// SPDX-License-Identifier: Apache-2.0
// Compact mode with the calibration blob applied on the device: a glove whose units have
// per-unit scale, misalignment and offset errors (Fang et al. 2017 eq. 5, in the register model)
// fused on the device without and with its calibration blob; the blob loaded at boot and when
// the host writes one; units without a usable record flagged UNCALIBRATED; refused blobs (CRC,
// version, unit mask, NaN/inf, matrices that are not positive definite, another glove's) leave
// every unit nominal with the reason in the compact state.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <Eigen/LU>
#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iterator>
#include <limits>
#include <string>
#include <vector>

#include "fw_test_support.hpp"

extern "C" {
#include "app/calib_store.h"
#include "app/compact.h"
#include "protocol/gk_calib_blob.h"
}

namespace {

using gk::fw::test::Rig;
using Bytes = std::vector<std::uint8_t>;
using Mat3 = Eigen::Matrix3d;
using Vec3 = Eigen::Vector3d;

constexpr double kPi = 3.14159265358979323846;
constexpr double kRadToDeg = 180.0 / kPi;
constexpr double kGravity_m_s2 = 9.80665;
const Vec3 kField_enu_uT(0.0, 20.0, -40.0);  // 20 uT north, 40 uT down (mid-latitude)

// ---- the glove's errors and motion -----------------------------------------------------------

// Deterministic per-unit errors of the size the paper's Table 1 and a glove's electronics give:
// accel scale +-4 %, misalignment +-2 %, offset up to 0.4 m/s^2; gyro scale +-2 %, offset up to
// 0.015 rad/s; mag soft iron +-12 %, hard iron up to 18 uT.
gk_fw_sim_unit_error unit_error(int unit) {
  gk_fw_sim_unit_error e;
  gk_fw_sim_unit_error_none(&e);
  const double u = unit + 1.0;
  const auto fill = [u](gk_fw_sim_sensor_error &s, double scale, double mis, double bias,
                        double phase) {
    for (int r = 0; r < 3; ++r) {
      for (int k = 0; k < 3; ++k) {
        s.m[3 * r + k] = r == k ? 1.0 + scale * std::sin(1.3 * u + 2.1 * r + phase)
                                : mis * std::cos(0.7 * u + 1.9 * r + 3.1 * k + phase);
      }
      s.b[r] = bias * std::sin(2.3 * u + 1.7 * r + phase);
    }
  };
  fill(e.accel, 0.04, 0.02, 0.4, 0.0);
  fill(e.gyro, 0.02, 0.01, 0.015, 1.0);
  fill(e.mag, 0.12, 0.06, 18.0, 2.0);
  return e;
}

// Unit i's orientation q_enu_from_imu at t_s: heading turning at 10 + 3 i deg/s with a wobble,
// tilts of up to 35 deg about both horizontal axes (the hand turning, bending, waving).
Eigen::Quaterniond truth(int unit, double t_s) {
  const double i = unit;
  const double psi = (10.0 + 3.0 * i) * kPi / 180.0 * t_s + 0.5 * std::sin(0.3 * t_s + i);
  const double theta = 0.6 * std::sin(0.7 * t_s + 0.5 * i);
  const double phi = 0.5 * std::sin(0.45 * t_s + 1.1 * i);
  return Eigen::Quaterniond(Eigen::AngleAxisd(psi, Vec3::UnitZ()) *
                            Eigen::AngleAxisd(theta, Vec3::UnitX()) *
                            Eigen::AngleAxisd(phi, Vec3::UnitY()));
}

// Body rate from the trajectory: q(t - h)^-1 q(t + h) = exp(omega_imu 2h).
Vec3 body_rate_rad_s(int unit, double t_s) {
  const double h = 1e-4;
  const Eigen::AngleAxisd d(truth(unit, t_s - h).conjugate() * truth(unit, t_s + h));
  return d.axis() * d.angle() / (2.0 * h);
}

void set_motion(Rig &rig, double t_s, bool with_errors) {
  for (int i = 0; i < GK_FW_UNIT_COUNT; ++i) {
    const Mat3 R_enu_from_imu = truth(i, t_s).toRotationMatrix();
    const Vec3 accel = R_enu_from_imu.transpose() * Vec3(0.0, 0.0, kGravity_m_s2);
    const Vec3 gyro = body_rate_rad_s(i, t_s);
    const Vec3 mag = R_enu_from_imu.transpose() * kField_enu_uT;
    const gk_fw_sim_unit_error e = unit_error(i);
    gk_fw_mpu_model_set_true(&rig.model(i), with_errors ? &e : nullptr, accel.data(), gyro.data(),
                             mag.data());
  }
}

// ---- the blob -------------------------------------------------------------------------------
// Written by the shared C writer (gk_calib_blob_write, whose output the SDK's C++ decoder reads:
// tests/store/calib_blob_c_test.cpp); SdkGoldenBlobIsApplied below reads the C++ writer's.

struct UnitEntry {
  int unit;
  std::uint8_t gyro_range = 3;
  std::uint8_t accel_range = 3;
  std::uint8_t asa[3] = {128, 128, 128};
  Mat3 C[3] = {Mat3::Identity(), Mat3::Identity(), Mat3::Identity()};  // accel, gyro, mag
  Vec3 b[3] = {Vec3::Zero(), Vec3::Zero(), Vec3::Zero()};
};

// Re-seals length and CRC after an edit, so that the checks behind the CRC are reached.
void seal(Bytes &b) {
  const auto n = static_cast<std::uint32_t>(b.size());
  for (std::size_t k = 0; k < 4; ++k) b[8 + k] = static_cast<std::uint8_t>(n >> (8 * k));
  const std::uint32_t head = gk_proto_crc32c(0, b.data(), 12);
  const std::uint32_t crc = gk_proto_crc32c(head, b.data() + 16, b.size() - 16);
  for (std::size_t k = 0; k < 4; ++k) b[12 + k] = static_cast<std::uint8_t>(crc >> (8 * k));
}

Bytes make_blob(const std::vector<UnitEntry> &units, const char *serial = "GK-HOST-TEST",
                std::uint8_t side = GK_PROTO_SIDE_LEFT) {
  std::vector<gk_calib_blob_unit> records(GK_FW_UNIT_COUNT);
  const gk_calib_blob_unit *ptrs[GK_CALIB_BLOB_MAX_UNITS] = {};
  for (const UnitEntry &u : units) {
    gk_calib_blob_unit &r = records[static_cast<std::size_t>(u.unit)];
    r.gyro_range = u.gyro_range;
    r.accel_range = u.accel_range;
    std::copy_n(u.asa, 3, r.mag_asa);
    r.accepted = 1;
    r.mag_field_norm_uT = 44.7f;
    gk_calib_blob_correction *c[3] = {&r.accel, &r.gyro, &r.mag};
    for (int s = 0; s < 3; ++s) {
      for (int row = 0; row < 3; ++row) {
        for (int k = 0; k < 3; ++k)
          c[s]->correction[3 * row + k] = static_cast<float>(u.C[s](row, k));
        c[s]->bias[row] = static_cast<float>(u.b[s](row));
      }
    }
    ptrs[u.unit] = &r;
  }
  const gk_calib_blob_identity id{side, serial, 1797000000, "0.6.0", "0.1.0", 0x484F5354u};
  Bytes out(GK_FW_CALIB_CAPACITY);
  const std::size_t n = gk_calib_blob_write(out.data(), out.size(), &id, ptrs);
  EXPECT_GT(n, 0u);
  out.resize(n);
  return out;
}

// The exact calibration of the simulated errors: C = M^-1, bias b (eq. 6).
std::vector<UnitEntry> exact_calibration(const Rig &rig) {
  std::vector<UnitEntry> units;
  for (int i = 0; i < GK_FW_UNIT_COUNT; ++i) {
    const gk_fw_sim_unit_error e = unit_error(i);
    UnitEntry u;
    u.unit = i;
    std::copy_n(rig.sim.unit[i / 3][i % 3].asa, 3, u.asa);
    const gk_fw_sim_sensor_error *s[3] = {&e.accel, &e.gyro, &e.mag};
    for (int k = 0; k < 3; ++k) {
      const Mat3 M = Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(s[k]->m);
      u.C[k] = M.inverse();
      u.b[k] = Vec3(s[k]->b[0], s[k]->b[1], s[k]->b[2]);
    }
    units.push_back(u);
  }
  return units;
}

std::vector<gk_proto_packet> write_blob(Rig &rig, const Bytes &blob, std::uint16_t token) {
  std::vector<gk_proto_packet> replies;
  std::uint32_t offset = 0;
  do {
    const auto n = static_cast<std::uint16_t>(
        std::min<std::size_t>(GK_PROTO_CALIB_CHUNK_MAX, blob.size() - offset));
    gk_proto_packet c{};
    c.type = GK_PROTO_PKT_CMD_WRITE_CALIB;
    c.body.write_calib.token = token++;
    c.body.write_calib.offset = offset;
    c.body.write_calib.total_length = static_cast<std::uint32_t>(blob.size());
    c.body.write_calib.length = n;
    c.body.write_calib.flags = offset + n == blob.size() ? GK_PROTO_CALIB_COMMIT : 0;
    std::copy_n(blob.data() + offset, n, c.body.write_calib.data);
    const auto r = rig.command(c);
    if (r.size() != 1) break;
    replies.push_back(r[0]);
    if (r[0].type != GK_PROTO_PKT_ACK) break;
    offset += n;
  } while (offset < blob.size());
  return replies;
}

void store_before_boot(Rig &rig, const Bytes &blob) {
  gk_fw_calib_store s;
  gk_fw_calib_store_open(&s, &rig.flash);
  ASSERT_EQ(gk_fw_calib_store_write(&s, blob.data(), static_cast<std::uint32_t>(blob.size())),
            GK_FW_CALIB_OK);
}

// ---- running compact mode --------------------------------------------------------------------

struct Errors {
  double rms_deg = 0;
  double max_deg = 0;
  double rms_tilt_deg = 0;
  int frames = 0;
  std::uint32_t status_or = 0;
  std::uint32_t status_and = 0xFF;
};

double angle_deg(const Eigen::Quaterniond &a, const Eigen::Quaterniond &b) {
  return Eigen::AngleAxisd(b.conjugate() * a).angle() * kRadToDeg;
}

// Streams compact frames at 50 Hz for @p seconds of the motion; orientation errors against the
// truth at each frame's t_us, over the frames after @p settle_s (the filters' convergence).
Errors run_compact(Rig &rig, double seconds, double settle_s, bool with_errors) {
  gk_proto_packet mode{};
  mode.type = GK_PROTO_PKT_CMD_SET_MODE;
  mode.body.set_mode.token = 1;
  mode.body.set_mode.mode = GK_PROTO_MODE_COMPACT;
  EXPECT_EQ(rig.command(mode).at(0).type, GK_PROTO_PKT_ACK);
  gk_proto_packet rate{};
  rate.type = GK_PROTO_PKT_CMD_SET_RATE;
  rate.body.set_rate.token = 2;
  rate.body.set_rate.rate_hz = 50;
  EXPECT_EQ(rig.command(rate).at(0).type, GK_PROTO_PKT_ACK);
  const std::uint64_t t0 = 1000000;
  EXPECT_EQ(rig.command(gk::fw::test::plain(GK_PROTO_PKT_CMD_START, 3), t0).at(0).type,
            GK_PROTO_PKT_ACK);
  Errors e;
  double sum2 = 0;
  double tilt2 = 0;
  int n = 0;
  const auto end_us = t0 + static_cast<std::uint64_t>(seconds * 1e6);
  for (std::uint64_t t = t0; t <= end_us; t += 1000) {
    if (gk_fw_device_frame_due(&rig.dev, t)) {
      set_motion(rig, static_cast<double>(t - t0) * 1e-6, with_errors);
    }
    gk_fw_device_poll(&rig.dev, t);
    for (const gk_proto_packet &p : rig.take()) {
      if (p.type != GK_PROTO_PKT_COMPACT_SAMPLES) continue;
      const gk_proto_compact_samples &f = p.body.compact;
      const double ts = static_cast<double>(f.t_us - t0) * 1e-6;
      for (int i = 0; i < f.unit_count; ++i) {
        e.status_or |= f.units[i].status;
        e.status_and &= f.units[i].status;
        if (ts < settle_s || (f.units[i].status & GK_PROTO_UNIT_ORIENTATION_INVALID)) continue;
        const std::int16_t *q = f.units[i].q_nav_from_imu_q14;
        const Eigen::Quaterniond got(q[0] / 16384.0, q[1] / 16384.0, q[2] / 16384.0,
                                     q[3] / 16384.0);
        const Eigen::Quaterniond want = truth(i, ts);
        const double err = angle_deg(got.normalized(), want);
        // Tilt error: the angle between the estimated and the true up axis in the IMU frame.
        const Vec3 up_got = got.normalized().conjugate() * Vec3::UnitZ();
        const Vec3 up_want = want.conjugate() * Vec3::UnitZ();
        const double tilt = std::acos(std::clamp(up_got.dot(up_want), -1.0, 1.0)) * kRadToDeg;
        sum2 += err * err;
        tilt2 += tilt * tilt;
        e.max_deg = std::max(e.max_deg, err);
        ++n;
      }
      ++e.frames;
    }
  }
  e.rms_deg = n > 0 ? std::sqrt(sum2 / n) : 1e9;
  e.rms_tilt_deg = n > 0 ? std::sqrt(tilt2 / n) : 1e9;
  return e;
}

int count_calib(const Rig &rig, gk_fw_compact_calib what) {
  int n = 0;
  for (const gk_fw_compact_unit &u : rig.dev.compact.unit) n += u.calib == what ? 1 : 0;
  return n;
}

// ---- tests -----------------------------------------------------------------------------------

TEST(CalibCompact, TheBlobCutsTheOrientationErrorOfAMiscalibratedGlove) {
  // Reference: the same motion with ideal sensors, no blob (what the filter itself achieves).
  Rig ideal;
  ideal.boot();
  const Errors ref = run_compact(ideal, 30.0, 10.0, false);

  Rig raw;
  raw.boot();
  ASSERT_EQ(count_calib(raw, GK_FW_COMPACT_CALIB_NONE), GK_FW_UNIT_COUNT);
  const Errors uncal = run_compact(raw, 30.0, 10.0, true);

  Rig cal;
  store_before_boot(cal, make_blob(exact_calibration(cal)));
  cal.boot();
  ASSERT_EQ(count_calib(cal, GK_FW_COMPACT_CALIB_APPLIED), GK_FW_UNIT_COUNT);
  EXPECT_EQ(cal.dev.compact.blob_problem.status, GK_CALIB_BLOB_OK);
  const Errors calib = run_compact(cal, 30.0, 10.0, true);

  std::printf(
      "[ figures  ] 18 units, 30 s, errors over 10..30 s (%d frames each): ideal sensors rms "
      "%.3f deg (max %.3f, tilt rms %.3f); miscalibrated, no blob: rms %.3f deg (max %.3f, tilt "
      "rms %.3f); miscalibrated, blob applied: rms %.3f deg (max %.3f, tilt rms %.3f)\n",
      calib.frames, ref.rms_deg, ref.max_deg, ref.rms_tilt_deg, uncal.rms_deg, uncal.max_deg,
      uncal.rms_tilt_deg, calib.rms_deg, calib.max_deg, calib.rms_tilt_deg);
  RecordProperty("uncalibrated_rms_mdeg", static_cast<int>(uncal.rms_deg * 1000));
  RecordProperty("calibrated_rms_mdeg", static_cast<int>(calib.rms_deg * 1000));
  RecordProperty("ideal_rms_mdeg", static_cast<int>(ref.rms_deg * 1000));

  EXPECT_GE(uncal.frames, 1400);
  EXPECT_EQ(calib.frames, uncal.frames);
  // The errors matter uncorrected, and the correction removes them: the calibrated glove is
  // within a small margin of ideal sensors (float32 blob values, ADC rounding) and several
  // times better than the uncorrected one.
  EXPECT_GT(uncal.rms_deg, 2.0);
  EXPECT_LT(calib.rms_deg, uncal.rms_deg / 4.0);
  EXPECT_LT(calib.rms_deg, ref.rms_deg + 0.3);
  EXPECT_LT(calib.max_deg, uncal.max_deg / 2.0);
  // Status: every unit UNCALIBRATED without the blob, none with it.
  EXPECT_EQ(uncal.status_and & GK_PROTO_UNIT_UNCALIBRATED, GK_PROTO_UNIT_UNCALIBRATED);
  EXPECT_EQ(calib.status_or & GK_PROTO_UNIT_UNCALIBRATED, 0u);
}

TEST(CalibCompact, AHostWriteAppliesAtOnceAndSurvivesAReboot) {
  Rig rig;
  rig.boot();
  rig.take();
  EXPECT_EQ(count_calib(rig, GK_FW_COMPACT_CALIB_NONE), GK_FW_UNIT_COUNT);
  const auto replies = write_blob(rig, make_blob(exact_calibration(rig)), 10);
  ASSERT_FALSE(replies.empty());
  EXPECT_EQ(replies.back().type, GK_PROTO_PKT_ACK);
  EXPECT_EQ(count_calib(rig, GK_FW_COMPACT_CALIB_APPLIED), GK_FW_UNIT_COUNT);
  // The unit's conversion is the record's: accel counts (0, 0, 2048) give C (1 g e_z - b).
  const gk_fw_sim_unit_error e = unit_error(4);
  const Mat3 M = Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(e.accel.m);
  const Vec3 want = M.inverse() * (Vec3(0, 0, 2048.0 * 16.0 / 32768.0 * kGravity_m_s2) -
                                   Vec3(e.accel.b[0], e.accel.b[1], e.accel.b[2]));
  const gk_fw_compact_affine &a = rig.dev.compact.unit[4].accel;
  for (int r = 0; r < 3; ++r) {
    EXPECT_NEAR(a.gain[3 * r + 2] * 2048.0f - a.offset[r], want(r), 1e-5) << r;
  }
  rig.boot();  // power cycle: loaded from flash
  EXPECT_EQ(count_calib(rig, GK_FW_COMPACT_CALIB_APPLIED), GK_FW_UNIT_COUNT);
  // A blob of length 0 clears the copy: back to nominal.
  gk_proto_packet clear{};
  clear.type = GK_PROTO_PKT_CMD_WRITE_CALIB;
  clear.body.write_calib.token = 40;
  clear.body.write_calib.flags = GK_PROTO_CALIB_COMMIT;
  EXPECT_EQ(rig.command(clear).at(0).type, GK_PROTO_PKT_ACK);
  EXPECT_EQ(count_calib(rig, GK_FW_COMPACT_CALIB_NONE), GK_FW_UNIT_COUNT);
  EXPECT_EQ(rig.dev.compact.blob_problem.status, GK_CALIB_BLOB_OK);
}

TEST(CalibCompact, UnitsWithoutAUsableRecordRunNominalAndSaySo) {
  Rig rig;
  std::vector<UnitEntry> units = exact_calibration(rig);
  units.pop_back();         // unit 17: no record
  units[3].gyro_range = 2;  // unit 3: fitted at +-1000 deg/s, the device runs +-2000
  store_before_boot(rig, make_blob(units));
  rig.boot();
  EXPECT_EQ(rig.dev.compact.unit[17].calib, GK_FW_COMPACT_CALIB_NONE);
  EXPECT_EQ(rig.dev.compact.unit[3].calib, GK_FW_COMPACT_CALIB_RANGE_MISMATCH);
  EXPECT_EQ(count_calib(rig, GK_FW_COMPACT_CALIB_APPLIED), GK_FW_UNIT_COUNT - 2);
  // The boot hello (protocol 1.2) names each unit's state: the blob itself was accepted.
  const auto hello = rig.take();
  ASSERT_FALSE(hello.empty());
  ASSERT_EQ(hello[0].type, GK_PROTO_PKT_DEVICE_INFO);
  const gk_proto_device_info &d = hello[0].body.device_info;
  EXPECT_EQ(d.calib_problem.status, 0);
  for (int i = 0; i < GK_FW_UNIT_COUNT; ++i) {
    const unsigned want = i == 17  ? GK_PROTO_UNIT_CALIB_NONE
                          : i == 3 ? GK_PROTO_UNIT_CALIB_RANGE_MISMATCH
                                   : GK_PROTO_UNIT_CALIB_APPLIED;
    EXPECT_EQ(d.unit_state[i].calib, want) << "unit " << i;
  }
  // In the frames: UNCALIBRATED on units 3 and 17 only.
  gk_proto_packet mode{};
  mode.type = GK_PROTO_PKT_CMD_SET_MODE;
  mode.body.set_mode.token = 1;
  mode.body.set_mode.mode = GK_PROTO_MODE_COMPACT;
  rig.command(mode);
  rig.command(gk::fw::test::plain(GK_PROTO_PKT_CMD_START, 2), 0);
  int frames = 0;
  for (std::uint64_t t = 0; t <= 200000; t += 1000) {
    if (gk_fw_device_frame_due(&rig.dev, t)) set_motion(rig, static_cast<double>(t) * 1e-6, true);
    gk_fw_device_poll(&rig.dev, t);
    for (const gk_proto_packet &p : rig.take()) {
      if (p.type != GK_PROTO_PKT_COMPACT_SAMPLES) continue;
      ++frames;
      for (int i = 0; i < GK_FW_UNIT_COUNT; ++i) {
        const bool flagged = (p.body.compact.units[i].status & GK_PROTO_UNIT_UNCALIBRATED) != 0;
        EXPECT_EQ(flagged, i == 3 || i == 17) << "unit " << i;
      }
    }
  }
  EXPECT_GT(frames, 5);
}

TEST(CalibCompact, SdkGoldenBlobIsApplied) {
  std::ifstream in(GK_FW_SDK_GOLDEN_BLOB, std::ios::binary);
  const Bytes golden((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  ASSERT_FALSE(golden.empty());
  Rig rig;
  store_before_boot(rig, golden);
  rig.boot();
  EXPECT_EQ(rig.dev.compact.blob_problem.status, GK_CALIB_BLOB_OK);
  // All units but the ring distal (segment 13) have records with the device's ranges.
  for (int i = 0; i < GK_FW_UNIT_COUNT; ++i) {
    EXPECT_EQ(rig.dev.compact.unit[i].calib, i == GK_PROTO_SEG_RING_DISTAL
                                                 ? GK_FW_COMPACT_CALIB_NONE
                                                 : GK_FW_COMPACT_CALIB_APPLIED)
        << "unit " << i;
  }
}

void put_f32(Bytes &b, std::size_t at, float v) {
  const auto u = std::bit_cast<std::uint32_t>(v);
  for (int k = 0; k < 4; ++k)
    b[at + static_cast<std::size_t>(k)] = static_cast<std::uint8_t>(u >> (8 * k));
}

TEST(CalibCompact, RefusedBlobsLeaveEveryUnitNominalWithTheReason) {
  Rig base;
  const Bytes good = make_blob(exact_calibration(base));
  gk_calib_blob_info info;
  ASSERT_EQ(gk_calib_blob_check(good.data(), good.size(), &info, nullptr), GK_CALIB_BLOB_OK);
  const std::size_t u5 = info.unit_offset[5];
  const std::size_t accel = u5 + 5, gyro = u5 + 53, mag = u5 + 101;
  struct Case {
    const char *what;
    Bytes blob;
    gk_calib_blob_status want;
    int unit;
    gk_calib_blob_sensor sensor;
  };
  std::vector<Case> cases;
  const auto damaged = [&](auto edit, bool reseal) {
    Bytes b = good;
    edit(b);
    if (reseal) seal(b);
    return b;
  };
  cases.push_back({"a damaged byte (CRC)", damaged([](Bytes &b) { b[60] ^= 0x01; }, false),
                   GK_CALIB_BLOB_BAD_CRC, -1, GK_CALIB_BLOB_SENSOR_NONE});
  cases.push_back({"format 2.0", damaged([](Bytes &b) { b[4] = 2; }, true),
                   GK_CALIB_BLOB_BAD_VERSION, -1, GK_CALIB_BLOB_SENSOR_NONE});
  cases.push_back({"a unit bit above 17 (unit count)",
                   damaged([&](Bytes &b) { b[info.unit_offset[0] - 2] |= 0x04; }, true),
                   GK_CALIB_BLOB_BAD_UNIT_MASK, -1, GK_CALIB_BLOB_SENSOR_NONE});
  cases.push_back(
      {"NaN in unit 5's accel correction",
       damaged([&](Bytes &b) { put_f32(b, accel + 8, std::numeric_limits<float>::quiet_NaN()); },
               true),
       GK_CALIB_BLOB_NOT_FINITE, 5, GK_CALIB_BLOB_SENSOR_ACCEL});
  cases.push_back(
      {"inf in unit 5's mag bias",
       damaged([&](Bytes &b) { put_f32(b, mag + 36, -std::numeric_limits<float>::infinity()); },
               true),
       GK_CALIB_BLOB_NOT_FINITE, 5, GK_CALIB_BLOB_SENSOR_MAG});
  cases.push_back({"unit 5's gyro correction mirrored (det < 0)",
                   damaged(
                       [&](Bytes &b) {
                         for (std::size_t k = 0; k < 3; ++k)
                           put_f32(b, gyro + 4 * k, k == 0 ? -1.0f : 0.0f);
                       },
                       true),
                   GK_CALIB_BLOB_NOT_POSITIVE_DEFINITE, 5, GK_CALIB_BLOB_SENSOR_GYRO});
  cases.push_back({"unit 5's mag correction singular",
                   damaged(
                       [&](Bytes &b) {
                         for (std::size_t k = 0; k < 3; ++k) put_f32(b, mag + 12 + 4 * k, 0.0f);
                       },
                       true),
                   GK_CALIB_BLOB_NOT_POSITIVE_DEFINITE, 5, GK_CALIB_BLOB_SENSOR_MAG});
  cases.push_back({"unit 5's accel gain 2.5",
                   damaged([&](Bytes &b) { put_f32(b, accel, 2.5f); }, true),
                   GK_CALIB_BLOB_IMPLAUSIBLE_GAIN, 5, GK_CALIB_BLOB_SENSOR_ACCEL});
  cases.push_back({"another glove's blob", make_blob(exact_calibration(base), "GK-OTHER-0002"),
                   GK_CALIB_BLOB_OTHER_DEVICE, -1, GK_CALIB_BLOB_SENSOR_NONE});
  cases.push_back({"the right glove's blob",
                   make_blob(exact_calibration(base), "GK-HOST-TEST", GK_PROTO_SIDE_RIGHT),
                   GK_CALIB_BLOB_OTHER_DEVICE, -1, GK_CALIB_BLOB_SENSOR_NONE});
  cases.push_back(
      {"not a blob", Bytes(100, 0x5A), GK_CALIB_BLOB_BAD_MAGIC, -1, GK_CALIB_BLOB_SENSOR_NONE});
  for (const Case &c : cases) {
    SCOPED_TRACE(c.what);
    Rig rig;
    rig.boot();
    rig.take();
    // First a good blob, applied; then the bad one replaces it (the store keeps opaque bytes,
    // docs/formats.md: ACKed), and compact mode ignores it.
    ASSERT_EQ(write_blob(rig, good, 1).back().type, GK_PROTO_PKT_ACK);
    ASSERT_EQ(count_calib(rig, GK_FW_COMPACT_CALIB_APPLIED), GK_FW_UNIT_COUNT);
    const auto r = write_blob(rig, c.blob, 100);
    ASSERT_FALSE(r.empty());
    EXPECT_EQ(r.back().type, GK_PROTO_PKT_ACK);
    EXPECT_EQ(rig.dev.compact.blob_problem.status, c.want)
        << gk_calib_blob_status_text(rig.dev.compact.blob_problem.status);
    EXPECT_EQ(rig.dev.compact.blob_problem.unit, c.unit);
    EXPECT_EQ(rig.dev.compact.blob_problem.sensor, c.sensor);
    EXPECT_EQ(count_calib(rig, GK_FW_COMPACT_CALIB_BLOB_REFUSED), GK_FW_UNIT_COUNT);
    // DEVICE_INFO (protocol 1.2) tells the host why: status, unit, sensor, offset.
    gk_proto_packet get{};
    get.type = GK_PROTO_PKT_CMD_GET_INFO;
    get.body.cmd.token = 0x600D;
    const auto got = rig.command(get);
    ASSERT_EQ(got.size(), 1u);
    ASSERT_EQ(got[0].type, GK_PROTO_PKT_DEVICE_INFO);
    const gk_proto_device_info &d = got[0].body.device_info;
    ASSERT_TRUE(gk_proto_device_info_has_unit_state(&d));
    EXPECT_EQ(d.calib_problem.status, static_cast<std::uint8_t>(c.want));
    EXPECT_EQ(d.calib_problem.unit,
              c.unit < 0 ? GK_PROTO_CALIB_PROBLEM_NO_UNIT : static_cast<unsigned>(c.unit));
    EXPECT_EQ(d.calib_problem.sensor, static_cast<std::uint8_t>(c.sensor));
    EXPECT_EQ(d.calib_problem.offset, rig.dev.compact.blob_problem.offset);
    EXPECT_NE(d.flags & GK_PROTO_INFO_CALIB_STORED, 0);
    for (int i = 0; i < GK_FW_UNIT_COUNT; ++i) {
      EXPECT_EQ(d.unit_state[i].calib, GK_PROTO_UNIT_CALIB_BLOB_REFUSED) << "unit " << i;
    }
    // Also at the next boot (the bad blob is the newest valid slot), in the boot hello too.
    rig.boot();
    EXPECT_EQ(rig.dev.compact.blob_problem.status, c.want);
    EXPECT_EQ(count_calib(rig, GK_FW_COMPACT_CALIB_BLOB_REFUSED), GK_FW_UNIT_COUNT);
    const auto hello = rig.take();
    ASSERT_FALSE(hello.empty());
    ASSERT_EQ(hello[0].type, GK_PROTO_PKT_DEVICE_INFO);
    EXPECT_EQ(hello[0].body.device_info.calib_problem.status, static_cast<std::uint8_t>(c.want));
    // Every unit's compact status says so.
    gk_proto_compact_samples frame{};
    gk_fw_compact_frame(&rig.dev.compact, &frame);
    for (int i = 0; i < GK_FW_UNIT_COUNT; ++i) {
      EXPECT_NE(frame.units[i].status & GK_PROTO_UNIT_UNCALIBRATED, 0u) << "unit " << i;
    }
  }
}

}  // namespace
