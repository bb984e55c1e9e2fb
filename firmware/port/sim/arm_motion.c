/* SPDX-License-Identifier: Apache-2.0 */
#include "port/sim/arm_motion.h"

#include <math.h>
#include <stddef.h>

#include "protocol/gk_skeleton_table.h"

#define ARM_PI 3.14159265358979323846
#define DEG (ARM_PI / 180.0)

/* ---- the kinematic chain of the right side: protocol/gk_skeleton_table.h, the table that
 * sdk/src/skeleton/model.cpp builds its Model from (segment parents, each joint's DOFs and their
 * axes in the parent segment's frame; the lengths do not enter a rotations-only chain) ---- */

/* The header's counts are the table's (C99 has no static_assert: a negative array size). */
typedef char gk_fw_arm_units_are_the_segments[GK_FW_ARM_UNITS == GK_SKEL_SEGMENT_COUNT ? 1 : -1];
typedef char gk_fw_arm_dofs_are_the_dofs[GK_FW_ARM_DOFS == GK_SKEL_DOF_COUNT ? 1 : -1];

/* Joint axis k of segment s as a unit vector (the table's directions are not normalised: the
 * thumb's MCP and IP hinge is (-1, -1, 0), normalised as Eigen's normalized() does). */
static void chain_axis(const gk_skel_segment *j, unsigned k, double out[3]) {
  const double x = (double)j->axis[k][0];
  const double y = (double)j->axis[k][1];
  const double z = (double)j->axis[k][2];
  const double n = sqrt(x * x + y * y + z * z);
  out[0] = x / n;
  out[1] = y / n;
  out[2] = z / n;
}

const char *gk_fw_arm_dof_name(unsigned dof) {
  return dof < GK_FW_ARM_DOFS ? gk_skel_dof_names[dof] : "";
}

/* ---- the script: key poses (degrees, gk_dof order) and the pieces between them ---------- */

enum { POSE_N, POSE_F, POSE_A, POSE_B, POSE_COUNT };

/* N-pose: JointAngles::n_pose() (shoulder elevation -90, rotation -90); forward pose: zeros.
 * A and B move every DOF, inside JointLimits::defaults() with a margin, signs as model.hpp
 * documents them (A: arm raised a little, elbow and wrist flexed, palm turned up, fingers
 * half curled; B: arm lower and abducted, elbow bent further, palm turned down, wrist
 * extended and ulnar-deviated, fingers curled more). */
static const double k_pose_deg[POSE_COUNT][GK_FW_ARM_DOFS] = {
    {-90, 0, -90, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0},
    {0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0},
    {20, 10, -15, 45, 25, 20, 8,  12, 15, 15, 20, 30, 6, 40,
     20, 20, -4,  45, 20, 35, -6, 30, 15, 15, -8, 25, 12},
    {-25, 20, -35, 80, -30, -25, -12, 30, 5,  35, 10, 55, -5, 60,
     30,  45, 4,   65, 35,  25,  2,   50, 25, 60, 6,  55, 30},
};

typedef struct arm_piece {
  uint32_t end_us; /* within the cycle; a piece begins where the previous one ends */
  uint8_t from;
  uint8_t to;
  uint8_t phase;
} arm_piece;

static const arm_piece k_script[] = {
    {GK_FW_ARM_N_HOLD_END_US, POSE_N, POSE_N, GK_FW_ARM_PHASE_N_POSE},
    {GK_FW_ARM_FORWARD_BEGIN_US, POSE_N, POSE_F, GK_FW_ARM_PHASE_TO_FORWARD},
    {GK_FW_ARM_FORWARD_END_US, POSE_F, POSE_F, GK_FW_ARM_PHASE_FORWARD},
    {6800000u, POSE_F, POSE_A, GK_FW_ARM_PHASE_MOVES},
    {7200000u, POSE_A, POSE_A, GK_FW_ARM_PHASE_MOVES_HOLD},
    {8200000u, POSE_A, POSE_B, GK_FW_ARM_PHASE_MOVES},
    {8600000u, POSE_B, POSE_B, GK_FW_ARM_PHASE_MOVES_HOLD},
    {GK_FW_ARM_MOVES_END_US, POSE_B, POSE_F, GK_FW_ARM_PHASE_MOVES},
    {GK_FW_ARM_CYCLE_US, POSE_F, POSE_N, GK_FW_ARM_PHASE_TO_N_POSE},
};
#define SCRIPT_PIECES (sizeof k_script / sizeof k_script[0])

/* ---- quaternions (w, x, y, z) ---------------------------------------------------------- */

static void q_mul(const double a[4], const double b[4], double out[4]) {
  const double w = a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3];
  const double x = a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2];
  const double y = a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1];
  const double z = a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0];
  out[0] = w;
  out[1] = x;
  out[2] = y;
  out[3] = z;
}

static void q_axis_angle(const double axis[3], double angle_rad, double out[4]) {
  const double s = sin(0.5 * angle_rad);
  out[0] = cos(0.5 * angle_rad);
  out[1] = axis[0] * s;
  out[2] = axis[1] * s;
  out[3] = axis[2] * s;
}

/* v' = q v q^-1 (q of unit norm); with @p inverse, q^-1 v q. */
static void q_rotate(const double q[4], int inverse, const double v[3], double out[3]) {
  const double w = q[0];
  const double x = inverse ? -q[1] : q[1];
  const double y = inverse ? -q[2] : q[2];
  const double z = inverse ? -q[3] : q[3];
  /* t = 2 (u x v); v' = v + w t + u x t */
  const double tx = 2.0 * (y * v[2] - z * v[1]);
  const double ty = 2.0 * (z * v[0] - x * v[2]);
  const double tz = 2.0 * (x * v[1] - y * v[0]);
  out[0] = v[0] + w * tx + (y * tz - z * ty);
  out[1] = v[1] + w * ty + (z * tx - x * tz);
  out[2] = v[2] + w * tz + (x * ty - y * tx);
}

void gk_fw_arm_q_enu_from_body(double q[4]) {
  /* Body +X right, +Y up, -Z forward. Facing north: body Y -> ENU +Z, body -Z -> north, a
   * quarter turn about +X; facing h clockwise from north: then -h about ENU up. */
  static const double k_x[3] = {1.0, 0.0, 0.0};
  static const double k_z[3] = {0.0, 0.0, 1.0};
  double up_from_body[4];
  double heading[4];
  q_axis_angle(k_x, 0.5 * ARM_PI, up_from_body);
  q_axis_angle(k_z, -GK_FW_ARM_HEADING_DEG * DEG, heading);
  q_mul(heading, up_from_body, q);
}

/* Unit u's mounting: the nominal one (IMU x = segment +X, y = -Z, z = +Y: -90 deg about +X)
 * turned by a tilt of its own, the quaternion (36, a) normalised for a small integer axis a
 * (never zero: a_x >= 1), 7-13 deg: no trigonometry, so that the image's per-sweep cost stays
 * with the joints. */
static void mounting(unsigned u, double q[4]) {
  static const double k_nominal[4] = {0.70710678118654752, -0.70710678118654752, 0.0, 0.0};
  const double ax = 1.0 + (double)(u % 3u);
  const double ay = (double)(u % 5u) - 2.0;
  const double az = 2.0 - (double)(u % 4u);
  const double n = sqrt(36.0 * 36.0 + ax * ax + ay * ay + az * az);
  const double tilt[4] = {36.0 / n, ax / n, ay / n, az / n};
  q_mul(k_nominal, tilt, q);
}

/* Minimum-jerk blend s(x) = 10 x^3 - 15 x^4 + 6 x^5 and its derivative: zero velocity and
 * acceleration at both ends, so pieces meet smoothly. */
static void min_jerk(double x, double *s, double *ds) {
  const double x2 = x * x;
  *s = x2 * x * (10.0 - 15.0 * x + 6.0 * x2);
  *ds = 30.0 * x2 * (1.0 - 2.0 * x + x2);
}

static void script_angles(uint64_t t_us, gk_fw_arm_truth *out) {
  const uint32_t tc_us = (uint32_t)(t_us % GK_FW_ARM_CYCLE_US);
  uint32_t begin_us = 0;
  size_t p = 0;
  unsigned d;
  double x;
  double s;
  double ds;
  double len_s;
  while (p + 1u < SCRIPT_PIECES && tc_us >= k_script[p].end_us) {
    begin_us = k_script[p].end_us;
    ++p;
  }
  len_s = (double)(k_script[p].end_us - begin_us) * 1e-6;
  x = (double)(tc_us - begin_us) * 1e-6 / len_s;
  min_jerk(x, &s, &ds);
  out->phase = (gk_fw_arm_phase)k_script[p].phase;
  out->cycle_s = (double)tc_us * 1e-6;
  for (d = 0; d < GK_FW_ARM_DOFS; ++d) {
    const double a_deg = k_pose_deg[k_script[p].from][d];
    const double delta_deg = k_pose_deg[k_script[p].to][d] - a_deg;
    out->joint_angles_rad[d] = (a_deg + delta_deg * s) * DEG;
    out->joint_rates_rad_s[d] = delta_deg * DEG * ds / len_s;
  }
}

void gk_fw_arm_motion_truth(uint64_t t_us, gk_fw_arm_truth *out) {
  static const double k_up[3] = {0.0, 0.0, 1.0};
  static const double k_field_uT[3] = {0.0, GK_FW_ARM_FIELD_NORTH_UT, GK_FW_ARM_FIELD_UP_UT};
  double q_enu_from_body[4];
  double omega_body[GK_FW_ARM_UNITS][3]; /* each segment's angular velocity in BODY, rad/s */
  unsigned s;
  script_angles(t_us, out);
  gk_fw_arm_q_enu_from_body(q_enu_from_body);
  /* Forward kinematics (eq. 24, rotations): R_body_segment = R_body_parent * prod_k R(a_k, q_k);
   * the angular velocity adds each DOF's rate about its axis as the chain has turned it so far
   * (the body-frame axis of the geometric Jacobian). */
  for (s = 0; s < GK_FW_ARM_UNITS; ++s) {
    const gk_skel_segment *j = &gk_skel_segments[s];
    double q[4] = {1.0, 0.0, 0.0, 0.0};
    double w[3] = {0.0, 0.0, 0.0};
    unsigned k;
    if (j->parent >= 0) {
      const unsigned ps = (unsigned)j->parent;
      for (k = 0; k < 4; ++k) q[k] = out->q_body_from_segment[ps][k];
      for (k = 0; k < 3; ++k) w[k] = omega_body[ps][k];
    }
    for (k = 0; k < j->dof_count; ++k) {
      const unsigned d = j->dof[k];
      double axis[3];
      double axis_body[3];
      double turn[4];
      double next[4];
      chain_axis(j, k, axis);
      q_rotate(q, 0, axis, axis_body);
      w[0] += axis_body[0] * out->joint_rates_rad_s[d];
      w[1] += axis_body[1] * out->joint_rates_rad_s[d];
      w[2] += axis_body[2] * out->joint_rates_rad_s[d];
      if (out->joint_angles_rad[d] == 0.0) continue; /* no turn (most DOFs in the holds) */
      q_axis_angle(axis, out->joint_angles_rad[d], turn);
      q_mul(q, turn, next);
      q[0] = next[0];
      q[1] = next[1];
      q[2] = next[2];
      q[3] = next[3];
    }
    for (k = 0; k < 4; ++k) out->q_body_from_segment[s][k] = q[k];
    for (k = 0; k < 3; ++k) omega_body[s][k] = w[k];
  }
  /* Per unit: q_enu_from_imu = q_enu_from_body q_body_from_segment q_segment_from_imu; the
   * gyro sees the segment's rate, the accelerometer gravity (+1 g up), the magnetometer the
   * earth field, all in the IMU's axes. */
  for (s = 0; s < GK_FW_ARM_UNITS; ++s) {
    double q_enu_from_segment[4];
    double omega_enu[3];
    mounting(s, out->q_segment_from_imu[s]);
    q_mul(q_enu_from_body, out->q_body_from_segment[s], q_enu_from_segment);
    q_mul(q_enu_from_segment, out->q_segment_from_imu[s], out->q_enu_from_imu[s]);
    q_rotate(q_enu_from_body, 0, omega_body[s], omega_enu);
    q_rotate(out->q_enu_from_imu[s], 1, omega_enu, out->gyro_imu_rad_s[s]);
    q_rotate(out->q_enu_from_imu[s], 1, k_up, out->accel_imu_g[s]);
    q_rotate(out->q_enu_from_imu[s], 1, k_field_uT, out->mag_imu_uT[s]);
  }
}
