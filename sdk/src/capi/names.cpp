// Names and the tie between the public enums and the engine's: one segment list, checked here.
#include <glovekit/glovekit.h>

#include "protocol/gk_protocol.h"
#include "skeleton/model.hpp"

namespace {

using gk::skeleton::Segment;

// The public gk_segment, the wire's gk_proto_segment and the skeleton's Segment are one list.
static_assert(GK_UNITS_PER_SIDE == gk::skeleton::kSegmentCount);
static_assert(GK_UNITS_PER_SIDE == GK_PROTO_MAX_UNITS);
static_assert(static_cast<int>(GK_SEGMENT_HAND) == static_cast<int>(Segment::Hand));
static_assert(static_cast<int>(GK_SEGMENT_HAND) == static_cast<int>(GK_PROTO_SEG_HAND));
static_assert(static_cast<int>(GK_SEGMENT_THUMB_DISTAL) == static_cast<int>(Segment::ThumbDistal));
static_assert(static_cast<int>(GK_SEGMENT_INDEX_PROXIMAL) ==
              static_cast<int>(Segment::IndexProximal));
static_assert(static_cast<int>(GK_SEGMENT_MIDDLE_DISTAL) ==
              static_cast<int>(Segment::MiddleDistal));
static_assert(static_cast<int>(GK_SEGMENT_RING_PROXIMAL) ==
              static_cast<int>(Segment::RingProximal));
static_assert(static_cast<int>(GK_SEGMENT_LITTLE_DISTAL) ==
              static_cast<int>(Segment::LittleDistal));
static_assert(static_cast<int>(GK_SEGMENT_LITTLE_DISTAL) ==
              static_cast<int>(GK_PROTO_SEG_LITTLE_DISTAL));

}  // namespace

extern "C" {

GK_API const char *gk_segment_name(gk_segment segment) {
  if (segment < 0 || segment >= GK_UNITS_PER_SIDE) return "";
  // The skeleton's names are string literals, so data() is NUL-terminated.
  return gk::skeleton::segment_name(static_cast<Segment>(segment)).data();
}

GK_API const char *gk_joint_name(gk_joint joint) {
  if (joint < 0 || joint >= GK_JOINT_COUNT) return "";
  return gk::skeleton::joint_name(static_cast<gk::skeleton::Joint>(joint)).data();
}

GK_API const char *gk_dof_name(uint32_t dof) {
  if (dof >= GK_DOF_COUNT) return "";
  return gk::skeleton::dof_name(static_cast<gk::skeleton::Dof>(dof)).data();
}

GK_API int32_t gk_joint_parent(gk_joint joint) {
  if (joint < 0 || joint >= GK_JOINT_COUNT) return -1;
  const auto parent = gk::skeleton::joint_parent(static_cast<gk::skeleton::Joint>(joint));
  return parent ? static_cast<int32_t>(*parent) : -1;
}

}  // extern "C"
