// SPDX-License-Identifier: Apache-2.0
// The struct-size rule (docs/api-stability.md, rule 5) for every sized public struct: a caller
// built against the header that first released the struct passes its struct_size then, and the
// library reads and writes only that prefix. Each test passes the struct at its first released
// size (a copy of the layout as released where the struct has grown since, else today's layout,
// whose sizeof is asserted against the ABI baseline of that release) followed by a guard
// pattern, and checks: the call succeeds, the prefix is what a full-size call gets, the
// caller's struct_size is untouched and no byte past it is written; inputs are read from a heap
// block of exactly the old size (an ASan build reports any read past it). A struct_size below
// the first release is refused with a message naming the struct and both sizes.
#include <glovekit/glovekit.h>
#include <gtest/gtest.h>
#include <stdlib.h>

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

namespace {

// ---- The layouts as released, where the struct has grown since. --------------------------------

/// gk_calibration_status of 0.3.0 (git show 5b8c5e1:sdk/include/glovekit/glovekit.h): before
/// `reason` (0.8.0).
struct calibration_status_0_3 {
  uint32_t struct_size;
  gk_calibration_kind kind;
  gk_side side;
  uint32_t step;
  float progress;
  float still_s;
  uint32_t done;
  uint64_t frames;
  gk_calibration_unit_status units[18];
};

/// gk_hand_pose of 0.3.0 (same commit): before `dof_beyond_limit` (0.9.0), which took its tail
/// padding.
struct hand_pose_0_3 {
  uint32_t struct_size;
  gk_side side;
  uint64_t index;
  int64_t t_ns;
  int64_t device_time_us;
  uint32_t flags;
  uint32_t measured_units;
  uint32_t dof_valid;
  uint32_t dof_at_limit;
  float joint_angles_rad[27];
  gk_joint_pose joints[28];
};

#if UINTPTR_MAX == 0xFFFFFFFFFFFFFFFFu
// The first released sizes, from the ABI baselines (sdk/abi/libglovekit.abi at the version each
// struct appeared in; abidw's size-in-bits / 8). The structs not copied above have not grown.
static_assert(sizeof(gk_init_options) == 8);               // 0.1.0
static_assert(sizeof(gk_frame) == 1056);                   // 0.2.0
static_assert(sizeof(gk_device_info) == 612);              // 0.2.0
static_assert(sizeof(gk_glove_info) == 68);                // 0.2.0
static_assert(sizeof(gk_stats) == 152);                    // 0.2.0
static_assert(sizeof(gk_sim_truth) == 2728);               // 0.2.0
static_assert(sizeof(gk_filter_options) == 12);            // 0.2.0
static_assert(sizeof(gk_body_measurements) == 24);         // 0.3.0
static_assert(sizeof(hand_pose_0_3) == 1168);              // 0.3.0
static_assert(sizeof(calibration_status_0_3) == 184);      // 0.3.0
static_assert(sizeof(gk_calibration_report) == 4280);      // 0.3.0
static_assert(sizeof(gk_calibration_info) == 1592);        // 0.4.0
static_assert(sizeof(gk_calibration_unit_detail) == 176);  // 0.4.0
static_assert(sizeof(gk_firmware_info) == 72);             // 0.6.0
static_assert(sizeof(gk_firmware_update_options) == 56);   // 0.6.0
static_assert(sizeof(gk_firmware_report) == 28);           // 0.6.0
static_assert(sizeof(gk_hand_geometry) == 276);            // 0.9.0
static_assert(sizeof(gk_hand_velocity) == 824);            // 0.12.0
static_assert(sizeof(calibration_status_0_3) == offsetof(gk_calibration_status, reason));
#endif

// ---- The guarded buffer and the checks.
// ----------------------------------------------------------

constexpr unsigned char kGuard = 0xA5;
constexpr std::size_t kGuardBytes = 64;

std::string last_error() { return gk_last_error_message(); }

/// A caller's output struct of @p old_size bytes (struct_size set, the rest zero) followed by
/// kGuardBytes of kGuard, seen by the library as a T.
template <typename T>
class OldOut {
 public:
  explicit OldOut(std::size_t old_size) : size_(old_size), bytes_(old_size + kGuardBytes, 0) {
    std::memset(bytes_.data() + size_, kGuard, kGuardBytes);
    const auto s = static_cast<uint32_t>(size_);
    std::memcpy(bytes_.data(), &s, sizeof s);
  }
  T *get() { return reinterpret_cast<T *>(bytes_.data()); }
  uint32_t struct_size() const {
    uint32_t s = 0;
    std::memcpy(&s, bytes_.data(), sizeof s);
    return s;
  }
  /// No byte past the old size was written, and struct_size is as the caller set it.
  void expect_untouched_past_size() const {
    EXPECT_EQ(struct_size(), size_);
    for (std::size_t i = 0; i < kGuardBytes; ++i) {
      ASSERT_EQ(bytes_[size_ + i], kGuard) << "byte " << size_ + i << " past struct_size written";
    }
  }
  /// The prefix after struct_size equals @p full's.
  void expect_prefix_of(const T &full) const {
    EXPECT_EQ(std::memcmp(bytes_.data() + 4, reinterpret_cast<const unsigned char *>(&full) + 4,
                          size_ - 4),
              0);
  }
  /// Something past struct_size (the first member) was written.
  bool written() const {
    for (std::size_t i = 4; i < size_; ++i) {
      if (bytes_[i] != 0) return true;
    }
    return false;
  }
  template <typename Old>
  Old as() const {
    Old o;
    std::memcpy(&o, bytes_.data(), sizeof o);
    return o;
  }

 private:
  std::size_t size_;
  std::vector<unsigned char> bytes_;
};

/// A caller's input struct: @p value's first @p old_size bytes in a heap block of exactly that
/// size, struct_size = old_size.
template <typename T>
class OldIn {
 public:
  OldIn(const T &value, std::size_t old_size) : bytes_(new unsigned char[old_size]) {
    std::memcpy(bytes_.get(), &value, old_size);
    const auto s = static_cast<uint32_t>(old_size);
    std::memcpy(bytes_.get(), &s, sizeof s);
  }
  const T *get() const { return reinterpret_cast<const T *>(bytes_.get()); }

 private:
  std::unique_ptr<unsigned char[]> bytes_;
};

template <typename T>
T full() {
  T t{};
  t.struct_size = sizeof t;
  return t;
}

/// The refusal of a struct_size below the first release: INVALID_ARGUMENT, the message names
/// the struct, the caller's size and the first release's.
void expect_refusal(gk_result r, const char *name, uint32_t given, std::size_t first) {
  EXPECT_EQ(r, GK_ERROR_INVALID_ARGUMENT);
  const std::string m = last_error();
  EXPECT_NE(m.find(name), std::string::npos) << m;
  EXPECT_NE(m.find("struct_size is " + std::to_string(given)), std::string::npos) << m;
  EXPECT_NE(m.find(std::to_string(first) + " bytes"), std::string::npos) << m;
}

class StructSize : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           ("gk_struct_size_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    std::filesystem::create_directories(dir_);
    ASSERT_EQ(::setenv("GLOVEKIT_CONFIG_DIR", dir_.c_str(), 1), 0);
    ASSERT_EQ(gk_init(nullptr), GK_OK);
  }
  void TearDown() override {
    if (device_ != nullptr) {
      EXPECT_EQ(gk_device_close(device_), GK_OK);
    }
    EXPECT_EQ(gk_shutdown(), GK_OK);
    std::error_code ec;
    std::filesystem::remove_all(dir_, ec);
  }
  void open(const char *uri) { ASSERT_EQ(gk_device_open(&device_, uri), GK_OK) << last_error(); }
  std::filesystem::path dir_;
  gk_device *device_ = nullptr;
};

// ---- Inputs.
// --------------------------------------------------------------------------------------

TEST_F(StructSize, InitOptionsAtTheir010Size) {
  gk_init_options o = GK_INIT_OPTIONS_INIT;
  o.log_level = GK_LOG_LEVEL_ERROR;
  const OldIn<gk_init_options> old(o, 8);
  ASSERT_EQ(gk_init(old.get()), GK_OK) << last_error();
  EXPECT_EQ(gk_shutdown(), GK_OK);
  gk_init_options small = GK_INIT_OPTIONS_INIT;
  small.struct_size = 4;
  expect_refusal(gk_init(&small), "gk_init_options", 4, 8);
  const gk_init_options back = GK_INIT_OPTIONS_INIT;  // the default level again
  ASSERT_EQ(gk_init(&back), GK_OK);
  EXPECT_EQ(gk_shutdown(), GK_OK);
}

TEST_F(StructSize, FilterOptionsAtTheir020Size) {
  gk_filter_options o = GK_FILTER_OPTIONS_INIT;
  o.use_magnetometer = 0;  // 6D: a magnetometer sample must not give a heading
  const OldIn<gk_filter_options> old(o, 12);
  gk_orientation_filter *filter = nullptr;
  ASSERT_EQ(gk_orientation_filter_create(&filter, old.get()), GK_OK) << last_error();
  const double gyro[3] = {0, 0, 0}, accel[3] = {0, 0, 9.81}, mag[3] = {0, 20, -40};
  double q[4] = {};
  uint32_t flags = 0;
  for (int i = 0; i < 10; ++i) {
    ASSERT_EQ(gk_orientation_filter_update(filter, q, &flags, gyro, accel, mag, 0.01), GK_OK);
  }
  EXPECT_NE(flags & GK_FILTER_FLAG_VALID, 0u);
  EXPECT_EQ(flags & GK_FILTER_FLAG_HEADING_VALID, 0u);
  EXPECT_EQ(gk_orientation_filter_destroy(filter), GK_OK);
  gk_filter_options small = GK_FILTER_OPTIONS_INIT;
  small.struct_size = 8;
  filter = nullptr;
  expect_refusal(gk_orientation_filter_create(&filter, &small), "gk_filter_options", 8, 12);
  EXPECT_EQ(filter, nullptr);
}

TEST_F(StructSize, BodyMeasurementsAtTheir030SizeInAndOut) {
  open("sim://?realtime=0&side=right");
  gk_body_measurements m = GK_BODY_MEASUREMENTS_INIT;
  m.hand_length_m = 0.2f;
  const OldIn<gk_body_measurements> in(m, 24);
  ASSERT_EQ(gk_device_set_body_measurements(device_, in.get()), GK_OK) << last_error();
  OldOut<gk_body_measurements> out(24);
  ASSERT_EQ(gk_device_get_body_measurements(device_, out.get()), GK_OK) << last_error();
  out.expect_untouched_past_size();
  auto got = full<gk_body_measurements>();
  ASSERT_EQ(gk_device_get_body_measurements(device_, &got), GK_OK);
  EXPECT_FLOAT_EQ(got.hand_length_m, 0.2f);
  out.expect_prefix_of(got);
  OldOut<gk_body_measurements> small(20);
  expect_refusal(gk_device_get_body_measurements(device_, small.get()), "gk_body_measurements", 20,
                 24);
  small.expect_untouched_past_size();
  EXPECT_FALSE(small.written());
}

TEST_F(StructSize, HandGeometryAtIts090SizeInAndOut) {
  open("sim://?realtime=0&side=right");
  const gk_body_measurements m = GK_BODY_MEASUREMENTS_INIT;
  const OldIn<gk_body_measurements> m_in(m, 24);
  OldOut<gk_hand_geometry> from(276);
  ASSERT_EQ(gk_hand_geometry_from_measurements(m_in.get(), from.get()), GK_OK) << last_error();
  from.expect_untouched_past_size();
  gk_hand_geometry g = GK_HAND_GEOMETRY_INIT;
  ASSERT_EQ(gk_hand_geometry_from_measurements(&m, &g), GK_OK);
  from.expect_prefix_of(g);
  g.finger_phalanx_length_m[1][0] *= 1.1f;  // a longer middle proximal phalanx
  const OldIn<gk_hand_geometry> g_in(g, 276);
  ASSERT_EQ(gk_device_set_hand_geometry(device_, GK_SIDE_RIGHT, g_in.get()), GK_OK) << last_error();
  OldOut<gk_hand_geometry> got(276);
  ASSERT_EQ(gk_device_get_hand_geometry(device_, GK_SIDE_RIGHT, got.get()), GK_OK);
  got.expect_untouched_past_size();
  got.expect_prefix_of(g);
  OldOut<gk_hand_geometry> small(272);
  expect_refusal(gk_device_get_hand_geometry(device_, GK_SIDE_RIGHT, small.get()),
                 "gk_hand_geometry", 272, 276);
}

// ---- Outputs of a streaming device.
// ---------------------------------------------------------------

TEST_F(StructSize, DeviceInfosAtTheir020SizeAndTheCallersStride) {
  uint32_t count = 0;
  ASSERT_EQ(gk_enumerate_devices(nullptr, 0, &count), GK_OK);
  ASSERT_GE(count, 1u);  // sim:// always
  std::vector<gk_device_info> whole(count, full<gk_device_info>());
  ASSERT_EQ(gk_enumerate_devices(whole.data(), count, &count), GK_OK);
  // An older program's array: elements of 612 bytes. A newer one's: 612 + 16 (a member
  // appended later); the library writes each element's known prefix at the caller's stride.
  for (const std::size_t stride : {std::size_t{612}, std::size_t{628}}) {
    std::vector<unsigned char> bytes(stride * count + kGuardBytes, kGuard);
    const auto s = static_cast<uint32_t>(stride);
    for (uint32_t i = 0; i < count; ++i) std::memcpy(bytes.data() + i * stride, &s, sizeof s);
    uint32_t n = 0;
    auto *infos = reinterpret_cast<gk_device_info *>(bytes.data());
    ASSERT_EQ(gk_enumerate_devices(infos, count, &n), GK_OK) << last_error();
    EXPECT_EQ(n, count);
    for (uint32_t i = 0; i < count; ++i) {
      const unsigned char *e = bytes.data() + i * stride;
      uint32_t size = 0;
      std::memcpy(&size, e, sizeof size);
      EXPECT_EQ(size, s);
      EXPECT_EQ(std::memcmp(e + 4, reinterpret_cast<const unsigned char *>(&whole[i]) + 4, 608), 0)
          << "element " << i << " at stride " << stride;
      for (std::size_t b = 612; b < stride; ++b) ASSERT_EQ(e[b], kGuard) << i << " " << b;
    }
    for (std::size_t b = 0; b < kGuardBytes; ++b) ASSERT_EQ(bytes[stride * count + b], kGuard);
  }
  // A too-small element, and elements of different sizes (no stride), are refused.
  std::vector<gk_device_info> two(2, full<gk_device_info>());
  two[0].struct_size = 600;
  uint32_t n = 0;
  expect_refusal(gk_enumerate_devices(two.data(), 1, &n), "gk_device_info", 600, 612);
  two[0].struct_size = sizeof(gk_device_info);
  two[1].struct_size = 700;
  EXPECT_EQ(gk_enumerate_devices(two.data(), 2, &n), GK_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(last_error().find("infos[1].struct_size is 700"), std::string::npos) << last_error();
  // A stride that no C compiler's sizeof can be (not a multiple of the alignment, 4).
  std::vector<unsigned char> odd(2 * 614, 0);
  const uint32_t s613 = 613;
  std::memcpy(odd.data(), &s613, sizeof s613);
  std::memcpy(odd.data() + 613, &s613, sizeof s613);
  EXPECT_EQ(gk_enumerate_devices(reinterpret_cast<gk_device_info *>(odd.data()), 2, &n),
            GK_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(last_error().find("613 is not a multiple of 4"), std::string::npos) << last_error();
}

TEST_F(StructSize, FrameGloveInfoAndStatsAtTheir020Size) {
  open("sim://?realtime=0&side=right");
  ASSERT_EQ(gk_device_start(device_), GK_OK);
  OldOut<gk_frame> waited(1056);
  ASSERT_EQ(gk_device_wait_frame(device_, GK_SIDE_RIGHT, 0, 10'000'000'000, waited.get()), GK_OK)
      << last_error();
  waited.expect_untouched_past_size();
  EXPECT_GT(waited.as<gk_frame>().index, 0u);
  EXPECT_EQ(waited.as<gk_frame>().unit_count, static_cast<uint32_t>(GK_UNITS_PER_SIDE));
  ASSERT_EQ(gk_device_stop(device_), GK_OK);  // the latest frame and the stats stay readable

  OldOut<gk_frame> frame(1056);
  ASSERT_EQ(gk_device_get_latest_frame(device_, GK_SIDE_RIGHT, frame.get()), GK_OK);
  frame.expect_untouched_past_size();
  gk_frame f = GK_FRAME_INIT;
  ASSERT_EQ(gk_device_get_latest_frame(device_, GK_SIDE_RIGHT, &f), GK_OK);
  frame.expect_prefix_of(f);

  OldOut<gk_glove_info> info(68);
  ASSERT_EQ(gk_device_get_glove_info(device_, GK_SIDE_RIGHT, info.get()), GK_OK);
  info.expect_untouched_past_size();
  gk_glove_info gi = GK_GLOVE_INFO_INIT;
  ASSERT_EQ(gk_device_get_glove_info(device_, GK_SIDE_RIGHT, &gi), GK_OK);
  info.expect_prefix_of(gi);
  EXPECT_EQ(gi.unit_count, static_cast<uint32_t>(GK_UNITS_PER_SIDE));

  OldOut<gk_stats> stats(152);
  ASSERT_EQ(gk_device_get_stats(device_, GK_SIDE_RIGHT, stats.get()), GK_OK);
  stats.expect_untouched_past_size();
  gk_stats st = GK_STATS_INIT;
  ASSERT_EQ(gk_device_get_stats(device_, GK_SIDE_RIGHT, &st), GK_OK);
  EXPECT_GT(st.frames, 0u);
  stats.expect_prefix_of(st);

  OldOut<gk_frame> small_frame(1052);
  expect_refusal(gk_device_get_latest_frame(device_, GK_SIDE_RIGHT, small_frame.get()), "gk_frame",
                 1052, 1056);
  EXPECT_FALSE(small_frame.written());
  OldOut<gk_glove_info> small_info(64);
  expect_refusal(gk_device_get_glove_info(device_, GK_SIDE_RIGHT, small_info.get()),
                 "gk_glove_info", 64, 68);
  OldOut<gk_stats> small_stats(144);
  expect_refusal(gk_device_get_stats(device_, GK_SIDE_RIGHT, small_stats.get()), "gk_stats", 144,
                 152);
}

TEST_F(StructSize, CalibrationStatusDetailAndInfoAtTheirFirstSizes) {
  open("sim://?realtime=0&side=right");
  ASSERT_EQ(gk_calibration_start(device_, GK_CALIBRATION_SENSORS, 0), GK_OK) << last_error();
  ASSERT_EQ(gk_device_start(device_), GK_OK);
  gk_frame f = GK_FRAME_INIT;
  ASSERT_EQ(gk_device_wait_frame(device_, GK_SIDE_RIGHT, 0, 10'000'000'000, &f), GK_OK);
  ASSERT_EQ(gk_device_wait_frame(device_, GK_SIDE_RIGHT, f.index + 20, 10'000'000'000, &f), GK_OK);
  ASSERT_EQ(gk_device_stop(device_), GK_OK);  // the run's figures hold still from here

  // 0.3.0's gk_calibration_status ends before `reason` (0.8.0): it is not written.
  OldOut<gk_calibration_status> status(sizeof(calibration_status_0_3));
  ASSERT_EQ(gk_calibration_get_status(device_, GK_SIDE_RIGHT, status.get()), GK_OK) << last_error();
  status.expect_untouched_past_size();
  gk_calibration_status st = GK_CALIBRATION_STATUS_INIT;
  ASSERT_EQ(gk_calibration_get_status(device_, GK_SIDE_RIGHT, &st), GK_OK);
  status.expect_prefix_of(st);
  const calibration_status_0_3 old = status.as<calibration_status_0_3>();
  EXPECT_EQ(old.kind, GK_CALIBRATION_SENSORS);
  EXPECT_EQ(old.side, GK_SIDE_RIGHT);
  EXPECT_GT(old.frames, 0u);

  OldOut<gk_calibration_unit_detail> detail(176);
  ASSERT_EQ(gk_calibration_get_unit_detail(device_, GK_SIDE_RIGHT, GK_SEGMENT_HAND, detail.get()),
            GK_OK)
      << last_error();
  detail.expect_untouched_past_size();
  gk_calibration_unit_detail d = GK_CALIBRATION_UNIT_DETAIL_INIT;
  ASSERT_EQ(gk_calibration_get_unit_detail(device_, GK_SIDE_RIGHT, GK_SEGMENT_HAND, &d), GK_OK);
  detail.expect_prefix_of(d);
  EXPECT_EQ(d.segment, GK_SEGMENT_HAND);
  EXPECT_GT(d.samples, 0u);

  OldOut<gk_calibration_info> info(1592);
  ASSERT_EQ(gk_calibration_get_info(device_, GK_SIDE_RIGHT, info.get()), GK_OK) << last_error();
  info.expect_untouched_past_size();
  gk_calibration_info ci = GK_CALIBRATION_INFO_INIT;
  ASSERT_EQ(gk_calibration_get_info(device_, GK_SIDE_RIGHT, &ci), GK_OK);
  info.expect_prefix_of(ci);
  EXPECT_NE(std::string(ci.path).find(dir_.string()), std::string::npos) << ci.path;

  // Finishing now is refused (too little data): the report is written, at its 0.3.0 size too.
  OldOut<gk_calibration_report> report(4280);
  EXPECT_EQ(gk_calibration_finish(device_, report.get()), GK_ERROR_CALIBRATION_FAILED);
  report.expect_untouched_past_size();
  const auto r = report.as<gk_calibration_report>();
  EXPECT_EQ(r.kind, GK_CALIBRATION_SENSORS);
  EXPECT_EQ(r.ok, 0u);
  EXPECT_GT(std::strlen(r.message), 0u);
  OldOut<gk_calibration_report> last(4280);
  ASSERT_EQ(gk_calibration_get_report(device_, last.get()), GK_OK) << last_error();
  last.expect_untouched_past_size();
  gk_calibration_report whole = GK_CALIBRATION_REPORT_INIT;
  ASSERT_EQ(gk_calibration_get_report(device_, &whole), GK_OK);
  last.expect_prefix_of(whole);

  OldOut<gk_calibration_status> small_status(180);
  expect_refusal(gk_calibration_get_status(device_, GK_SIDE_RIGHT, small_status.get()),
                 "gk_calibration_status", 180, 184);
  OldOut<gk_calibration_unit_detail> small_detail(172);
  expect_refusal(
      gk_calibration_get_unit_detail(device_, GK_SIDE_RIGHT, GK_SEGMENT_HAND, small_detail.get()),
      "gk_calibration_unit_detail", 172, 176);
  OldOut<gk_calibration_info> small_info(1588);
  expect_refusal(gk_calibration_get_info(device_, GK_SIDE_RIGHT, small_info.get()),
                 "gk_calibration_info", 1588, 1592);
  OldOut<gk_calibration_report> small_report(4276);
  expect_refusal(gk_calibration_get_report(device_, small_report.get()), "gk_calibration_report",
                 4276, 4280);
  EXPECT_FALSE(small_report.written());
}

TEST_F(StructSize, HandPoseAtIts030Size) {
  open("sim://?realtime=0&side=left&seed=5");
  ASSERT_EQ(gk_calibration_start(device_, GK_CALIBRATION_POSE, GK_CALIBRATION_FLAG_AUTO_FINISH),
            GK_OK);
  ASSERT_EQ(gk_device_start(device_), GK_OK);
  // The simulated wearer holds the N-pose and the forward pose; the run finishes by itself.
  gk_calibration_report report = GK_CALIBRATION_REPORT_INIT;
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  while (gk_calibration_get_report(device_, &report) == GK_ERROR_NOT_FOUND &&
         std::chrono::steady_clock::now() < until) {
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  ASSERT_EQ(report.ok, 1u) << report.message;
  OldOut<gk_hand_pose> waited(sizeof(hand_pose_0_3));
  ASSERT_EQ(gk_device_wait_pose(device_, GK_SIDE_LEFT, 0, 60'000'000'000, waited.get()), GK_OK)
      << last_error();
  waited.expect_untouched_past_size();
  const hand_pose_0_3 w = waited.as<hand_pose_0_3>();
  EXPECT_EQ(w.side, GK_SIDE_LEFT);
  EXPECT_GT(w.index, 0u);
  EXPECT_EQ(w.joints[GK_JOINT_WRIST].valid, 1u);
  ASSERT_EQ(gk_device_stop(device_), GK_OK);

  OldOut<gk_hand_pose> latest(sizeof(hand_pose_0_3));
  ASSERT_EQ(gk_device_get_latest_pose(device_, GK_SIDE_LEFT, latest.get()), GK_OK);
  latest.expect_untouched_past_size();
  gk_hand_pose p = GK_HAND_POSE_INIT;
  ASSERT_EQ(gk_device_get_latest_pose(device_, GK_SIDE_LEFT, &p), GK_OK);
  latest.expect_prefix_of(p);  // dof_beyond_limit (0.9.0) lies in 0.3.0's tail padding

  OldOut<gk_hand_pose> small(1160);
  expect_refusal(gk_device_get_latest_pose(device_, GK_SIDE_LEFT, small.get()), "gk_hand_pose",
                 1160, 1168);
  EXPECT_FALSE(small.written());
}

TEST_F(StructSize, SimTruthAtIts020Size) {
  const char *uri = "sim://?seed=3&side=right";
  gk_sim *a = nullptr;
  gk_sim *b = nullptr;
  ASSERT_EQ(gk_sim_open(&a, uri), GK_OK) << last_error();
  ASSERT_EQ(gk_sim_open(&b, uri), GK_OK);
  std::vector<uint8_t> buffer(4096);
  uint32_t length = 0;
  OldOut<gk_sim_truth> old(2728);
  ASSERT_EQ(gk_sim_next_frame(a, GK_SIDE_RIGHT, buffer.data(), 4096, &length, old.get()), GK_OK)
      << last_error();
  old.expect_untouched_past_size();
  gk_sim_truth t = GK_SIM_TRUTH_INIT;
  ASSERT_EQ(gk_sim_next_frame(b, GK_SIDE_RIGHT, buffer.data(), 4096, &length, &t), GK_OK);
  old.expect_prefix_of(t);  // the same URI, the same frame
  EXPECT_EQ(t.side, GK_SIDE_RIGHT);
  OldOut<gk_sim_truth> small(2720);
  expect_refusal(gk_sim_next_frame(a, GK_SIDE_RIGHT, buffer.data(), 4096, &length, small.get()),
                 "gk_sim_truth", 2720, 2728);
  EXPECT_EQ(gk_sim_close(a), GK_OK);
  EXPECT_EQ(gk_sim_close(b), GK_OK);
}

#if GK_HAS_FIRMWARE_UPDATE
TEST_F(StructSize, FirmwareInfoOptionsAndReportAtTheir060Size) {
  const std::string secret = (dir_ / "key.secret").string();
  const std::string pub = (dir_ / "key.public").string();
  const std::string bin = (dir_ / "fw.bin").string();
  const std::string image = (dir_ / "fw.gkfw").string();
  ASSERT_EQ(gk_firmware_keygen(secret.c_str(), pub.c_str()), GK_OK) << last_error();
  {
    std::ofstream out(bin, std::ios::binary);
    const std::string payload(1024, '\x5a');
    out << payload;
  }
  // For another board than the simulated glove's (0x53494D01): the update refuses it after
  // reading the glove's hello, before any reboot.
  ASSERT_EQ(gk_firmware_pack(image.c_str(), bin.c_str(), GK_MAKE_VERSION(0, 2, 0), 0x1234u,
                             0x08000000u, secret.c_str()),
            GK_OK)
      << last_error();

  OldOut<gk_firmware_info> info(72);
  ASSERT_EQ(gk_firmware_verify(info.get(), image.c_str(), pub.c_str()), GK_OK) << last_error();
  info.expect_untouched_past_size();
  gk_firmware_info fi = GK_FIRMWARE_INFO_INIT;
  ASSERT_EQ(gk_firmware_verify(&fi, image.c_str(), pub.c_str()), GK_OK);
  info.expect_prefix_of(fi);
  EXPECT_EQ(fi.hardware_id, 0x1234u);
  EXPECT_EQ(fi.signature_checked, 1);

  gk_firmware_update_options o = GK_FIRMWARE_UPDATE_OPTIONS_INIT;
  o.device_uri = "sim://?side=right";
  o.public_key_path = pub.c_str();
  const OldIn<gk_firmware_update_options> options(o, sizeof o);
  OldOut<gk_firmware_report> report(28);
  EXPECT_NE(gk_firmware_update(report.get(), image.c_str(), options.get()), GK_OK);
  report.expect_untouched_past_size();
  const auto r = report.as<gk_firmware_report>();
  EXPECT_EQ(r.failure, GK_FIRMWARE_FAILURE_WRONG_HARDWARE) << last_error();
  EXPECT_EQ(r.has_glove, 1);
  EXPECT_EQ(r.glove_hardware_id, 0x53494D01u);
  EXPECT_EQ(r.device_touched, 0);

  OldOut<gk_firmware_info> small_info(68);
  expect_refusal(gk_firmware_verify(small_info.get(), image.c_str(), pub.c_str()),
                 "gk_firmware_info", 68, 72);
  OldOut<gk_firmware_report> small_report(24);
  expect_refusal(gk_firmware_update(small_report.get(), image.c_str(), options.get()),
                 "gk_firmware_report", 24, 28);
  gk_firmware_update_options small = o;
  small.struct_size = 48;
  expect_refusal(gk_firmware_update(nullptr, image.c_str(), &small), "gk_firmware_update_options",
                 48, sizeof o);
}
#endif

}  // namespace
