// SPDX-License-Identifier: Apache-2.0
// The contract of docs/api-stability.md for the functions of version 0.1.0.
#include <glovekit/glovekit.h>
#include <gtest/gtest.h>

#include <atomic>
#include <string>
#include <thread>
#include <vector>

namespace {

TEST(Version, HeaderAndLibraryAgree) {
  EXPECT_EQ(gk_version(), GK_VERSION);
  EXPECT_EQ(GK_VERSION_MAJOR_OF(gk_version()), static_cast<uint32_t>(GK_VERSION_MAJOR));
  EXPECT_EQ(GK_VERSION_MINOR_OF(gk_version()), static_cast<uint32_t>(GK_VERSION_MINOR));
  EXPECT_EQ(GK_VERSION_PATCH_OF(gk_version()), static_cast<uint32_t>(GK_VERSION_PATCH));
  const std::string expected = std::to_string(GK_VERSION_MAJOR) + "." +
                               std::to_string(GK_VERSION_MINOR) + "." +
                               std::to_string(GK_VERSION_PATCH);
  EXPECT_EQ(std::string(gk_version_string()), expected);
}

TEST(Version, PackedVersionsOrder) {
  EXPECT_LT(GK_MAKE_VERSION(0, 9, 9), GK_MAKE_VERSION(1, 0, 0));
  EXPECT_LT(GK_MAKE_VERSION(1, 2, 3), GK_MAKE_VERSION(1, 3, 0));
  EXPECT_EQ(GK_VERSION_MINOR_OF(GK_MAKE_VERSION(3, 1023, 7)), 1023u);
}

TEST(Enums, ArePinnedTo32Bits) {
  static_assert(sizeof(gk_result) == 4);
  static_assert(sizeof(gk_log_level) == 4);
  EXPECT_EQ(static_cast<int64_t>(GK_RESULT_MAX_ENUM), 0x7FFFFFFF);
}

TEST(Results, EveryCodeHasItsName) {
  EXPECT_STREQ(gk_result_string(GK_OK), "GK_OK");
  EXPECT_STREQ(gk_result_string(GK_ERROR_TIMEOUT), "GK_ERROR_TIMEOUT");
  EXPECT_STREQ(gk_result_string(GK_ERROR_CALIBRATION_FAILED), "GK_ERROR_CALIBRATION_FAILED");
  for (int code = -1; code >= GK_ERROR_CALIBRATION_FAILED; --code) {
    EXPECT_STRNE(gk_result_string(static_cast<gk_result>(code)), "GK_ERROR_UNRECOGNIZED") << code;
  }
  EXPECT_STREQ(gk_result_string(static_cast<gk_result>(-999)), "GK_ERROR_UNRECOGNIZED");
  EXPECT_STREQ(gk_result_string(static_cast<gk_result>(7)), "GK_ERROR_UNRECOGNIZED");
}

// The numbers are part of the ABI: a renumbering must fail here, not in a user's program.
TEST(Results, CodesAreNeverRenumbered) {
  EXPECT_EQ(GK_ERROR_UNKNOWN, -1);
  EXPECT_EQ(GK_ERROR_INVALID_ARGUMENT, -2);
  EXPECT_EQ(GK_ERROR_NOT_INITIALIZED, -3);
  EXPECT_EQ(GK_ERROR_NOT_FOUND, -4);
  EXPECT_EQ(GK_ERROR_IO, -5);
  EXPECT_EQ(GK_ERROR_TIMEOUT, -6);
  EXPECT_EQ(GK_ERROR_BUFFER_TOO_SMALL, -7);
  EXPECT_EQ(GK_ERROR_BAD_STATE, -8);
  EXPECT_EQ(GK_ERROR_PROTOCOL, -9);
  EXPECT_EQ(GK_ERROR_CORRUPT_DATA, -10);
  EXPECT_EQ(GK_ERROR_OUT_OF_MEMORY, -11);
  EXPECT_EQ(GK_ERROR_DISCONNECTED, -12);
  EXPECT_EQ(GK_ERROR_PERMISSION_DENIED, -13);
  EXPECT_EQ(GK_ERROR_VERSION_MISMATCH, -14);
  EXPECT_EQ(GK_ERROR_CALIBRATION_FAILED, -15);
}

TEST(Init, NestsAndUnwinds) {
  ASSERT_EQ(gk_is_initialized(), 0);
  ASSERT_EQ(gk_init(nullptr), GK_OK);
  ASSERT_EQ(gk_init(nullptr), GK_OK);
  EXPECT_EQ(gk_is_initialized(), 1);
  EXPECT_EQ(gk_shutdown(), GK_OK);
  EXPECT_EQ(gk_is_initialized(), 1);
  EXPECT_EQ(gk_shutdown(), GK_OK);
  EXPECT_EQ(gk_is_initialized(), 0);
}

TEST(Init, ShutdownWithoutInitFailsWithMessage) {
  ASSERT_EQ(gk_is_initialized(), 0);
  EXPECT_EQ(gk_shutdown(), GK_ERROR_NOT_INITIALIZED);
  EXPECT_NE(std::string(gk_last_error_message()).find("gk_shutdown"), std::string::npos);
}

TEST(Init, RejectsTooSmallOptionsStruct) {
  gk_init_options options = GK_INIT_OPTIONS_INIT;
  options.struct_size = 2;
  EXPECT_EQ(gk_init(&options), GK_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(std::string(gk_last_error_message()).find("struct_size"), std::string::npos);
  EXPECT_EQ(gk_is_initialized(), 0);
}

TEST(Init, RejectsUnknownLogLevel) {
  gk_init_options options = GK_INIT_OPTIONS_INIT;
  options.log_level = static_cast<gk_log_level>(42);
  EXPECT_EQ(gk_init(&options), GK_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(std::string(gk_last_error_message()).find("log_level"), std::string::npos);
  EXPECT_EQ(gk_is_initialized(), 0);
}

TEST(Errors, LastErrorIsPerThread) {
  ASSERT_EQ(gk_shutdown(), GK_ERROR_NOT_INITIALIZED);
  const std::string mine = gk_last_error_message();
  std::string theirs = "unset";
  std::thread other([&] { theirs = gk_last_error_message(); });
  other.join();
  EXPECT_FALSE(mine.empty());
  EXPECT_EQ(theirs, "");
}

struct Captured {
  std::vector<std::pair<gk_log_level, std::string>> messages;
};

void capture(gk_log_level level, const char *message, void *payload) {
  static_cast<Captured *>(payload)->messages.emplace_back(level, message);
}

TEST(Logging, CallbackReceivesMessagesAtOrAboveThreshold) {
  Captured captured;
  ASSERT_EQ(gk_set_log_callback(&capture, GK_LOG_LEVEL_INFO, &captured), GK_OK);
  ASSERT_EQ(gk_init(nullptr), GK_OK);  // NULL options keep the callback and its threshold
  ASSERT_EQ(gk_shutdown(), GK_OK);     // logs "shut down" at INFO
  ASSERT_FALSE(captured.messages.empty());
  EXPECT_EQ(captured.messages.back().first, GK_LOG_LEVEL_INFO);
  EXPECT_NE(captured.messages.back().second.find("shut down"), std::string::npos);

  const size_t before = captured.messages.size();
  ASSERT_EQ(gk_set_log_callback(&capture, GK_LOG_LEVEL_OFF, &captured), GK_OK);
  ASSERT_EQ(gk_init(nullptr), GK_OK);
  ASSERT_EQ(gk_shutdown(), GK_OK);
  EXPECT_EQ(captured.messages.size(), before);
  ASSERT_EQ(gk_set_log_callback(nullptr, GK_LOG_LEVEL_WARNING, nullptr), GK_OK);
}

TEST(Logging, InitOptionsSetTheThreshold) {
  Captured captured;
  ASSERT_EQ(gk_set_log_callback(&capture, GK_LOG_LEVEL_INFO, &captured), GK_OK);
  gk_init_options options = GK_INIT_OPTIONS_INIT;
  options.log_level = GK_LOG_LEVEL_ERROR;
  ASSERT_EQ(gk_init(&options), GK_OK);
  ASSERT_EQ(gk_shutdown(), GK_OK);
  EXPECT_TRUE(captured.messages.empty());
  ASSERT_EQ(gk_set_log_callback(nullptr, GK_LOG_LEVEL_WARNING, nullptr), GK_OK);
}

TEST(Logging, RejectsUnknownLevel) {
  EXPECT_EQ(gk_set_log_callback(&capture, static_cast<gk_log_level>(99), nullptr),
            GK_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(std::string(gk_last_error_message()).find("min_level"), std::string::npos);
}

TEST(Threads, InitAndShutdownFromManyThreads) {
  std::atomic<int> failures{0};
  std::vector<std::thread> threads;
  for (int t = 0; t < 8; ++t) {
    threads.emplace_back([&] {
      for (int i = 0; i < 200; ++i) {
        if (gk_init(nullptr) != GK_OK) ++failures;
        if (gk_shutdown() != GK_OK) ++failures;
      }
    });
  }
  for (auto &t : threads) t.join();
  EXPECT_EQ(failures.load(), 0);
  EXPECT_EQ(gk_is_initialized(), 0);
}

}  // namespace

TEST(CapiNames, SegmentJointAndDofNamesWithTheirBoundaries) {
  EXPECT_STREQ(gk_segment_name(GK_SEGMENT_UPPER_ARM), "upper_arm");
  EXPECT_STREQ(gk_segment_name(GK_SEGMENT_LITTLE_DISTAL), "little_distal");
  EXPECT_STREQ(gk_segment_name(static_cast<gk_segment>(GK_UNITS_PER_SIDE)), "");
  EXPECT_STREQ(gk_segment_name(static_cast<gk_segment>(1000)), "");
  EXPECT_STREQ(gk_joint_name(GK_JOINT_PALM), "palm");
  EXPECT_STREQ(gk_joint_name(GK_JOINT_ELBOW), "elbow");
  EXPECT_STREQ(gk_joint_name(static_cast<gk_joint>(GK_JOINT_COUNT)), "");
  EXPECT_STREQ(gk_dof_name(0), "shoulder_elevation");
  EXPECT_STREQ(gk_dof_name(GK_DOF_COUNT), "");
}

TEST(CapiNames, JointParentsReachTheShoulder) {
  EXPECT_EQ(gk_joint_parent(GK_JOINT_SHOULDER), -1);
  EXPECT_EQ(gk_joint_parent(GK_JOINT_ELBOW), GK_JOINT_SHOULDER);
  EXPECT_EQ(gk_joint_parent(GK_JOINT_WRIST), GK_JOINT_ELBOW);
  EXPECT_EQ(gk_joint_parent(GK_JOINT_PALM), GK_JOINT_WRIST);
  EXPECT_EQ(gk_joint_parent(GK_JOINT_INDEX_METACARPAL), GK_JOINT_WRIST);
  EXPECT_EQ(gk_joint_parent(GK_JOINT_INDEX_TIP), GK_JOINT_INDEX_DISTAL);
  EXPECT_EQ(gk_joint_parent(static_cast<gk_joint>(GK_JOINT_COUNT)), -1);
  EXPECT_EQ(gk_joint_parent(static_cast<gk_joint>(1000)), -1);
  for (int j = 0; j < GK_JOINT_COUNT; ++j) {
    int at = j, steps = 0;
    while (gk_joint_parent(static_cast<gk_joint>(at)) >= 0) {
      at = gk_joint_parent(static_cast<gk_joint>(at));
      ASSERT_LT(++steps, 8);
    }
    EXPECT_EQ(at, GK_JOINT_SHOULDER) << gk_joint_name(static_cast<gk_joint>(j));
  }
}
