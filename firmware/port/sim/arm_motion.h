/* SPDX-License-Identifier: Apache-2.0 */
/* The QEMU image's scripted arm-hand motion (the right side), a function of the device time:
 * joint angles in the SDK's kinematic model (the one table of sdk/src/protocol/
 * gk_skeleton_table.h that sdk/src/skeleton/model.cpp builds from: the same segments, parents,
 * DOFs, axes and order), from which every unit's true orientation, angular rate, gravity and
 * field follow by forward kinematics (Fang et al. 2017 eq. 24, rotations only). One cycle is
 * the pose calibration (docs/calibration.md: the N-pose held, a turn, the forward pose held)
 * then moves of every DOF through known angles, back to the N-pose; it repeats. Plain C99 and
 * <math.h> only: the QEMU image feeds its register models from it (port/sim/mpu9250_model.h,
 * gk_fw_sim_arm_motion()), the pty checker and the SDK's end-to-end test take their truth
 * from the same functions.
 *
 * Frames: BODY as the SDK's (+X right, +Y up, -Z forward), segment frames per the OpenXR rule
 * (+Z back along the bone, +Y dorsal). World: East-North-Up. The user faces
 * GK_FW_ARM_HEADING_DEG clockwise from north. Each unit sits on its segment with the nominal
 * mounting (IMU x = segment +X, IMU y = segment -Z towards the tip, IMU z = segment +Y out of
 * the back) turned by a small tilt of its own, which the pose calibration has to find. The
 * accelerometer measures gravity only (the linear acceleration of these slow moves, at most
 * about 0.05 g at the fingertips, is left out so that the fusion's error is its own). */
#ifndef GK_FW_ARM_MOTION_H
#define GK_FW_ARM_MOTION_H

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define GK_FW_ARM_UNITS 18 /**< gk_segment order: upper arm, forearm, hand, thumb x3, ... */
#define GK_FW_ARM_DOFS 27  /**< gk_dof / gk::skeleton::Dof order. */

/** The direction the simulated user faces (body -Z), clockwise from north, degrees. */
#define GK_FW_ARM_HEADING_DEG 30.0
/** The earth field in ENU, uT: 20 north, 40 down (a mid-latitude figure). */
#define GK_FW_ARM_FIELD_NORTH_UT 20.0
#define GK_FW_ARM_FIELD_UP_UT (-40.0)

/** The script's timeline within one cycle, microseconds from the cycle's start. */
#define GK_FW_ARM_N_HOLD_END_US 2800000u    /**< [0, this): N-pose held */
#define GK_FW_ARM_FORWARD_BEGIN_US 3800000u /**< [this, FORWARD_END): forward pose held */
#define GK_FW_ARM_FORWARD_END_US 5800000u   /**< then the moves begin */
#define GK_FW_ARM_MOVES_END_US 9600000u     /**< moves back at the forward pose */
#define GK_FW_ARM_CYCLE_US 10600000u        /**< back at the N-pose; the cycle repeats */

typedef enum gk_fw_arm_phase {
  GK_FW_ARM_PHASE_N_POSE = 0,     /**< N-pose held (arms hanging, palms facing the thighs) */
  GK_FW_ARM_PHASE_TO_FORWARD = 1, /**< shoulder turning to the forward pose */
  GK_FW_ARM_PHASE_FORWARD = 2,    /**< forward pose held (all joint angles zero) */
  GK_FW_ARM_PHASE_MOVES = 3,      /**< every DOF through known angles, short holds between */
  GK_FW_ARM_PHASE_MOVES_HOLD = 4, /**< one of those short holds (0.5 s, at a known pose) */
  GK_FW_ARM_PHASE_TO_N_POSE = 5   /**< back to the N-pose */
} gk_fw_arm_phase;

/** Everything true about the motion at one instant. */
typedef struct gk_fw_arm_truth {
  gk_fw_arm_phase phase;
  double cycle_s;                                 /**< time into the current cycle, s */
  double joint_angles_rad[GK_FW_ARM_DOFS];        /**< gk_dof order, the model's signs */
  double joint_rates_rad_s[GK_FW_ARM_DOFS];       /**< their time derivatives */
  double q_body_from_segment[GK_FW_ARM_UNITS][4]; /**< (w, x, y, z), forward kinematics */
  double q_segment_from_imu[GK_FW_ARM_UNITS][4];  /**< the mounting (constant) */
  double q_enu_from_imu[GK_FW_ARM_UNITS][4];      /**< what the fusion should find */
  double gyro_imu_rad_s[GK_FW_ARM_UNITS][3];      /**< angular rate in the IMU's axes */
  double accel_imu_g[GK_FW_ARM_UNITS][3];         /**< specific force (gravity only), g */
  double mag_imu_uT[GK_FW_ARM_UNITS][3];          /**< earth field in the IMU's axes, uT */
} gk_fw_arm_truth;

/** The truth at device time @p t_us (microseconds since boot; the motion starts at 0). */
void gk_fw_arm_motion_truth(uint64_t t_us, gk_fw_arm_truth *out);

/** q_enu_from_body (w, x, y, z): the body frame the pose calibration should find. */
void gk_fw_arm_q_enu_from_body(double q[4]);

/** The DOF's name as gk_dof_name() spells it ("shoulder_elevation", ...), or "" out of range. */
const char *gk_fw_arm_dof_name(unsigned dof);

#ifdef __cplusplus
}
#endif

#endif
