// SPDX-License-Identifier: Apache-2.0
// The batched QEKF (fusion/qekf_batch.hpp, docs/fusion.md "The batch"). Each lane-wise step is
// Qekf<float>'s step of the same name (fusion/qekf.cpp, where the equations are explained and
// cited) written on lanes: every branch of the single filter becomes a mask, each state write
// an assign() under it, so that a lane holds exactly what that unit's Qekf would. Steps no lane
// needs are skipped (mask.any()).
#include "fusion/qekf_batch.hpp"

#include <stdexcept>

namespace gk::fusion {

using lanes::F;
using lanes::M;

namespace {

constexpr int kW = lanes::kLaneWidth;

constexpr int idx(int r, int c) { return SymMat6<float>::index(r, c); }

GK_LANES_INLINE F sq(F v) { return v * v; }

GK_LANES_INLINE M with(M status, M mask, std::uint32_t bit) {
  return status | (mask & lanes::splat(bit));
}

GK_LANES_INLINE M status_has(M status, std::uint32_t bit) {
  return lanes::nonzero(status & lanes::splat(bit));
}

// Eigen's Quaternion::toRotationMatrix, term by term.
GK_LANES_INLINE void rotation(F w, F x, F y, F z, F R[3][3]) {
  const F tx = F(2.0f) * x, ty = F(2.0f) * y, tz = F(2.0f) * z;
  const F twx = tx * w, twy = ty * w, twz = tz * w;
  const F txx = tx * x, txy = ty * x, txz = tz * x;
  const F tyy = ty * y, tyz = tz * y, tzz = tz * z;
  R[0][0] = F(1.0f) - (tyy + tzz);
  R[0][1] = txy - twz;
  R[0][2] = txz + twy;
  R[1][0] = txy + twz;
  R[1][1] = F(1.0f) - (txx + tzz);
  R[1][2] = tyz - twx;
  R[2][0] = txz - twy;
  R[2][1] = tyz + twx;
  R[2][2] = F(1.0f) - (txx + tyy);
}

// Hamilton product a * b.
GK_LANES_INLINE void quat_mul(const F a[4], const F b[4], F out[4]) {
  out[0] = a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3];
  out[1] = a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2];
  out[2] = a[0] * b[2] + a[2] * b[0] + a[3] * b[1] - a[1] * b[3];
  out[3] = a[0] * b[3] + a[3] * b[0] + a[1] * b[2] - a[2] * b[1];
}

// q * v (Eigen's _transformVector): uv = 2 q_vec x v, v + w uv + q_vec x uv.
GK_LANES_INLINE void rotate(const F q[4], const F v[3], F out[3]) {
  F uv[3] = {q[2] * v[2] - q[3] * v[1], q[3] * v[0] - q[1] * v[2], q[1] * v[1] - q[2] * v[0]};
  for (F &c : uv) c = c + c;
  out[0] = v[0] + q[0] * uv[0] + (q[2] * uv[2] - q[3] * uv[1]);
  out[1] = v[1] + q[0] * uv[1] + (q[3] * uv[0] - q[1] * uv[2]);
  out[2] = v[2] + q[0] * uv[2] + (q[1] * uv[1] - q[2] * uv[0]);
}

GK_LANES_INLINE F dot3(const F a[3], const F b[3]) {
  return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

// quat_exp (fusion/quat_math.hpp) on lanes: with h = angle / 2, sin(h) / angle = sinc(h) / 2
// and cos(h) from the half-angle polynomials (no sqrt, no division, no small-angle branch).
// Lanes of @p want whose h exceeds the polynomials' range (a rotation above 90 deg) take
// quat_exp itself.
GK_LANES_INLINE void quat_exp_lanes(const F theta[3], M want, F out[4]) {
  const F z = F(0.25f) * dot3(theta, theta);
  const F k = F(0.5f) * lanes::sinc_of_sq(z);
  out[0] = lanes::cos_of_sq(z);
  out[1] = k * theta[0];
  out[2] = k * theta[1];
  out[3] = k * theta[2];
  const M wide = want & (z > F(lanes::kHalfAnglePolyMax * lanes::kHalfAnglePolyMax));
  if (!wide.any()) return;
  for (int i = 0; i < kW; ++i) {
    if (!wide.lane(i)) continue;
    const Quat<float> q =
        quat_exp(Vec3<float>(theta[0].lane(i), theta[1].lane(i), theta[2].lane(i)));
    out[0].set_lane(i, q.w());
    out[1].set_lane(i, q.x());
    out[2].set_lane(i, q.y());
    out[3].set_lane(i, q.z());
  }
}

// Every field of QekfState once, with its lanes: fn(lanes, field) gathers or scatters.
template <typename BlockT, typename StateT, typename Fn>
void visit_fields(BlockT &b, StateT &s, Fn &&fn) {
  fn(b.qw, s.q_enu_from_imu.w());
  fn(b.qx, s.q_enu_from_imu.x());
  fn(b.qy, s.q_enu_from_imu.y());
  fn(b.qz, s.q_enu_from_imu.z());
  for (int i = 0; i < 3; ++i) {
    fn(b.bias[i], s.gyro_bias_rad_s(i));
    fn(b.accel_lp[i], s.accel_lp_enu_m_s2(i));
    fn(b.vib_prev1[i], s.vib_accel_prev1_m_s2(i));
    fn(b.vib_prev2[i], s.vib_accel_prev2_m_s2(i));
    fn(b.rest_gyro_lp[i], s.rest_gyro_lp_rad_s(i));
    fn(b.rest_accel_lp[i], s.rest_accel_lp_m_s2(i));
    fn(b.mag_offset[i], s.mag_offset_uT(i));
    fn(b.fit_enu[i], s.mag_fit_sum_enu_uT(i));
    fn(b.fit_imu[i], s.mag_fit_sum_imu_uT(i));
    fn(b.fit_center[i], s.mag_fit_center_uT(i));
    for (int j = 0; j < 3; ++j) fn(b.fit_R[3 * i + j], s.mag_fit_sum_R(i, j));
  }
  for (int r = 0; r < 6; ++r) {
    for (int c = r; c < 6; ++c) fn(b.P[idx(r, c)], s.P(r, c));
  }
  fn(b.initialized, s.initialized);
  fn(b.heading_initialized, s.heading_initialized);
  fn(b.vib_energy, s.vib_energy_m2_s4);
  fn(b.vib_history, s.vib_history);
  fn(b.rest_time, s.rest_time_s);
  fn(b.mag_ref_valid, s.mag_ref_valid);
  fn(b.ref_norm, s.mag_ref_norm_uT);
  fn(b.ref_dip, s.mag_ref_dip_rad);
  fn(b.cand_norm, s.mag_candidate_norm_uT);
  fn(b.cand_dip, s.mag_candidate_dip_rad);
  fn(b.cand_time, s.mag_candidate_time_s);
  fn(b.disturbed_time, s.mag_disturbed_time_s);
  fn(b.undisturbed_time, s.mag_undisturbed_time_s);
  fn(b.gated_time, s.mag_gated_time_s);
  fn(b.fit_sq, s.mag_fit_sum_sq_uT2);
  fn(b.fit_count, s.mag_fit_count);
  fn(b.fit_disturbed, s.mag_fit_disturbed_count);
  fn(b.fit_time, s.mag_fit_time_s);
  fn(b.last_status, s.last_status);
}

struct Gather {
  int lane;
  void operator()(const F &l, float &x) const { x = l.lane(lane); }
  void operator()(const F &l, int &x) const { x = static_cast<int>(l.lane(lane)); }
  void operator()(const M &l, bool &x) const { x = l.lane(lane); }
  void operator()(const M &l, std::uint32_t &x) const { x = static_cast<std::uint32_t>(l.v[lane]); }
};

struct Scatter {
  int lane;
  void operator()(F &l, const float &x) const { l.set_lane(lane, x); }
  void operator()(F &l, const int &x) const { l.set_lane(lane, static_cast<float>(x)); }
  void operator()(M &l, const bool &x) const { l.set_lane(lane, x); }
  void operator()(M &l, const std::uint32_t &x) const { l.v[lane] = static_cast<std::int32_t>(x); }
};

}  // namespace

QekfBatch::QekfBatch(std::size_t unit_count, const QekfParams &params)
    : unit_count_(unit_count), core_(params) {
  if (unit_count == 0) throw std::invalid_argument("QekfBatch: unit_count must be at least 1");
  blocks_.resize((unit_count + kW - 1) / kW);
  cold_.resize(unit_count);
  reset();
}

std::size_t QekfBatch::check_unit(std::size_t unit) const {
  if (unit >= unit_count_) throw std::out_of_range("QekfBatch: unit index out of range");
  return unit;
}

bool QekfBatch::initialized(std::size_t unit) const {
  return blocks_[check_unit(unit) / kW].initialized.lane(static_cast<int>(unit % kW));
}

QekfState<float> QekfBatch::state(std::size_t unit) const {
  check_unit(unit);
  QekfState<float> s = cold_[unit];
  visit_fields(blocks_[unit / kW], s, Gather{static_cast<int>(unit % kW)});
  return s;
}

void QekfBatch::set_state(std::size_t unit, const QekfState<float> &state) {
  check_unit(unit);
  cold_[unit] = state;
  visit_fields(blocks_[unit / kW], state, Scatter{static_cast<int>(unit % kW)});
}

void QekfBatch::reset(std::size_t unit) { set_state(unit, QekfState<float>()); }

void QekfBatch::reset() {
  // Padding lanes past unit_count_ get the initial state too (they never initialise: their
  // samples are zero).
  const QekfState<float> initial;
  for (Block &b : blocks_) {
    for (int i = 0; i < kW; ++i) visit_fields(b, initial, Scatter{i});
  }
  for (QekfState<float> &c : cold_) c = initial;
}

void QekfBatch::bridge_gap(std::size_t unit, float sigma_rad) {
  check_unit(unit);
  load_core(unit / kW, static_cast<int>(unit % kW));
  core_.bridge_gap(sigma_rad);
  store_core(unit / kW, static_cast<int>(unit % kW));
}

void QekfBatch::restart_gyro_bias(std::size_t unit) {
  check_unit(unit);
  load_core(unit / kW, static_cast<int>(unit % kW));
  core_.restart_gyro_bias();
  store_core(unit / kW, static_cast<int>(unit % kW));
}

QekfState<float> &QekfBatch::load_core(std::size_t block, int lane) {
  QekfState<float> &s = core_.state_;
  s = cold_[block * kW + static_cast<std::size_t>(lane)];
  visit_fields(blocks_[block], s, Gather{lane});
  return s;
}

void QekfBatch::store_core(std::size_t block, int lane) {
  const QekfState<float> &s = core_.state_;
  cold_[block * kW + static_cast<std::size_t>(lane)] = s;
  visit_fields(blocks_[block], s, Scatter{lane});
}

void QekfBatch::update(const QekfBatchSample *samples, float dt_s, QekfOutput<float> *out) {
  for (std::size_t b = 0; b < blocks_.size(); ++b) step_block(b, samples, dt_s, out);
}

void QekfBatch::step_block(std::size_t block, const QekfBatchSample *samples, float dt_s,
                           QekfOutput<float> *out) {
  const QekfCoefficients<float> &c = core_.coefficients();
  const bool use_mag = core_.params().use_magnetometer;
  Block &B = blocks_[block];
  const std::size_t first = block * kW;
  M status = M::all(false);
  // The lanes of units with a sample (not padding, not skipped).
  M live = M::all(false);
  for (int i = 0; i < kW; ++i) {
    const std::size_t u = first + static_cast<std::size_t>(i);
    live.set_lane(i, u < unit_count_ && !samples[u].skip);
  }
  if (!live.any()) return;
  if (!(std::isfinite(dt_s) && dt_s > 0.0f && dt_s <= c.max_dt_s)) {
    emit(block, lanes::splat(kStatusDtInvalid), live, out);
    return;
  }
  const F dt(dt_s);

  // The samples into lanes; the other lanes get zeros (an invalid accelerometer: they do not
  // initialise) and are left out of every mask below.
  // Transposed through plain arrays, then loaded whole (lane inserts would each go through
  // the stack).
  float in_g[3][kW] = {}, in_a[3][kW] = {}, in_m[3][kW] = {};
  std::int32_t in_has_mag[kW] = {};
  for (int i = 0; i < kW; ++i) {
    if (!live.lane(i)) continue;
    const QekfBatchSample &s = samples[first + static_cast<std::size_t>(i)];
    for (int k = 0; k < 3; ++k) {
      in_g[k][i] = s.gyro_rad_s(k);
      in_a[k][i] = s.accel_m_s2(k);
      in_m[k][i] = s.mag_uT(k);
    }
    in_has_mag[i] = use_mag && s.has_mag ? -1 : 0;
  }
  F g[3], a[3], m[3];
  for (int k = 0; k < 3; ++k) {
    g[k] = F::load(in_g[k]);
    a[k] = F::load(in_a[k]);
    m[k] = F::load(in_m[k]);
  }
  const M has_mag = M::load(in_has_mag);

  // Input checks (Qekf::step).
  const M gyro_ok = lanes::isfinite(g[0]) & lanes::isfinite(g[1]) & lanes::isfinite(g[2]);
  status = with(status, ~gyro_ok, kStatusGyroInvalid);
  M gyro_sat = M::all(false);
  if (c.gyro_saturation_rad_s > 0.0f) {
    const F gmax = lanes::max(lanes::max(lanes::abs(g[0]), lanes::abs(g[1])), lanes::abs(g[2]));
    gyro_sat = gyro_ok & (gmax >= F(c.gyro_saturation_rad_s));
  }
  status = with(status, gyro_sat, kStatusGyroSaturated);
  M accel_ok = lanes::isfinite(a[0]) & lanes::isfinite(a[1]) & lanes::isfinite(a[2]) &
               (lanes::sqrt(dot3(a, a)) > F(1e-3f * c.gravity_m_s2));
  status = with(status, ~accel_ok, kStatusAccelInvalid);
  if (c.accel_saturation_m_s2 > 0.0f) {
    const F amax = lanes::max(lanes::max(lanes::abs(a[0]), lanes::abs(a[1])), lanes::abs(a[2]));
    const M sat = accel_ok & (amax >= F(c.accel_saturation_m_s2));
    status = with(status, sat, kStatusAccelSaturated);
    accel_ok = accel_ok & ~sat;
  }
  M mag_ok = M::all(false);
  if (has_mag.any()) {
    mag_ok = has_mag & lanes::isfinite(m[0]) & lanes::isfinite(m[1]) & lanes::isfinite(m[2]) &
             (lanes::sqrt(dot3(m, m)) > F(1e-3f));
    status = with(status, has_mag & ~mag_ok, kStatusMagInvalid);
    if (c.mag_saturation_uT > 0.0f) {
      const F mmax = lanes::max(lanes::max(lanes::abs(m[0]), lanes::abs(m[1])), lanes::abs(m[2]));
      const M sat = mag_ok & (mmax >= F(c.mag_saturation_uT));
      status = with(status, sat, kStatusMagSaturated);
      mag_ok = mag_ok & ~sat;
    }
  }

  // Rare: the units not yet initialised initialise (Qekf::initialize) and are done for this
  // sample; the initialised ones without a heading take it from their first field sample.
  const M active = B.initialized & live;
  const M init_now = ~B.initialized & live & accel_ok;
  const M heading_now = active & mag_ok & ~B.heading_initialized;
  if ((init_now | heading_now).any()) {
    for (int i = 0; i < kW; ++i) {
      if (!init_now.lane(i) && !heading_now.lane(i)) continue;
      load_core(block, i);
      const Vec3<float> acc(a[0].lane(i), a[1].lane(i), a[2].lane(i));
      const Vec3<float> mag(m[0].lane(i), m[1].lane(i), m[2].lane(i));
      if (init_now.lane(i)) {
        core_.initialize(acc, mag_ok.lane(i) ? &mag : nullptr);
      } else {
        core_.initialize_heading(mag);
      }
      store_core(block, i);
    }
  }
  if (!active.any()) {
    emit(block, status, live, out);
    return;
  }

  predict(B, active, gyro_ok, gyro_sat, g, dt);
  const M rest_mask =
      core_.params().estimate_gyro_bias ? active & gyro_ok & accel_ok : M::all(false);
  lanes::assign(active & ~rest_mask, B.rest_time, F(0.0f));
  if (rest_mask.any()) update_rest(B, rest_mask, g, a, dt, status);
  const M accel_mask = active & accel_ok;
  if (accel_mask.any()) {
    F g_accel[3];
    for (int k = 0; k < 3; ++k) g_accel[k] = lanes::select(gyro_ok, g[k], F(0.0f));
    update_accel(B, accel_mask, g_accel, a, dt, status);
  }
  const M mag_mask = active & mag_ok;
  if (mag_mask.any()) {
    F g_mag[3];
    for (int k = 0; k < 3; ++k) g_mag[k] = lanes::select(gyro_ok, g[k], B.bias[k]);
    update_mag(block, mag_mask, g_mag, m, dt, status);
  }

  // Normalise, floor the variances, and check that the state stayed finite (Qekf::step).
  const F qn = lanes::sqrt(B.qw * B.qw + B.qx * B.qx + B.qy * B.qy + B.qz * B.qz);
  lanes::assign(active, B.qw, B.qw / qn);
  lanes::assign(active, B.qx, B.qx / qn);
  lanes::assign(active, B.qy, B.qy / qn);
  lanes::assign(active, B.qz, B.qz / qn);
  M finite =
      lanes::isfinite(B.qw) & lanes::isfinite(B.qx) & lanes::isfinite(B.qy) & lanes::isfinite(B.qz);
  GK_UNROLL_FULLY
  for (int i = 0; i < 6; ++i) {
    lanes::assign(active, B.P[idx(i, i)], lanes::max(B.P[idx(i, i)], F(1e-14f)));
  }
  for (const F &p : B.P) finite &= lanes::isfinite(p);
  for (int k = 0; k < 3; ++k) {
    finite &= lanes::isfinite(B.bias[k]) & lanes::isfinite(B.accel_lp[k]);
  }
  const M recovered = active & ~finite;
  if (recovered.any()) {
    // Rare: our own numerical failure; the unit starts over (Qekf::reset).
    for (int i = 0; i < kW; ++i) {
      if (recovered.lane(i)) reset(first + static_cast<std::size_t>(i));
    }
    status = with(status, recovered, kStatusRecovered);
  }
  emit(block, status, live, out);
}

void QekfBatch::predict(Block &B, M active, M gyro_ok, M gyro_sat, const F g[3], F dt) {
  const QekfCoefficients<float> &c = core_.coefficients();
  F R[3][3];
  rotation(B.qw, B.qx, B.qy, B.qz, R);
  {
    // Eq. (18): q_{k+1} = q_k * exp((omega_m - b) dt).
    const F theta[3] = {(g[0] - B.bias[0]) * dt, (g[1] - B.bias[1]) * dt, (g[2] - B.bias[2]) * dt};
    const M turn = active & gyro_ok;
    F dq[4], q[4];
    quat_exp_lanes(theta, turn, dq);
    const F q0[4] = {B.qw, B.qx, B.qy, B.qz};
    quat_mul(q0, dq, q);
    lanes::assign(turn, B.qw, q[0]);
    lanes::assign(turn, B.qx, q[1]);
    lanes::assign(turn, B.qy, q[2]);
    lanes::assign(turn, B.qz, q[3]);
  }
  // Eq. (19) in blocks, as Qekf::predict: B' = B - dt R C, A' = A - dt (B R^T + R B'^T) + Q.
  F Bm[3][3], C[3][3], Bn[3][3];
  GK_UNROLL_FULLY
  for (int i = 0; i < 3; ++i) {
    GK_UNROLL_FULLY
    for (int j = 0; j < 3; ++j) {
      Bm[i][j] = B.P[idx(i, 3 + j)];
      C[i][j] = B.P[idx(3 + i, 3 + j)];
    }
  }
  GK_UNROLL_FULLY
  for (int i = 0; i < 3; ++i) {
    GK_UNROLL_FULLY
    for (int j = 0; j < 3; ++j) {
      const F rc = R[i][0] * C[0][j] + R[i][1] * C[1][j] + R[i][2] * C[2][j];
      Bn[i][j] = Bm[i][j] - rc * dt;
    }
  }
  F attitude_var = F(c.gyro_var_density) * dt;
  const F unknown = sq(F(c.gyro_unknown_rate_rad_s) * dt);
  const F saturated = sq(F(c.gyro_saturation_rad_s) * dt);
  attitude_var =
      attitude_var + lanes::select(~gyro_ok, unknown, lanes::select(gyro_sat, saturated, F(0.0f)));
  GK_UNROLL_FULLY
  for (int i = 0; i < 3; ++i) {
    GK_UNROLL_FULLY
    for (int j = i; j < 3; ++j) {
      const F d = (Bm[i][0] * R[j][0] + Bm[i][1] * R[j][1] + Bm[i][2] * R[j][2] +
                   (R[i][0] * Bn[j][0] + R[i][1] * Bn[j][1] + R[i][2] * Bn[j][2])) *
                  dt;
      F p = B.P[idx(i, j)] - d;
      if (i == j) p = p + attitude_var;
      lanes::assign(active, B.P[idx(i, j)], p);
    }
    GK_UNROLL_FULLY
    for (int j = 0; j < 3; ++j) lanes::assign(active, B.P[idx(i, 3 + j)], Bn[i][j]);
  }
  const M disturbed =
      active & B.heading_initialized & status_has(B.last_status, kStatusMagDisturbed);
  lanes::assign(disturbed, B.P[idx(2, 2)], B.P[idx(2, 2)] + F(c.mag_disturbed_var_rate) * dt);
  if (core_.params().estimate_gyro_bias) {
    const F walk = F(c.bias_var_rate) * dt;
    GK_UNROLL_FULLY
    for (int i = 3; i < 6; ++i) lanes::assign(active, B.P[idx(i, i)], B.P[idx(i, i)] + walk);
  }
}

void QekfBatch::update_rest(Block &B, M mask, const F g[3], const F a[3], F dt, M &status) {
  const QekfCoefficients<float> &c = core_.coefficients();
  const F alpha = dt / (F(c.rest_filter_tau_s) + dt);
  F dg[3], dgb[3], da[3];
  F gmax = F(0.0f);
  for (int k = 0; k < 3; ++k) {
    lanes::assign(mask, B.rest_gyro_lp[k], B.rest_gyro_lp[k] + alpha * (g[k] - B.rest_gyro_lp[k]));
    lanes::assign(mask, B.rest_accel_lp[k],
                  B.rest_accel_lp[k] + alpha * (a[k] - B.rest_accel_lp[k]));
    dg[k] = g[k] - B.rest_gyro_lp[k];
    dgb[k] = B.rest_gyro_lp[k] - B.bias[k];
    da[k] = a[k] - B.rest_accel_lp[k];
    gmax = lanes::max(gmax, lanes::abs(B.rest_gyro_lp[k]));
  }
  const F th_g2(c.rest_gyro_threshold2);
  const M still = (dot3(dg, dg) < th_g2) & (dot3(dgb, dgb) < th_g2) &
                  (dot3(da, da) < F(c.rest_accel_threshold2)) & (gmax < F(c.gyro_bias_clip_rad_s));
  lanes::assign(mask, B.rest_time, lanes::select(still, B.rest_time + dt, F(0.0f)));
  const M at_rest = mask & (B.rest_time >= F(c.rest_min_time_s));
  if (!at_rest.any()) return;
  status = with(status, at_rest, kStatusAtRest);

  // z = lowpass(gyro) = b + v, H = [0 I] (Qekf::update_rest).
  F PHt[6][3];
  GK_UNROLL_FULLY
  for (int i = 0; i < 6; ++i) {
    GK_UNROLL_FULLY
    for (int k = 0; k < 3; ++k) PHt[i][k] = B.P[idx(i, 3 + k)];
  }
  F S[3][3];
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) S[i][j] = PHt[3 + i][j];
    S[i][i] = S[i][i] + F(c.rest_bias_var);
  }
  // Eigen's 3x3 inverse: cofactors over the determinant.
  auto cof = [&S](int i, int j) {
    const int i1 = (i + 1) % 3, i2 = (i + 2) % 3, j1 = (j + 1) % 3, j2 = (j + 2) % 3;
    return S[i1][j1] * S[i2][j2] - S[i1][j2] * S[i2][j1];
  };
  const F c00 = cof(0, 0), c10 = cof(1, 0), c20 = cof(2, 0);
  const F invdet = F(1.0f) / (c00 * S[0][0] + c10 * S[1][0] + c20 * S[2][0]);
  F Sinv[3][3];
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) Sinv[i][j] = cof(j, i) * invdet;
  }
  F K[6][3];
  GK_UNROLL_FULLY
  for (int i = 0; i < 6; ++i) {
    GK_UNROLL_FULLY
    for (int k = 0; k < 3; ++k) {
      K[i][k] = PHt[i][0] * Sinv[0][k] + PHt[i][1] * Sinv[1][k] + PHt[i][2] * Sinv[2][k];
    }
  }
  F dx[6];
  GK_UNROLL_FULLY
  for (int i = 0; i < 6; ++i) dx[i] = K[i][0] * dgb[0] + K[i][1] * dgb[1] + K[i][2] * dgb[2];
  GK_UNROLL_FULLY
  for (int i = 0; i < 6; ++i) {
    GK_UNROLL_FULLY
    for (int j = i; j < 6; ++j) {
      const F kp = K[i][0] * PHt[j][0] + K[i][1] * PHt[j][1] + K[i][2] * PHt[j][2];
      lanes::assign(at_rest, B.P[idx(i, j)], B.P[idx(i, j)] - kp);
    }
  }
  apply_correction(B, at_rest, dx);
}

void QekfBatch::update_accel(Block &B, M mask, const F g[3], const F a[3], F dt, M &status) {
  const QekfCoefficients<float> &c = core_.coefficients();
  F vibration_factor = F(1.0f);
  if (c.accel_vibration) {
    // The second difference's low-passed energy (Qekf::update_accel).
    F d2[3];
    for (int k = 0; k < 3; ++k) d2[k] = a[k] - F(2.0f) * B.vib_prev1[k] + B.vib_prev2[k];
    const M full = mask & (B.vib_history >= F(2.0f));
    const F alpha = dt / (F(c.accel_vibration_tau_s) + dt);
    lanes::assign(full, B.vib_energy, B.vib_energy + alpha * (dot3(d2, d2) - B.vib_energy));
    lanes::assign(mask & ~full, B.vib_history, B.vib_history + F(1.0f));
    for (int k = 0; k < 3; ++k) {
      lanes::assign(mask, B.vib_prev2[k], B.vib_prev1[k]);
      lanes::assign(mask, B.vib_prev1[k], a[k]);
    }
    vibration_factor = vibration_factor + B.vib_energy * F(c.inv_vibration_tol2);
  }
  const F gravity(c.gravity_m_s2);
  const F norm_dev = lanes::abs(lanes::sqrt(dot3(a, a)) - gravity);
  if (c.accel_reject) {
    const M rejected = mask & (norm_dev > F(c.accel_reject_m_s2));
    status = with(status, rejected, kStatusAccelRejected);
    mask = mask & ~rejected;
    if (!mask.any()) return;
  }
  // Low-pass in ENU.
  const F q[4] = {B.qw, B.qx, B.qy, B.qz};
  F a_enu[3];
  rotate(q, a, a_enu);
  if (c.accel_lowpass) {
    const F alpha = dt / (F(c.accel_lowpass_tau_s) + dt);
    for (int k = 0; k < 3; ++k) {
      lanes::assign(mask, B.accel_lp[k], B.accel_lp[k] + alpha * (a_enu[k] - B.accel_lp[k]));
    }
  } else {
    for (int k = 0; k < 3; ++k) lanes::assign(mask, B.accel_lp[k], a_enu[k]);
  }
  const F n = lanes::sqrt(dot3(B.accel_lp, B.accel_lp));
  mask = mask & (n > F(1e-3f) * gravity);
  if (!mask.any()) return;
  // Eqs. (15)-(17), (20)-(22) with H = [[0, -1, 0], [1, 0, 0]] (Qekf::update_accel).
  const F y0 = B.accel_lp[0] / n;
  const F y1 = B.accel_lp[1] / n;
  const F r = F(c.tilt_var) * (F(1.0f) + sq(norm_dev) * F(c.inv_accel_norm_tol2)) *
              (F(1.0f) + dot3(g, g) * F(c.inv_gyro_rate_tol2)) * vibration_factor;
  F PHt[6][2];
  GK_UNROLL_FULLY
  for (int i = 0; i < 6; ++i) {
    PHt[i][0] = -B.P[idx(i, 1)];
    PHt[i][1] = B.P[idx(i, 0)];
  }
  const F s00 = B.P[idx(1, 1)] + r, s01 = -B.P[idx(1, 0)];
  const F s10 = -B.P[idx(0, 1)], s11 = B.P[idx(0, 0)] + r;
  const F invdet = F(1.0f) / (s00 * s11 - s10 * s01);
  const F i00 = s11 * invdet, i01 = -s01 * invdet, i10 = -s10 * invdet, i11 = s00 * invdet;
  F K[6][2], dx[6];
  GK_UNROLL_FULLY
  for (int i = 0; i < 6; ++i) {
    K[i][0] = PHt[i][0] * i00 + PHt[i][1] * i10;
    K[i][1] = PHt[i][0] * i01 + PHt[i][1] * i11;
    dx[i] = K[i][0] * y0 + K[i][1] * y1;
  }
  GK_UNROLL_FULLY
  for (int i = 0; i < 6; ++i) {
    GK_UNROLL_FULLY
    for (int j = i; j < 6; ++j) {
      lanes::assign(mask, B.P[idx(i, j)],
                    B.P[idx(i, j)] - (K[i][0] * PHt[j][0] + K[i][1] * PHt[j][1]));
    }
  }
  apply_correction(B, mask, dx);
}

void QekfBatch::update_mag(std::size_t block, M mask, const F g[3], const F m[3], F dt, M &status) {
  const QekfCoefficients<float> &c = core_.coefficients();
  Block &B = blocks_[block];
  // The field sample's own (delayed) orientation (Qekf::update_mag).
  F q[4] = {B.qw, B.qx, B.qy, B.qz};
  if (c.mag_delay) {
    const F half_delay(c.mag_half_delay_s);
    const F step[4] = {F(1.0f), (B.bias[0] - g[0]) * half_delay, (B.bias[1] - g[1]) * half_delay,
                       (B.bias[2] - g[2]) * half_delay};
    F qd[4];
    const F q0[4] = {B.qw, B.qx, B.qy, B.qz};
    quat_mul(q0, step, qd);
    const F qn = lanes::sqrt(qd[0] * qd[0] + qd[1] * qd[1] + qd[2] * qd[2] + qd[3] * qd[3]);
    for (int k = 0; k < 4; ++k) q[k] = qd[k] / qn;
  }
  F R[3][3];
  rotation(q[0], q[1], q[2], q[3], R);
  if (c.mag_offset_fit) {
    // The hard-iron fit's sums, lane-wise; its block end through Qekf (rare).
    const M fit = mask & B.mag_ref_valid;
    if (fit.any()) {
      for (int k = 0; k < 3; ++k) {
        lanes::assign(fit & (B.fit_count == F(0.0f)), B.fit_center[k], m[k]);
      }
      const F d[3] = {m[0] - B.fit_center[0], m[1] - B.fit_center[1], m[2] - B.fit_center[2]};
      for (int i = 0; i < 3; ++i) {
        for (int j = 0; j < 3; ++j)
          lanes::assign(fit, B.fit_R[3 * i + j], B.fit_R[3 * i + j] + R[i][j]);
        lanes::assign(fit, B.fit_enu[i], B.fit_enu[i] + dot3(R[i], d));
        lanes::assign(fit, B.fit_imu[i], B.fit_imu[i] + d[i]);
      }
      lanes::assign(fit, B.fit_sq, B.fit_sq + dot3(d, d));
      lanes::assign(fit, B.fit_count, B.fit_count + F(1.0f));
      lanes::assign(fit & status_has(B.last_status, kStatusMagDisturbed), B.fit_disturbed,
                    B.fit_disturbed + F(1.0f));
      lanes::assign(fit, B.fit_time, B.fit_time + dt);
      const M block_end = fit & (B.fit_time >= F(c.mag_offset_window_s));
      if (block_end.any()) {
        for (int i = 0; i < kW; ++i) {
          if (!block_end.lane(i)) continue;
          load_core(block, i);
          std::uint32_t st = 0;
          core_.finish_mag_offset_block(st);
          store_core(block, i);
          if (st != 0) status.v[i] |= static_cast<std::int32_t>(st);
        }
      }
    }
  }
  // Eq. (2) with the tracked hard-iron offset, the field's norm, dip and horizontal part.
  const F mc[3] = {m[0] - B.mag_offset[0], m[1] - B.mag_offset[1], m[2] - B.mag_offset[2]};
  const F e[3] = {dot3(R[0], mc), dot3(R[1], mc), dot3(R[2], mc)};
  const F norm = lanes::sqrt(dot3(e, e));
  const F dip = lanes::asin(lanes::min(lanes::max(-e[2] / norm, F(-1.0f)), F(1.0f)));
  const F h = lanes::sqrt(e[0] * e[0] + e[1] * e[1]);

  // The disturbance state machine against the learned reference.
  const F tol_n(c.mag_norm_tolerance);
  const F tol_d(c.mag_dip_tolerance_rad);
  const F dev_n = lanes::abs(norm - B.ref_norm) / B.ref_norm;
  const F dev_d = lanes::abs(dip - B.ref_dip);
  const M undisturbed = B.mag_ref_valid & (dev_n < tol_n) & (dev_d < tol_d);
  const F alpha = dt / (F(c.mag_reference_tau_s) + dt);
  const M dm = mask & ~undisturbed;
  if (dm.any()) {
    status = with(status, dm, kStatusMagDisturbed);
    lanes::assign(dm, B.disturbed_time, B.disturbed_time + dt);
    lanes::assign(dm, B.undisturbed_time, F(0.0f));
    lanes::assign(dm, B.gated_time, F(0.0f));
    const M near = (lanes::abs(norm - B.cand_norm) < tol_n * B.cand_norm) &
                   (lanes::abs(dip - B.cand_dip) < tol_d);
    const M follow = dm & near;
    const M restart = dm & ~near;
    lanes::assign(follow, B.cand_norm, B.cand_norm + alpha * (norm - B.cand_norm));
    lanes::assign(follow, B.cand_dip, B.cand_dip + alpha * (dip - B.cand_dip));
    lanes::assign(follow, B.cand_time, B.cand_time + dt);
    lanes::assign(restart, B.cand_norm, norm);
    lanes::assign(restart, B.cand_dip, dip);
    lanes::assign(restart, B.cand_time, F(0.0f));
    if (c.mag_new_field) {
      const M adopt = dm & (B.cand_time > F(c.mag_new_field_time_s));
      lanes::assign(adopt, B.ref_norm, B.cand_norm);
      lanes::assign(adopt, B.ref_dip, B.cand_dip);
      B.mag_ref_valid = B.mag_ref_valid | adopt;
    }
  }
  M um = mask & undisturbed;
  if (!um.any()) return;
  lanes::assign(um, B.disturbed_time, F(0.0f));
  lanes::assign(um, B.cand_time, F(0.0f));
  lanes::assign(um, B.cand_norm, norm);
  lanes::assign(um, B.cand_dip, dip);
  lanes::assign(um, B.undisturbed_time, B.undisturbed_time + dt);
  const M settling = um & (B.undisturbed_time < F(c.mag_min_undisturbed_time_s));
  status = with(status, settling, kStatusMagDisturbed);
  um = um & ~settling;
  lanes::assign(um, B.ref_norm, B.ref_norm + alpha * (norm - B.ref_norm));
  lanes::assign(um, B.ref_dip, B.ref_dip + alpha * (dip - B.ref_dip));
  um = um & (h > F(1e-3f) * norm);
  if (!um.any()) return;

  // The heading update, H = [0, tan(dip), 1, 0, 0, 0] (Qekf::update_mag).
  const F pi(3.14159265358979323846f);
  F y = lanes::atan2(e[0], e[1]);
  y = lanes::select(y > pi, y - F(2.0f) * pi, y);
  const F tan_dip = -e[2] / h;
  const F r = F(c.mag_var_uT2) / (h * h) * (F(1.0f) + sq(dev_n / tol_n) + sq(dev_d / tol_d));
  if (c.mag_gate) {
    const F hph = B.P[idx(2, 2)] + tan_dip * (F(2.0f) * B.P[idx(1, 2)] + tan_dip * B.P[idx(1, 1)]);
    const M gated = um & (y * y > F(c.mag_gate_sigmas2) * hph + F(c.mag_gate_min2_rad2));
    lanes::assign(gated, B.gated_time, B.gated_time + dt);
    const M refused = gated & (B.gated_time < F(c.mag_gate_max_time_s));
    status = with(status, refused, kStatusMagDisturbed);
    // Re-acquire a drifted heading: its variance raised to the innovation.
    lanes::assign(gated & ~refused, B.P[idx(2, 2)], lanes::max(B.P[idx(2, 2)], y * y));
    um = um & ~refused;
    if (!um.any()) return;
  }
  lanes::assign(um, B.gated_time, F(0.0f));
  F PHt[6];
  GK_UNROLL_FULLY
  for (int i = 0; i < 6; ++i) PHt[i] = B.P[idx(i, 2)] + tan_dip * B.P[idx(i, 1)];
  const F S = PHt[2] + tan_dip * PHt[1] + r;
  F dx[6] = {F(0.0f), F(0.0f), F(0.0f), F(0.0f), F(0.0f), F(0.0f)};
  if (!core_.params().mag_updates_bias) {
    // K = k e_3: only row (and column) 2 of P changes (Joseph form for the sparse gain).
    const F k = PHt[2] / S;
    GK_UNROLL_FULLY
    for (int j = 0; j < 6; ++j) {
      if (j != 2) lanes::assign(um, B.P[idx(2, j)], B.P[idx(2, j)] - k * PHt[j]);
    }
    lanes::assign(um, B.P[idx(2, 2)], B.P[idx(2, 2)] + (S * k * k - F(2.0f) * k * PHt[2]));
    dx[2] = k * y;
  } else {
    F K[6];
    GK_UNROLL_FULLY
    for (int i = 0; i < 6; ++i) K[i] = i < 2 ? F(0.0f) : PHt[i] / S;
    GK_UNROLL_FULLY
    for (int i = 0; i < 6; ++i) {
      GK_UNROLL_FULLY
      for (int j = i; j < 6; ++j) {
        lanes::assign(um, B.P[idx(i, j)],
                      B.P[idx(i, j)] + (S * K[i] * K[j] - K[i] * PHt[j] - PHt[i] * K[j]));
      }
      dx[i] = K[i] * y;
    }
  }
  apply_correction(B, um, dx);
}

void QekfBatch::apply_correction(Block &B, M mask, const F dx[6]) {
  F dq[4];
  quat_exp_lanes(dx, mask, dq);
  const F q0[4] = {B.qw, B.qx, B.qy, B.qz};
  F q[4];
  quat_mul(dq, q0, q);
  lanes::assign(mask, B.qw, q[0]);
  lanes::assign(mask, B.qx, q[1]);
  lanes::assign(mask, B.qy, q[2]);
  lanes::assign(mask, B.qz, q[3]);
  // The ENU low-pass follows the corrected frame.
  F lp[3];
  rotate(dq, B.accel_lp, lp);
  for (int k = 0; k < 3; ++k) lanes::assign(mask, B.accel_lp[k], lp[k]);
  if (core_.params().estimate_gyro_bias) {
    const F clip(core_.coefficients().gyro_bias_clip_rad_s);
    for (int k = 0; k < 3; ++k) {
      const F b = lanes::min(lanes::max(B.bias[k] + dx[3 + k], -clip), clip);
      lanes::assign(mask, B.bias[k], b);
    }
  }
}

void QekfBatch::emit(std::size_t block, M status, M live, QekfOutput<float> *out) {
  Block &B = blocks_[block];
  status = with(status, B.initialized, kStatusInitialized);
  status = with(status, B.heading_initialized, kStatusHeadingInitialized);
  B.last_status = lanes::select(live, status, B.last_status);
  const F tilt = lanes::sqrt(lanes::max(B.P[idx(0, 0)], B.P[idx(1, 1)]));
  const F heading = lanes::sqrt(B.P[idx(2, 2)]);
  const std::size_t first = block * kW;
  for (int i = 0; i < kW; ++i) {
    if (!live.lane(i)) continue;
    QekfOutput<float> &o = out[first + static_cast<std::size_t>(i)];
    o.q_enu_from_imu = Quat<float>(B.qw.lane(i), B.qx.lane(i), B.qy.lane(i), B.qz.lane(i));
    o.gyro_bias_rad_s = Vec3<float>(B.bias[0].lane(i), B.bias[1].lane(i), B.bias[2].lane(i));
    o.tilt_sigma_rad = tilt.lane(i);
    o.heading_sigma_rad = heading.lane(i);
    o.mag_offset_uT =
        Vec3<float>(B.mag_offset[0].lane(i), B.mag_offset[1].lane(i), B.mag_offset[2].lane(i));
    o.status = static_cast<std::uint32_t>(status.v[i]);
    o.valid = B.initialized.lane(i);
  }
}

}  // namespace gk::fusion
