// SPDX-License-Identifier: Apache-2.0
// Compact mode's fusion: the SDK's QEKF (sdk/src/fusion/qekf.cpp, compiled for this target from
// the same file) behind the C interface of compact.h, fed with counts corrected by the unit
// records of the calibration blob (sdk/src/protocol/gk_calib_blob.c, the shared C reader). Single
// precision per sweep, no heap, no exceptions; double only when a blob is applied.
#include "app/compact.h"

#include <Eigen/Core>
#include <cstring>
#include <new>
#include <type_traits>

#include "fusion/qekf.hpp"
#include "fusion/status.hpp"
#include "protocol/gk_sensor_units.h"

namespace {

using Filter = gk::fusion::Qekf<float>;

static_assert(sizeof(Filter) <= GK_FW_COMPACT_FILTER_BYTES,
              "GK_FW_COMPACT_FILTER_BYTES is too small for gk::fusion::Qekf<float>");
static_assert(alignof(Filter) <= GK_FW_COMPACT_FILTER_ALIGN,
              "GK_FW_COMPACT_FILTER_ALIGN is too small for gk::fusion::Qekf<float>");
// The filters are overwritten in place by init() and never destroyed.
static_assert(std::is_trivially_destructible_v<Filter>,
              "Qekf<float> must be trivially destructible");
// DEVICE_INFO 1.2 sends gk_fw_compact_unit.calib as its gk_proto_unit_calib (device.c).
static_assert(static_cast<int>(GK_FW_COMPACT_CALIB_NONE) == GK_PROTO_UNIT_CALIB_NONE &&
                  static_cast<int>(GK_FW_COMPACT_CALIB_APPLIED) == GK_PROTO_UNIT_CALIB_APPLIED &&
                  static_cast<int>(GK_FW_COMPACT_CALIB_RANGE_MISMATCH) ==
                      GK_PROTO_UNIT_CALIB_RANGE_MISMATCH &&
                  static_cast<int>(GK_FW_COMPACT_CALIB_BLOB_REFUSED) ==
                      GK_PROTO_UNIT_CALIB_BLOB_REFUSED,
              "gk_fw_compact_calib and gk_proto_unit_calib must share their numbers");

// The sensor constants of protocol/gk_sensor_units.h (the SDK's sensor_model.hpp uses the same).
constexpr double kPi = GK_SU_PI;
constexpr double kStandardGravity_m_s2 = GK_SU_STANDARD_GRAVITY_M_S2;
constexpr double kMagUtPerLsb = GK_SU_MAG_UT_PER_LSB;  // AK8963, 16-bit output
constexpr double kMagRangeUt = GK_SU_MAG_RANGE_UT;
constexpr double kFullScale = GK_SU_INT16_FULL_SCALE;

Filter &filter_of(gk_fw_compact_unit &u) {
  return *std::launder(reinterpret_cast<Filter *>(u.filter));
}
const Filter &filter_of(const gk_fw_compact_unit &u) {
  return *std::launder(reinterpret_cast<const Filter *>(u.filter));
}

// MPU9250 datasheet ranges: 250 * 2^sel deg/s with 131 / 2^sel LSB per deg/s, 2 * 2^sel g with
// 16384 / 2^sel LSB per g.
double gyro_range_dps(std::uint8_t sel) { return gk_su_gyro_range_dps(sel); }
double accel_range_g(std::uint8_t sel) { return gk_su_accel_range_g(sel); }

// AK8963 datasheet 8.3.11: H_adj = H * ((ASA - 128) * 0.5 / 128 + 1).
float asa_factor(std::uint8_t asa) { return gk_su_ak8963_asa_adjustment_f(asa); }

using Mat3d = Eigen::Matrix3d;
using Vec3d = Eigen::Vector3d;

// out = (C S) counts - C b (sensor_model.cpp UnitConversion::from), folded in double once per
// blob and rounded to float: the per-sweep work is one float 3x3 product and a subtraction.
void fold(const gk_calib_blob_correction &rec, const Mat3d &scale, gk_fw_compact_affine &out) {
  Mat3d C;
  Vec3d b;
  for (int r = 0; r < 3; ++r) {
    for (int k = 0; k < 3; ++k) C(r, k) = static_cast<double>(rec.correction[3 * r + k]);
    b(r) = static_cast<double>(rec.bias[r]);
  }
  const Mat3d gain = C * scale;
  const Vec3d offset = C * b;
  for (int r = 0; r < 3; ++r) {
    for (int k = 0; k < 3; ++k) out.gain[3 * r + k] = static_cast<float>(gain(r, k));
    out.offset[r] = static_cast<float>(offset(r));
  }
}

gk::fusion::Vec3<float> apply(const gk_fw_compact_affine &m, const std::int16_t counts[3]) {
  const float x = static_cast<float>(counts[0]);
  const float y = static_cast<float>(counts[1]);
  const float z = static_cast<float>(counts[2]);
  return gk::fusion::Vec3<float>(m.gain[0] * x + m.gain[1] * y + m.gain[2] * z - m.offset[0],
                                 m.gain[3] * x + m.gain[4] * y + m.gain[5] * z - m.offset[1],
                                 m.gain[6] * x + m.gain[7] * y + m.gain[8] * z - m.offset[2]);
}

void clear_outputs(gk_fw_compact_unit &u) {
  filter_of(u).reset();
  u.valid = 0;
  u.status_or = 0;
  u.mag_fresh = 0;
  u.q_enu_from_imu_q14[0] = GK_PROTO_Q14_ONE;
  u.q_enu_from_imu_q14[1] = u.q_enu_from_imu_q14[2] = u.q_enu_from_imu_q14[3] = 0;
}

}  // namespace

extern "C" {

std::int16_t gk_fw_compact_q14(float v) {
  // gk_proto_q14_from_double(v) in single precision (no software double per output): v * 2^14
  // is exact in float, and so are the truncation t and the fraction scaled - t; the double
  // version's (int)(scaled +- 0.5) is t moved one away from zero when |fraction| >= 0.5. (Adding
  // 0.5 in float would round: 0.5 - 2^-25 + 0.5 is a tie that goes to 1.)
  const float scaled = v * static_cast<float>(GK_PROTO_Q14_ONE);
  if (scaled != scaled) return 0;  // NaN
  if (scaled >= 32767.0f) return 32767;
  if (scaled <= -32768.0f) return -32768;
  const auto t = static_cast<std::int32_t>(scaled);
  const float fraction = scaled - static_cast<float>(t);
  if (fraction >= 0.5f) return static_cast<std::int16_t>(t + 1);
  if (fraction <= -0.5f) return static_cast<std::int16_t>(t - 1);
  return static_cast<std::int16_t>(t);
}

std::uint16_t gk_fw_compact_sweep_rate_hz(std::uint16_t frame_rate_hz) {
  if (frame_rate_hz == 0) return 0;
  const std::uint32_t n = (GK_FW_COMPACT_MIN_FILTER_HZ + frame_rate_hz - 1u) / frame_rate_hz;
  return static_cast<std::uint16_t>(frame_rate_hz * n);
}

void gk_fw_compact_init(gk_fw_compact *c, const gk_fw_mpu_config *config) {
  gk::fusion::QekfParams params;  // the SDK engine's defaults (sdk/src/device/device.cpp)
  const double gyro_dps = gyro_range_dps(config->gyro_fs_sel);
  const double accel_g = accel_range_g(config->accel_fs_sel);
  params.gyro_range_rad_s = gyro_dps * kPi / 180.0;
  params.accel_range_m_s2 = accel_g * kStandardGravity_m_s2;
  params.mag_range_uT = kMagRangeUt;
  std::memset(c, 0, sizeof *c);
  c->gyro_fs_sel = static_cast<std::uint8_t>(config->gyro_fs_sel & 3u);
  c->accel_fs_sel = static_cast<std::uint8_t>(config->accel_fs_sel & 3u);
  c->blob_problem.unit = -1;
  // Full scale over 32768 counts: the datasheet sensitivities (16.4 LSB/(deg/s) at 2000 deg/s).
  c->gyro_rad_s_per_lsb = static_cast<float>(gyro_dps / kFullScale * kPi / 180.0);
  c->accel_m_s2_per_lsb = static_cast<float>(accel_g / kFullScale * kStandardGravity_m_s2);
  for (gk_fw_compact_unit &u : c->unit) {
    ::new (static_cast<void *>(u.filter)) Filter(params);
    u.q_enu_from_imu_q14[0] = GK_PROTO_Q14_ONE;
  }
}

void gk_fw_compact_reset(gk_fw_compact *c) {
  for (gk_fw_compact_unit &u : c->unit) clear_outputs(u);
  c->sweeps_in_frame = 0;
}

gk_fw_compact_calib gk_fw_compact_apply_record(gk_fw_compact *c, std::uint8_t unit,
                                               const gk_calib_blob_unit *record) {
  if (unit >= GK_FW_UNIT_COUNT) return GK_FW_COMPACT_CALIB_NONE;
  gk_fw_compact_unit &u = c->unit[unit];
  clear_outputs(u);
  if (record == nullptr) {
    u.calib = GK_FW_COMPACT_CALIB_NONE;
    return GK_FW_COMPACT_CALIB_NONE;
  }
  if (record->gyro_range != c->gyro_fs_sel || record->accel_range != c->accel_fs_sel) {
    u.calib = GK_FW_COMPACT_CALIB_RANGE_MISMATCH;
    return GK_FW_COMPACT_CALIB_RANGE_MISMATCH;
  }
  // S of sensor_model.hpp: the datasheet scales of the record's ranges (equal to the configured
  // ones), and for the mag the ASA the record was fitted with, on the AK8963's axes, then its
  // axis map into the IMU axes (x_imu = y_mag, y_imu = x_mag, z_imu = -z_mag).
  const double gyro_s = gyro_range_dps(record->gyro_range) / kFullScale * kPi / 180.0;
  const double accel_s = accel_range_g(record->accel_range) / kFullScale * kStandardGravity_m_s2;
  Mat3d mag_s = Mat3d::Zero();
  const auto adj = [](std::uint8_t asa) { return gk_su_ak8963_asa_adjustment(asa); };
  mag_s(0, 1) = kMagUtPerLsb * adj(record->mag_asa[1]);
  mag_s(1, 0) = kMagUtPerLsb * adj(record->mag_asa[0]);
  mag_s(2, 2) = -kMagUtPerLsb * adj(record->mag_asa[2]);
  fold(record->accel, Mat3d::Identity() * accel_s, u.accel);
  fold(record->gyro, Mat3d::Identity() * gyro_s, u.gyro);
  fold(record->mag, mag_s, u.mag);
  u.calib = GK_FW_COMPACT_CALIB_APPLIED;
  return GK_FW_COMPACT_CALIB_APPLIED;
}

gk_calib_blob_status gk_fw_compact_set_calibration(gk_fw_compact *c, const std::uint8_t *blob,
                                                   std::size_t length, const char *serial,
                                                   std::uint8_t side) {
  gk_calib_blob_info info;
  gk_calib_blob_status st = GK_CALIB_BLOB_OK;
  c->blob_problem = gk_calib_blob_problem{GK_CALIB_BLOB_OK, 0, -1, GK_CALIB_BLOB_SENSOR_NONE};
  if (length > 0) st = gk_calib_blob_check(blob, length, &info, &c->blob_problem);
  if (length > 0 && st == GK_CALIB_BLOB_OK) {
    // Another glove's corrections would be applied to the wrong units.
    st = gk_calib_blob_check_device(&info, serial, side);
    c->blob_problem.status = st;
  }
  for (std::uint8_t i = 0; i < GK_FW_UNIT_COUNT; ++i) {
    gk_calib_blob_unit record;
    const bool have = length > 0 && st == GK_CALIB_BLOB_OK &&
                      gk_calib_blob_read_unit(blob, &info, i, &record) == 1;
    gk_fw_compact_apply_record(c, i, have ? &record : nullptr);
    if (length > 0 && st != GK_CALIB_BLOB_OK) c->unit[i].calib = GK_FW_COMPACT_CALIB_BLOB_REFUSED;
  }
  c->sweeps_in_frame = 0;
  return st;
}

void gk_fw_compact_update_unit(gk_fw_compact *c, std::uint8_t unit, const gk_proto_raw_unit *raw,
                               const std::uint8_t asa[3], float dt_s) {
  if (unit >= GK_FW_UNIT_COUNT) return;
  gk_fw_compact_unit &u = c->unit[unit];
  Filter &f = filter_of(u);
  u.status_or = static_cast<std::uint8_t>(u.status_or | raw->status);
  if (raw->status & GK_PROTO_UNIT_MISSING) {
    // All values are 0; when the unit answers again it may point anywhere.
    f.reset();
    u.valid = 0;
    return;
  }
  using Vec3 = gk::fusion::Vec3<float>;
  const bool calibrated = u.calib == GK_FW_COMPACT_CALIB_APPLIED;
  const float gs = c->gyro_rad_s_per_lsb;
  const float as = c->accel_m_s2_per_lsb;
  const Vec3 gyro = calibrated
                        ? apply(u.gyro, raw->gyro_lsb)
                        : Vec3(gs * raw->gyro_lsb[0], gs * raw->gyro_lsb[1], gs * raw->gyro_lsb[2]);
  const Vec3 accel =
      calibrated ? apply(u.accel, raw->accel_lsb)
                 : Vec3(as * raw->accel_lsb[0], as * raw->accel_lsb[1], as * raw->accel_lsb[2]);
  gk::fusion::QekfOutput<float> out;
  const std::uint8_t no_new_field =
      GK_PROTO_UNIT_MAG_NOT_READY | GK_PROTO_UNIT_MAG_OVERFLOW | GK_PROTO_UNIT_MAG_MISSING;
  if ((raw->status & no_new_field) == 0 && calibrated) {
    // Eq. (6)'s correction with the hard/soft iron of the fit, axis map and ASA folded in.
    u.mag_fresh = 1;
    out = f.update(gyro, accel, apply(u.mag, raw->mag_lsb), dt_s);
  } else if ((raw->status & no_new_field) == 0) {
    // ASA on the AK8963's own axes, then its axis map into the accelerometer's axes
    // (x_imu = y_mag, y_imu = x_mag, z_imu = -z_mag; docs/protocol.md "RAW_SAMPLES").
    const float kx = static_cast<float>(kMagUtPerLsb) * asa_factor(asa[0]);
    const float ky = static_cast<float>(kMagUtPerLsb) * asa_factor(asa[1]);
    const float kz = static_cast<float>(kMagUtPerLsb) * asa_factor(asa[2]);
    const Vec3 mag(ky * raw->mag_lsb[1], kx * raw->mag_lsb[0], -kz * raw->mag_lsb[2]);
    u.mag_fresh = 1;
    out = f.update(gyro, accel, mag, dt_s);
  } else {
    // A repeated (or invalid) field is no new information: a 6D step, as the SDK's engine does.
    out = f.update(gyro, accel, dt_s);
  }
  u.valid = out.valid ? 1u : 0u;
  u.q_enu_from_imu_q14[0] = gk_fw_compact_q14(out.q_enu_from_imu.w());
  u.q_enu_from_imu_q14[1] = gk_fw_compact_q14(out.q_enu_from_imu.x());
  u.q_enu_from_imu_q14[2] = gk_fw_compact_q14(out.q_enu_from_imu.y());
  u.q_enu_from_imu_q14[3] = gk_fw_compact_q14(out.q_enu_from_imu.z());
}

void gk_fw_compact_update(gk_fw_compact *c, const gk_fw_units *units,
                          const gk_proto_raw_samples *sweep, float dt_s) {
  for (std::uint8_t i = 0; i < sweep->unit_count && i < GK_FW_UNIT_COUNT; ++i) {
    gk_fw_compact_update_unit(c, i, &sweep->units[i], units->unit[i].asa, dt_s);
  }
  if (c->sweeps_in_frame < 0xFFu) ++c->sweeps_in_frame;
}

void gk_fw_compact_frame(gk_fw_compact *c, gk_proto_compact_samples *out) {
  out->unit_count = GK_FW_UNIT_COUNT;
  for (std::uint8_t i = 0; i < GK_FW_UNIT_COUNT; ++i) {
    gk_fw_compact_unit &u = c->unit[i];
    std::uint8_t status = u.status_or;
    // MAG_NOT_READY means no new field since the last frame: cleared when any sweep had one.
    if (u.mag_fresh) status = static_cast<std::uint8_t>(status & ~GK_PROTO_UNIT_MAG_NOT_READY);
    if (!u.valid) status = static_cast<std::uint8_t>(status | GK_PROTO_UNIT_ORIENTATION_INVALID);
    if (u.calib != GK_FW_COMPACT_CALIB_APPLIED) {
      status = static_cast<std::uint8_t>(status | GK_PROTO_UNIT_UNCALIBRATED);
    }
    std::memcpy(out->units[i].q_nav_from_imu_q14, u.q_enu_from_imu_q14,
                sizeof u.q_enu_from_imu_q14);
    out->units[i].status = status;
    u.status_or = 0;
    u.mag_fresh = 0;
  }
  c->sweeps_in_frame = 0;
}

int gk_fw_compact_quaternion(const gk_fw_compact *c, std::uint8_t unit, float q_enu_from_imu[4]) {
  if (unit >= GK_FW_UNIT_COUNT) return 0;
  const gk::fusion::Quat<float> q = filter_of(c->unit[unit]).q_enu_from_imu();
  q_enu_from_imu[0] = q.w();
  q_enu_from_imu[1] = q.x();
  q_enu_from_imu[2] = q.y();
  q_enu_from_imu[3] = q.z();
  return c->unit[unit].valid;
}

}  // extern "C"
