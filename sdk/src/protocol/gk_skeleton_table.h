/* SPDX-License-Identifier: Apache-2.0 */
/* The segments, degrees of freedom and reported joints of one side, defined once (issue 21):
 * the kinematic chain's topology (each segment's parent, the DOFs of the joint at its proximal
 * end and their axes, right side) and every name the CSV formats, the C API and the firmware's
 * scripted motion use. Pure C99 data beside the wire protocol, whose unit ids are the segment
 * indices (gk_proto_segment), so that the firmware links it as it is:
 *   - sdk/src/skeleton/model.cpp builds its Model from it (adding the lengths and offsets of
 *     the body measurements, and mirroring the axes for the left side);
 *   - sdk/src/capi/names.cpp gives its names out (gk_segment_name, gk_joint_name, gk_dof_name);
 *   - firmware/port/sim/arm_motion.c runs its forward kinematics on it.
 * Order: segments are gk_proto_segment / gk_segment / gk::skeleton::Segment; DOFs gk_dof /
 * gk::skeleton::Dof; joints gk_joint / gk::skeleton::Joint (XR_EXT_hand_tracking's 26, then
 * shoulder and elbow). model.cpp and names.cpp assert the enums against it entry by entry. */
#ifndef GK_PROTOCOL_GK_SKELETON_TABLE_H
#define GK_PROTOCOL_GK_SKELETON_TABLE_H

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define GK_SKEL_SEGMENT_COUNT 18
#define GK_SKEL_DOF_COUNT 27
#define GK_SKEL_JOINT_COUNT 28
#define GK_SKEL_HAND_JOINT_COUNT 26 /**< XR_HAND_JOINT_COUNT_EXT */
#define GK_SKEL_MAX_JOINT_DOFS 3

/** A segment and the joint at its proximal end. The joint's rotation is
 *  R(axis[0], q[dof[0]]) * R(axis[1], q[dof[1]]) * ... in the parent segment's frame (Fang et
 *  al. 2017 eq. 24's T^{parent,child}), axes for the right side as integer directions (not
 *  normalised: the thumb's hinge is (-1, -1, 0)); their users normalise them. */
typedef struct gk_skel_segment {
  const char *name;  /**< "upper_arm", ..., "little_distal" (the CSV formats' names). */
  int8_t parent;     /**< Segment index, -1: the torso (body frame). */
  uint8_t dof_count; /**< 1..GK_SKEL_MAX_JOINT_DOFS. */
  uint8_t dof[GK_SKEL_MAX_JOINT_DOFS];    /**< DOF index of each axis, application order. */
  int8_t axis[GK_SKEL_MAX_JOINT_DOFS][3]; /**< Right-side axis direction of each DOF. */
} gk_skel_segment;

/** A reported joint (an OpenXR hand joint, or the shoulder or elbow). */
typedef struct gk_skel_joint {
  const char *name; /**< Lowercase OpenXR name without prefix ("palm", "thumb_tip", ...). */
  int8_t parent;    /**< The joint nearer the body on the chain from the shoulder; -1: root. */
} gk_skel_joint;

/** The 18 segments, parents before children. */
extern const gk_skel_segment gk_skel_segments[GK_SKEL_SEGMENT_COUNT];
/** The 27 DOF names ("shoulder_elevation", ..., "little_dip_flexion"). */
extern const char *const gk_skel_dof_names[GK_SKEL_DOF_COUNT];
/** The 28 reported joints. */
extern const gk_skel_joint gk_skel_joints[GK_SKEL_JOINT_COUNT];

#ifdef __cplusplus
}
#endif

#endif
