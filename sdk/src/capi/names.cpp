// SPDX-License-Identifier: Apache-2.0
// Names and the tie between the public enums and the engine's: one segment list and one joint
// list (protocol/gk_skeleton_table.h), checked here entry by entry.
#include <glovekit/glovekit.h>

#include "capi/error.hpp"
#include "protocol/gk_protocol.h"
#include "skeleton/angles.hpp"
#include "skeleton/model.hpp"

namespace {

using gk::skeleton::Joint;
using gk::skeleton::Segment;

// The public gk_segment and gk_joint are the skeleton's Segment and Joint entry by entry; those
// index the one table of protocol/gk_skeleton_table.h, whose segment order is the wire's
// gk_proto_segment (skeleton/model.cpp asserts it), so every list of segments and joints is one.
static_assert(GK_UNITS_PER_SIDE == gk::skeleton::kSegmentCount);
static_assert(GK_UNITS_PER_SIDE == GK_PROTO_MAX_UNITS);
static_assert(GK_JOINT_COUNT == gk::skeleton::kJointCount);
#define GK_SAME_SEGMENT(pub, seg) \
  static_assert(static_cast<int>(GK_SEGMENT_##pub) == static_cast<int>(Segment::seg), #pub)
GK_SAME_SEGMENT(UPPER_ARM, UpperArm);
GK_SAME_SEGMENT(FOREARM, Forearm);
GK_SAME_SEGMENT(HAND, Hand);
GK_SAME_SEGMENT(THUMB_METACARPAL, ThumbMetacarpal);
GK_SAME_SEGMENT(THUMB_PROXIMAL, ThumbProximal);
GK_SAME_SEGMENT(THUMB_DISTAL, ThumbDistal);
GK_SAME_SEGMENT(INDEX_PROXIMAL, IndexProximal);
GK_SAME_SEGMENT(INDEX_INTERMEDIATE, IndexIntermediate);
GK_SAME_SEGMENT(INDEX_DISTAL, IndexDistal);
GK_SAME_SEGMENT(MIDDLE_PROXIMAL, MiddleProximal);
GK_SAME_SEGMENT(MIDDLE_INTERMEDIATE, MiddleIntermediate);
GK_SAME_SEGMENT(MIDDLE_DISTAL, MiddleDistal);
GK_SAME_SEGMENT(RING_PROXIMAL, RingProximal);
GK_SAME_SEGMENT(RING_INTERMEDIATE, RingIntermediate);
GK_SAME_SEGMENT(RING_DISTAL, RingDistal);
GK_SAME_SEGMENT(LITTLE_PROXIMAL, LittleProximal);
GK_SAME_SEGMENT(LITTLE_INTERMEDIATE, LittleIntermediate);
GK_SAME_SEGMENT(LITTLE_DISTAL, LittleDistal);
#undef GK_SAME_SEGMENT
#define GK_SAME_JOINT(pub, joint) \
  static_assert(static_cast<int>(GK_JOINT_##pub) == static_cast<int>(Joint::joint), #pub)
GK_SAME_JOINT(PALM, Palm);
GK_SAME_JOINT(WRIST, Wrist);
GK_SAME_JOINT(THUMB_METACARPAL, ThumbMetacarpal);
GK_SAME_JOINT(THUMB_PROXIMAL, ThumbProximal);
GK_SAME_JOINT(THUMB_DISTAL, ThumbDistal);
GK_SAME_JOINT(THUMB_TIP, ThumbTip);
GK_SAME_JOINT(INDEX_METACARPAL, IndexMetacarpal);
GK_SAME_JOINT(INDEX_PROXIMAL, IndexProximal);
GK_SAME_JOINT(INDEX_INTERMEDIATE, IndexIntermediate);
GK_SAME_JOINT(INDEX_DISTAL, IndexDistal);
GK_SAME_JOINT(INDEX_TIP, IndexTip);
GK_SAME_JOINT(MIDDLE_METACARPAL, MiddleMetacarpal);
GK_SAME_JOINT(MIDDLE_PROXIMAL, MiddleProximal);
GK_SAME_JOINT(MIDDLE_INTERMEDIATE, MiddleIntermediate);
GK_SAME_JOINT(MIDDLE_DISTAL, MiddleDistal);
GK_SAME_JOINT(MIDDLE_TIP, MiddleTip);
GK_SAME_JOINT(RING_METACARPAL, RingMetacarpal);
GK_SAME_JOINT(RING_PROXIMAL, RingProximal);
GK_SAME_JOINT(RING_INTERMEDIATE, RingIntermediate);
GK_SAME_JOINT(RING_DISTAL, RingDistal);
GK_SAME_JOINT(RING_TIP, RingTip);
GK_SAME_JOINT(LITTLE_METACARPAL, LittleMetacarpal);
GK_SAME_JOINT(LITTLE_PROXIMAL, LittleProximal);
GK_SAME_JOINT(LITTLE_INTERMEDIATE, LittleIntermediate);
GK_SAME_JOINT(LITTLE_DISTAL, LittleDistal);
GK_SAME_JOINT(LITTLE_TIP, LittleTip);
GK_SAME_JOINT(SHOULDER, Shoulder);
GK_SAME_JOINT(ELBOW, Elbow);
#undef GK_SAME_JOINT

// The public angle conventions are the skeleton's.
static_assert(static_cast<int>(GK_ANGLE_CONVENTION_FORWARD) ==
              static_cast<int>(gk::skeleton::AngleConvention::Forward));
static_assert(static_cast<int>(GK_ANGLE_CONVENTION_ANATOMICAL) ==
              static_cast<int>(gk::skeleton::AngleConvention::Anatomical));
static_assert(GK_DOF_COUNT == gk::skeleton::kDofCount);

}  // namespace

extern "C" {

// Every enum argument is read as its bits before it is checked (gk::capi::enum_bits).

GK_API const char *gk_segment_name(gk_segment segment) {
  const std::int32_t bits = gk::capi::enum_bits(segment);
  if (bits < 0 || bits >= GK_UNITS_PER_SIDE) return "";
  // The skeleton's names are string literals, so data() is NUL-terminated.
  return gk::skeleton::segment_name(static_cast<Segment>(bits)).data();
}

GK_API const char *gk_joint_name(gk_joint joint) {
  const std::int32_t bits = gk::capi::enum_bits(joint);
  if (bits < 0 || bits >= GK_JOINT_COUNT) return "";
  return gk::skeleton::joint_name(static_cast<gk::skeleton::Joint>(bits)).data();
}

GK_API const char *gk_dof_name(uint32_t dof) {
  if (dof >= GK_DOF_COUNT) return "";
  return gk::skeleton::dof_name(static_cast<gk::skeleton::Dof>(dof)).data();
}

GK_API const char *gk_dof_name_in(gk_angle_convention convention, uint32_t dof) {
  const std::int32_t bits = gk::capi::enum_bits(convention);
  if (bits < 0 || bits >= gk::skeleton::kAngleConventionCount || dof >= GK_DOF_COUNT) return "";
  return gk::skeleton::dof_name(static_cast<gk::skeleton::Dof>(dof),
                                static_cast<gk::skeleton::AngleConvention>(bits))
      .data();
}

GK_API int32_t gk_joint_parent(gk_joint joint) {
  const std::int32_t bits = gk::capi::enum_bits(joint);
  if (bits < 0 || bits >= GK_JOINT_COUNT) return -1;
  const auto parent = gk::skeleton::joint_parent(static_cast<gk::skeleton::Joint>(bits));
  return parent ? static_cast<int32_t>(*parent) : -1;
}

}  // extern "C"
