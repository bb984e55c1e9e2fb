// SPDX-License-Identifier: Apache-2.0
// The QEKF of many units as one batch (docs/fusion.md, "The batch"): the same filter as
// Qekf<float> (fusion/qekf.hpp) for N units whose states are kept as structure of arrays and
// updated kLaneWidth units at a time in SIMD lanes (fusion/lane_math.hpp), the filter's branches
// as lane masks. The hot path (prediction, rest update, accelerometer update, magnetometer update
// with its disturbance state machine and the hard-iron fit's sums) is written lane-wise; the rare
// steps (initialisation, heading initialisation, the hard-iron fit's block end, the recovery from
// a non-finite state, bridge_gap, restart_gyro_bias) run Qekf<float>'s own code on the unit's
// gathered state. A unit of the batch and a Qekf<float> fed the same samples agree to float
// rounding (the batch's sin/cos/asin/atan2 are short polynomials, fusion/lane_math.hpp), checked
// on BROAD and the simulator by tests/fusion/qekf_batch_test.cpp.
//
// Frames and units as in Qekf: navigation frame East-North-Up, q_enu_from_imu, SI units.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "fusion/lane_math.hpp"
#include "fusion/qekf.hpp"

namespace gk::fusion {

/// One unit's sample of a batch update.
struct QekfBatchSample {
  Vec3<float> gyro_rad_s = Vec3<float>::Zero();  ///< angular rate, IMU frame [rad/s]
  Vec3<float> accel_m_s2 = Vec3<float>::Zero();  ///< specific force, IMU frame [m/s^2]
  Vec3<float> mag_uT = Vec3<float>::Zero();      ///< magnetic field, IMU frame [uT]
  /// false: no magnetometer sample this time (Qekf's 6D update for this unit); ignored (always
  /// 6D) when the batch's params().use_magnetometer is false.
  bool has_mag = false;
  /// true: no sample for this unit this time (a unit missing from the frame): its state stays
  /// as it is and its output entry is not written, as if its Qekf were not called.
  bool skip = false;
};

/// The filters of @p unit_count units, all with one QekfParams. Not thread-safe; no allocation
/// after construction.
class QekfBatch {
 public:
  /// @p unit_count units (at least 1; GK_UNITS_PER_SIDE for one glove), each in Qekf's initial
  /// state. Throws std::invalid_argument for 0 units.
  explicit QekfBatch(std::size_t unit_count, const QekfParams &params = QekfParams());

  /// One sample per unit over @p dt_s [s] (one step for all units, as one glove frame gives):
  /// @p samples and @p out hold size() entries each; out[u] is what Qekf<float>::update would
  /// return for unit u (the 9D form where samples[u].has_mag, else the 6D form; not written
  /// where samples[u].skip).
  void update(const QekfBatchSample *samples, float dt_s, QekfOutput<float> *out);

  std::size_t size() const { return unit_count_; }
  const QekfParams &params() const { return core_.params(); }

  /// Whether unit @p unit is initialised (QekfState::initialized; cheaper than state()).
  /// Throws std::out_of_range.
  bool initialized(std::size_t unit) const;
  /// Unit @p unit's state (as Qekf<float>::state() would hold it). Throws std::out_of_range.
  QekfState<float> state(std::size_t unit) const;
  /// Sets unit @p unit's state (Qekf::set_state). Throws std::out_of_range.
  void set_state(std::size_t unit, const QekfState<float> &state);
  /// Qekf::reset for unit @p unit; reset() for all units. Throws std::out_of_range.
  void reset(std::size_t unit);
  void reset();
  /// Qekf::bridge_gap for unit @p unit [rad]. Throws std::out_of_range.
  void bridge_gap(std::size_t unit, float sigma_rad);
  /// Qekf::restart_gyro_bias for unit @p unit. Throws std::out_of_range.
  void restart_gyro_bias(std::size_t unit);

  /// The state of kLaneWidth units, one lane each: QekfState's fields as lanes (P packed as in
  /// SymMat6). Masks are the bools; vib_history and last_status are held in float and int lanes.
  struct Block {
    lanes::F qw, qx, qy, qz;
    lanes::F bias[3];
    lanes::F P[SymMat6<float>::kEntries];
    lanes::F accel_lp[3];
    lanes::M initialized, heading_initialized;
    lanes::F vib_prev1[3], vib_prev2[3], vib_energy, vib_history;
    lanes::F rest_gyro_lp[3], rest_accel_lp[3], rest_time;
    lanes::M mag_ref_valid;
    lanes::F ref_norm, ref_dip, cand_norm, cand_dip, cand_time;
    lanes::F disturbed_time, undisturbed_time, gated_time;
    lanes::F mag_offset[3];
    lanes::F fit_R[9], fit_enu[3], fit_imu[3], fit_center[3];
    lanes::F fit_sq, fit_count, fit_disturbed, fit_time;
    lanes::M last_status;
  };

 private:
  void step_block(std::size_t block, const QekfBatchSample *samples, float dt_s,
                  QekfOutput<float> *out);
  void predict(Block &b, lanes::M active, lanes::M gyro_ok, lanes::M gyro_sat, const lanes::F g[3],
               lanes::F dt);
  void update_rest(Block &b, lanes::M mask, const lanes::F g[3], const lanes::F a[3], lanes::F dt,
                   lanes::M &status);
  void update_accel(Block &b, lanes::M mask, const lanes::F g[3], const lanes::F a[3], lanes::F dt,
                    lanes::M &status);
  void update_mag(std::size_t block, lanes::M mask, const lanes::F g[3], const lanes::F m[3],
                  lanes::F dt, lanes::M &status);
  void apply_correction(Block &b, lanes::M mask, const lanes::F dx[6]);
  void emit(std::size_t block, lanes::M status, lanes::M live, QekfOutput<float> *out);

  // The rare paths: unit (block, lane) into core_'s state and back.
  QekfState<float> &load_core(std::size_t block, int lane);
  void store_core(std::size_t block, int lane);
  std::size_t check_unit(std::size_t unit) const;

  std::size_t unit_count_;
  Qekf<float> core_;  // the one fusion core: its params, coefficients and rare-path code
  std::vector<Block> blocks_;
  // Per unit: the fields the hot path never reads (the hard-iron offset's summed information).
  std::vector<QekfState<float>> cold_;
};

}  // namespace gk::fusion
