// SPDX-License-Identifier: Apache-2.0
// The one segment/DOF/joint table (protocol/gk_skeleton_table.h) is a well-formed chain, and the
// skeleton's Model, names and joint hierarchy are that table entry by entry.
#include "protocol/gk_skeleton_table.h"

#include <gtest/gtest.h>

#include <Eigen/Core>
#include <set>
#include <string>

#include "skeleton/model.hpp"

namespace {

using gk::skeleton::Dof;
using gk::skeleton::Joint;
using gk::skeleton::Model;
using gk::skeleton::Segment;
using gk::skeleton::Side;

TEST(SkeletonTable, IsAChainWithEveryDofOnce) {
  std::multiset<int> dofs;
  for (int s = 0; s < GK_SKEL_SEGMENT_COUNT; ++s) {
    const gk_skel_segment &row = gk_skel_segments[s];
    EXPECT_LT(row.parent, s) << row.name << ": parents come before children";
    EXPECT_GE(row.parent, s == 0 ? -1 : 0)
        << row.name << ": only the upper arm hangs from the body";
    ASSERT_GE(row.dof_count, 1) << row.name;
    ASSERT_LE(row.dof_count, GK_SKEL_MAX_JOINT_DOFS) << row.name;
    for (int k = 0; k < GK_SKEL_MAX_JOINT_DOFS; ++k) {
      const Eigen::Vector3d a(row.axis[k][0], row.axis[k][1], row.axis[k][2]);
      if (k < row.dof_count) {
        EXPECT_GT(a.norm(), 0.0) << row.name << " axis " << k;
        dofs.insert(row.dof[k]);
      } else {
        EXPECT_EQ(a.norm(), 0.0) << row.name << ": unused axis slot " << k;
      }
    }
  }
  ASSERT_EQ(dofs.size(), static_cast<std::size_t>(GK_SKEL_DOF_COUNT));
  for (int d = 0; d < GK_SKEL_DOF_COUNT; ++d) EXPECT_EQ(dofs.count(d), 1u) << gk_skel_dof_names[d];
}

TEST(SkeletonTable, JointsHangFromTheShoulder) {
  for (int j = 0; j < GK_SKEL_JOINT_COUNT; ++j) {
    int at = j;
    int steps = 0;
    while (gk_skel_joints[at].parent >= 0 && steps <= GK_SKEL_JOINT_COUNT) {
      at = gk_skel_joints[at].parent;
      ++steps;
    }
    EXPECT_STREQ(gk_skel_joints[at].name, "shoulder") << gk_skel_joints[j].name;
  }
}

TEST(SkeletonTable, NamesAreUniqueAndTheSkeletonsOwn) {
  std::set<std::string> names;
  for (int s = 0; s < GK_SKEL_SEGMENT_COUNT; ++s) {
    EXPECT_EQ(gk::skeleton::segment_name(static_cast<Segment>(s)), gk_skel_segments[s].name);
    EXPECT_EQ(gk::skeleton::segment_from_name(gk_skel_segments[s].name), static_cast<Segment>(s));
    EXPECT_TRUE(names.insert(gk_skel_segments[s].name).second) << gk_skel_segments[s].name;
  }
  for (int d = 0; d < GK_SKEL_DOF_COUNT; ++d) {
    EXPECT_EQ(gk::skeleton::dof_name(static_cast<Dof>(d)), gk_skel_dof_names[d]);
    EXPECT_EQ(gk::skeleton::dof_from_name(gk_skel_dof_names[d]), static_cast<Dof>(d));
  }
  names.clear();
  for (int j = 0; j < GK_SKEL_JOINT_COUNT; ++j) {
    const auto joint = static_cast<Joint>(j);
    EXPECT_EQ(gk::skeleton::joint_name(joint), gk_skel_joints[j].name);
    EXPECT_EQ(gk::skeleton::joint_from_name(gk_skel_joints[j].name), joint);
    const auto parent = gk::skeleton::joint_parent(joint);
    EXPECT_EQ(parent ? static_cast<int>(*parent) : -1, gk_skel_joints[j].parent);
    EXPECT_TRUE(names.insert(gk_skel_joints[j].name).second) << gk_skel_joints[j].name;
  }
  EXPECT_FALSE(gk::skeleton::segment_from_name("wrist"));
}

// Both sides' models take parents, DOFs and axes from the table: the right side as written, the
// left mirrored (a -> (ax, -ay, -az), model.cpp).
TEST(SkeletonTable, ModelsOfBothSidesAreTheTable) {
  for (const Side side : {Side::Right, Side::Left}) {
    const Model model = Model::build(side, gk::skeleton::BodyMeasurements{});
    const double m = side == Side::Left ? -1.0 : 1.0;
    for (int s = 0; s < GK_SKEL_SEGMENT_COUNT; ++s) {
      const gk_skel_segment &row = gk_skel_segments[s];
      const auto &info = model.segment(static_cast<Segment>(s));
      EXPECT_EQ(info.parent, row.parent) << row.name;
      ASSERT_EQ(info.dof_count, row.dof_count) << row.name;
      for (int k = 0; k < row.dof_count; ++k) {
        EXPECT_EQ(static_cast<int>(info.dof[k]), row.dof[k]) << row.name;
        EXPECT_EQ(model.dof_segment(info.dof[k]), static_cast<Segment>(s)) << row.name;
        const Eigen::Vector3d a =
            Eigen::Vector3d(row.axis[k][0], m * row.axis[k][1], m * row.axis[k][2]).normalized();
        EXPECT_EQ(info.axis[k], a) << row.name << " axis " << k;
      }
    }
  }
}

}  // namespace
