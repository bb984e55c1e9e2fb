// SPDX-License-Identifier: Apache-2.0
// The Unreal plugin against the C API's description (issue 10 item 5): the real description
// passes, and a description changed the way a header change would change it fails, naming what
// the plugin misses.
#include <glovekit/glovekit.h>
#include <gtest/gtest.h>

#include <cstddef>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "abi_check.hpp"

#ifndef GK_ABI_JSON_PATH
#error "GK_ABI_JSON_PATH: the build's glovekit-abi.json (bindings/unreal/CMakeLists.txt)"
#endif
#ifndef GK_UNREAL_PLUGIN_DIR
#error "GK_UNREAL_PLUGIN_DIR: bindings/unreal/GloveKit"
#endif
#ifndef GK_PUBLIC_HEADER
#error "GK_PUBLIC_HEADER: sdk/include/glovekit/glovekit.h"
#endif

namespace {

namespace abi = gk::unreal::abi;
using nlohmann::json;

std::string read_text(const std::string &path) {
  std::ifstream in(path);
  EXPECT_TRUE(in.good()) << path;
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

json description() { return json::parse(read_text(GK_ABI_JSON_PATH)); }

gk::unreal::HandSkeleton skeleton() {
  gk::unreal::HandSkeleton s;
  std::string error;
  EXPECT_TRUE(gk::unreal::build_hand_skeleton(s, error)) << error;
  return s;
}

// The enums the plugin's engine code uses, as this compiler sees the header.
#define GK_E(enum_name, member) \
  abi::EnumMember { #enum_name, #member, static_cast < int64_t>(member) }
const std::vector<abi::EnumMember> kEnums = {
    GK_E(gk_side, GK_SIDE_LEFT),
    GK_E(gk_side, GK_SIDE_RIGHT),
    GK_E(gk_side, GK_SIDE_MAX_ENUM),
    GK_E(gk_link_state, GK_LINK_STATE_CONNECTED),
    GK_E(gk_link_state, GK_LINK_STATE_STREAMING),
    GK_E(gk_link_state, GK_LINK_STATE_DISCONNECTED),
    GK_E(gk_link_state, GK_LINK_STATE_RECONNECTING),
    GK_E(gk_link_state, GK_LINK_STATE_ENDED),
    GK_E(gk_link_state, GK_LINK_STATE_WRONG_GLOVE),
    GK_E(gk_link_state, GK_LINK_STATE_MAX_ENUM),
    GK_E(gk_calibration_kind, GK_CALIBRATION_NONE),
    GK_E(gk_calibration_kind, GK_CALIBRATION_SENSORS),
    GK_E(gk_calibration_kind, GK_CALIBRATION_GYRO_BIAS),
    GK_E(gk_calibration_kind, GK_CALIBRATION_POSE),
    GK_E(gk_calibration_kind, GK_CALIBRATION_KIND_MAX_ENUM),
    GK_E(gk_calibration_flag, GK_CALIBRATION_FLAG_AUTO_FINISH),
    GK_E(gk_calibration_flag, GK_CALIBRATION_FLAG_FACTORY),
    GK_E(gk_calibration_flag, GK_CALIBRATION_FLAG_MAX_ENUM),
};
#undef GK_E

// The structs the plugin reads, every field, as this compiler lays them out.
#define GK_F(s, f) \
  abi::Field { #s, sizeof(s), #f, offsetof(s, f), sizeof(s::f) }
const std::vector<abi::Field> kFields = {
    GK_F(gk_joint_pose, position_m),
    GK_F(gk_joint_pose, orientation),
    GK_F(gk_joint_pose, radius_m),
    GK_F(gk_joint_pose, valid),
    GK_F(gk_hand_pose, struct_size),
    GK_F(gk_hand_pose, side),
    GK_F(gk_hand_pose, index),
    GK_F(gk_hand_pose, t_ns),
    GK_F(gk_hand_pose, device_time_us),
    GK_F(gk_hand_pose, flags),
    GK_F(gk_hand_pose, measured_units),
    GK_F(gk_hand_pose, dof_valid),
    GK_F(gk_hand_pose, dof_at_limit),
    GK_F(gk_hand_pose, joint_angles_rad),
    GK_F(gk_hand_pose, joints),
    GK_F(gk_hand_pose, dof_beyond_limit),
    GK_F(gk_calibration_unit_status, progress),
    GK_F(gk_calibration_unit_status, done),
    GK_F(gk_calibration_status, struct_size),
    GK_F(gk_calibration_status, kind),
    GK_F(gk_calibration_status, side),
    GK_F(gk_calibration_status, step),
    GK_F(gk_calibration_status, progress),
    GK_F(gk_calibration_status, still_s),
    GK_F(gk_calibration_status, done),
    GK_F(gk_calibration_status, frames),
    GK_F(gk_calibration_status, units),
    GK_F(gk_calibration_status, reason),
    GK_F(gk_calibration_info, struct_size),
    GK_F(gk_calibration_info, side),
    GK_F(gk_calibration_info, source),
    GK_F(gk_calibration_info, calibrated_units),
    GK_F(gk_calibration_info, pose_source),
    GK_F(gk_calibration_info, has_pose),
    GK_F(gk_calibration_info, unsaved),
    GK_F(gk_calibration_info, created_utc),
    GK_F(gk_calibration_info, path),
    GK_F(gk_calibration_info, device_copy),
    GK_F(gk_calibration_info, message),
    GK_F(gk_calibration_unit_result, accepted),
    GK_F(gk_calibration_unit_result, residual),
    GK_F(gk_calibration_unit_result, reason),
    GK_F(gk_calibration_report, struct_size),
    GK_F(gk_calibration_report, kind),
    GK_F(gk_calibration_report, ok),
    GK_F(gk_calibration_report, heading_rad),
    GK_F(gk_calibration_report, message),
    GK_F(gk_calibration_report, side_present),
    GK_F(gk_calibration_report, units),
};
#undef GK_F

std::vector<abi::Source> plugin_sources() {
  return abi::read_sources(std::filesystem::path(GK_UNREAL_PLUGIN_DIR) / "Source");
}

std::set<std::string> header_macros() { return abi::defined_macros(read_text(GK_PUBLIC_HEADER)); }

std::string joined(const abi::Problems &p) {
  std::string s;
  for (const std::string &line : p) s += line + "\n";
  return s;
}

bool mentions(const abi::Problems &p, const std::string &what) {
  return joined(p).find(what) != std::string::npos;
}

TEST(UnrealAbi, ThePluginMatchesTheDescriptionOfTheHeader) {
  const json desc = description();
  EXPECT_EQ(joined(abi::check_joints(desc, skeleton())), "");
  EXPECT_EQ(joined(abi::check_enums(desc, kEnums)), "");
  EXPECT_EQ(joined(abi::check_structs(desc, kFields)), "");
  const std::vector<abi::Source> sources = plugin_sources();
  EXPECT_GE(sources.size(), 9u);  // the engine files are among them
  EXPECT_EQ(joined(abi::check_identifiers(desc, sources, header_macros())), "");
  EXPECT_EQ(
      joined(abi::check_uplugin(
          desc, json::parse(read_text(std::string(GK_UNREAL_PLUGIN_DIR) + "/GloveKit.uplugin")))),
      "");
}

TEST(UnrealAbi, AJointTheHeaderGainsWithoutABoneFails) {
  json desc = description();
  desc["enums"]["gk_joint"]["GK_JOINT_FOREARM_TWIST"] = 28;
  const abi::Problems p = abi::check_joints(desc, skeleton());
  EXPECT_TRUE(mentions(p, "GK_JOINT_FOREARM_TWIST (28) has no bone")) << joined(p);
  EXPECT_TRUE(mentions(p, "29 gk_joint members")) << joined(p);
}

TEST(UnrealAbi, ARenamedOrRenumberedJointFails) {
  json desc = description();
  desc["enums"]["gk_joint"].erase("GK_JOINT_PALM");
  desc["enums"]["gk_joint"]["GK_JOINT_PALM_CENTRE"] = 0;
  EXPECT_TRUE(mentions(abi::check_joints(desc, skeleton()),
                       "GK_JOINT_PALM_CENTRE is published as bone 'palm', expected 'palm_centre'"));
  desc = description();
  desc["enums"]["gk_joint"]["GK_JOINT_WRIST"] = 40;
  EXPECT_TRUE(mentions(abi::check_joints(desc, skeleton()), "GK_JOINT_WRIST (40) has no bone"));
  desc = description();
  desc["constants"]["GK_JOINT_COUNT"] = 30;
  EXPECT_TRUE(mentions(abi::check_joints(desc, skeleton()), "GK_JOINT_COUNT is 30"));
}

TEST(UnrealAbi, AChangedEnumValueOrMemberFails) {
  json desc = description();
  desc["enums"]["gk_link_state"]["GK_LINK_STATE_ENDED"] = 7;
  EXPECT_TRUE(mentions(abi::check_enums(desc, kEnums),
                       "gk_link_state::GK_LINK_STATE_ENDED is 7 in the description, 4"));
  desc = description();
  desc["enums"]["gk_link_state"]["GK_LINK_STATE_PAUSED"] = 6;
  EXPECT_TRUE(mentions(abi::check_enums(desc, kEnums),
                       "GK_LINK_STATE_PAUSED of the description is not known"));
  desc = description();
  desc["enums"]["gk_side"].erase("GK_SIDE_RIGHT");
  EXPECT_TRUE(mentions(abi::check_enums(desc, kEnums), "gk_side::GK_SIDE_RIGHT is missing"));
}

TEST(UnrealAbi, AChangedStructLayoutFails) {
  json desc = description();
  desc["structs"]["gk_joint_pose"]["fields"][1]["offset"] = 16;  // orientation
  EXPECT_TRUE(mentions(abi::check_structs(desc, kFields), "gk_joint_pose.orientation is at 16"));
  desc = description();
  desc["structs"]["gk_hand_pose"]["size"] = 1200;
  EXPECT_TRUE(mentions(abi::check_structs(desc, kFields), "sizeof(gk_hand_pose) is 1200"));
  desc = description();
  desc["structs"]["gk_calibration_status"]["fields"].push_back(
      {{"name", "hold_s"}, {"offset", 184}, {"size", 4}, {"type", "float"}});
  EXPECT_TRUE(mentions(abi::check_structs(desc, kFields),
                       "gk_calibration_status.hold_s of the description is not known"));
  desc = description();
  desc["structs"]["gk_calibration_info"]["fields"].erase(5);  // has_pose
  EXPECT_TRUE(mentions(abi::check_structs(desc, kFields),
                       "gk_calibration_info.has_pose is missing from the description"));
}

TEST(UnrealAbi, AFunctionTheEngineFilesCallThatTheHeaderLostFails) {
  json desc = description();
  desc["functions"].erase("gk_device_set_pose_callback");
  desc["functions"].erase("gk_now_ns");
  const abi::Problems p = abi::check_identifiers(desc, plugin_sources(), header_macros());
  EXPECT_TRUE(mentions(p, "GloveKitStream.h uses gk_device_set_pose_callback")) << joined(p);
  // gk_now_ns is called only by the engine file, which is not compiled here.
  EXPECT_TRUE(mentions(p, "GloveKitLiveLinkSource.cpp uses gk_now_ns")) << joined(p);
  desc = description();
  desc["constants"].erase("GK_JOINT_COUNT");
  EXPECT_TRUE(mentions(abi::check_identifiers(desc, plugin_sources(), {}), "uses GK_JOINT_COUNT"));
}

TEST(UnrealAbi, APluginDescriptorOfAnotherVersionFails) {
  json desc = description();
  desc["version"] = "0.99.0";
  const json uplugin =
      json::parse(read_text(std::string(GK_UNREAL_PLUGIN_DIR) + "/GloveKit.uplugin"));
  EXPECT_TRUE(mentions(abi::check_uplugin(desc, uplugin), "the C API is version 0.99.0"));
  json no_live_link = uplugin;
  no_live_link["Plugins"] = json::array();
  EXPECT_TRUE(mentions(abi::check_uplugin(description(), no_live_link), "LiveLink"));
}

}  // namespace
