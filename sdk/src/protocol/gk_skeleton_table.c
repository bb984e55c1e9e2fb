/* SPDX-License-Identifier: Apache-2.0 */
#include "protocol/gk_skeleton_table.h"

/* Axis directions, right side, in the parent segment's frame (BODY / OpenXR: +X right, +Y up or
 * dorsal, +Z back along the bone). */
#define PX \
  { 1, 0, 0 }
#define NX \
  { -1, 0, 0 }
#define PY \
  { 0, 1, 0 }
#define NY \
  { 0, -1, 0 }
#define PZ \
  { 0, 0, 1 }
#define NZ \
  { 0, 0, -1 }
#define TH \
  { -1, -1, 0 } /* thumb MCP/IP hinge, tilted 45 deg: curls towards the palm centre */
#define NONE \
  { 0, 0, 0 }

/* DOF indices (gk_dof order). */
enum {
  SH_ELEV,
  SH_ABD,
  SH_ROT,
  EL_FLEX,
  EL_SUP,
  WR_FLEX,
  WR_DEV,
  TH_CMC_FLEX,
  TH_CMC_ABD,
  TH_MCP,
  TH_IP,
  IX_MCP /* then per finger (index, middle, ring, little): MCP flexion, MCP abduction, PIP,
            DIP, 4 apart */
};

/* Shoulder: elevation about +X, abduction about -Y, axial rotation about +Z. Elbow: flexion
 * about +Y (the humerus is rotated inwards in the forward pose, model.hpp), then
 * pronation-supination about the forearm's own axis (-Z). Wrist: flexion about -X (towards the
 * palm), then deviation about +Y (radial). Thumb CMC: flexion about -Y across the palm, then
 * abduction about -X out of the palm plane; MCP and IP hinges about TH. Finger MCP: abduction
 * about the metacarpal's dorsal axis +Y acts before flexion about -X; PIP and DIP about -X. */
const gk_skel_segment gk_skel_segments[GK_SKEL_SEGMENT_COUNT] = {
    {"upper_arm", -1, 3, {SH_ELEV, SH_ABD, SH_ROT}, {PX, NY, PZ}},
    {"forearm", 0, 2, {EL_FLEX, EL_SUP, 0}, {PY, NZ, NONE}},
    {"hand", 1, 2, {WR_FLEX, WR_DEV, 0}, {NX, PY, NONE}},
    {"thumb_metacarpal", 2, 2, {TH_CMC_FLEX, TH_CMC_ABD, 0}, {NY, NX, NONE}},
    {"thumb_proximal", 3, 1, {TH_MCP, 0, 0}, {TH, NONE, NONE}},
    {"thumb_distal", 4, 1, {TH_IP, 0, 0}, {TH, NONE, NONE}},
    {"index_proximal", 2, 2, {IX_MCP + 1, IX_MCP, 0}, {PY, NX, NONE}},
    {"index_intermediate", 6, 1, {IX_MCP + 2, 0, 0}, {NX, NONE, NONE}},
    {"index_distal", 7, 1, {IX_MCP + 3, 0, 0}, {NX, NONE, NONE}},
    {"middle_proximal", 2, 2, {IX_MCP + 5, IX_MCP + 4, 0}, {PY, NX, NONE}},
    {"middle_intermediate", 9, 1, {IX_MCP + 6, 0, 0}, {NX, NONE, NONE}},
    {"middle_distal", 10, 1, {IX_MCP + 7, 0, 0}, {NX, NONE, NONE}},
    {"ring_proximal", 2, 2, {IX_MCP + 9, IX_MCP + 8, 0}, {PY, NX, NONE}},
    {"ring_intermediate", 12, 1, {IX_MCP + 10, 0, 0}, {NX, NONE, NONE}},
    {"ring_distal", 13, 1, {IX_MCP + 11, 0, 0}, {NX, NONE, NONE}},
    {"little_proximal", 2, 2, {IX_MCP + 13, IX_MCP + 12, 0}, {PY, NX, NONE}},
    {"little_intermediate", 15, 1, {IX_MCP + 14, 0, 0}, {NX, NONE, NONE}},
    {"little_distal", 16, 1, {IX_MCP + 15, 0, 0}, {NX, NONE, NONE}},
};

const char *const gk_skel_dof_names[GK_SKEL_DOF_COUNT] = {
    "shoulder_elevation",   "shoulder_abduction", "shoulder_rotation",  "elbow_flexion",
    "elbow_supination",     "wrist_flexion",      "wrist_deviation",    "thumb_cmc_flexion",
    "thumb_cmc_abduction",  "thumb_mcp_flexion",  "thumb_ip_flexion",   "index_mcp_flexion",
    "index_mcp_abduction",  "index_pip_flexion",  "index_dip_flexion",  "middle_mcp_flexion",
    "middle_mcp_abduction", "middle_pip_flexion", "middle_dip_flexion", "ring_mcp_flexion",
    "ring_mcp_abduction",   "ring_pip_flexion",   "ring_dip_flexion",   "little_mcp_flexion",
    "little_mcp_abduction", "little_pip_flexion", "little_dip_flexion",
};

/* Joint indices (gk_joint order) for the parents below. */
enum { J_PALM, J_WRIST, J_SHOULDER = 26, J_ELBOW = 27 };

/* The palm and every metacarpal hang from the wrist; along a finger each joint from the one
 * before it (consecutive in XR_EXT_hand_tracking order); the wrist from the elbow, the elbow
 * from the shoulder, the root. */
const gk_skel_joint gk_skel_joints[GK_SKEL_JOINT_COUNT] = {
    {"palm", J_WRIST},
    {"wrist", J_ELBOW},
    {"thumb_metacarpal", J_WRIST},
    {"thumb_proximal", 2},
    {"thumb_distal", 3},
    {"thumb_tip", 4},
    {"index_metacarpal", J_WRIST},
    {"index_proximal", 6},
    {"index_intermediate", 7},
    {"index_distal", 8},
    {"index_tip", 9},
    {"middle_metacarpal", J_WRIST},
    {"middle_proximal", 11},
    {"middle_intermediate", 12},
    {"middle_distal", 13},
    {"middle_tip", 14},
    {"ring_metacarpal", J_WRIST},
    {"ring_proximal", 16},
    {"ring_intermediate", 17},
    {"ring_distal", 18},
    {"ring_tip", 19},
    {"little_metacarpal", J_WRIST},
    {"little_proximal", 21},
    {"little_intermediate", 22},
    {"little_distal", 23},
    {"little_tip", 24},
    {"shoulder", -1},
    {"elbow", J_SHOULDER},
};
