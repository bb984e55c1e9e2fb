// SPDX-License-Identifier: Apache-2.0
// End to end: the real firmware image in QEMU (firmware/qemu/run.sh, USART1 on a pty) opened as
// serial://PTY through the C API, in raw mode and in compact mode: its hello, its replies to
// GET_INFO and START, its frames decoded and fused, the pose calibration run on them and the poses
// solved after it, all checked against the truth of the image's scripted arm-hand motion
// (firmware/port/sim/arm_motion.c, compiled into this program: the one definition of the motion).
// Label `firmware`: needs qemu-system-arm and `firmware/build.sh qemu`.
#include <fcntl.h>
#include <glovekit/glovekit.h>
#include <gtest/gtest.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <numbers>
#include <string>

#include "port/sim/arm_motion.h"
#include "skeleton/model.hpp"
#include "skeleton/solver.hpp"

extern char **environ;

namespace {

const std::string kSource = GK_SOURCE_DIR;

struct SeqCheck {
  std::atomic<std::uint64_t> frames{0};
  std::atomic<std::uint64_t> breaks{0};  // a frame whose sequence is not the last one + 1
  std::uint32_t last = 0;                // written on the one stream thread only
};

void check_seq(gk_device *, const gk_frame *f, void *payload) {
  auto *c = static_cast<SeqCheck *>(payload);
  if (c->frames.fetch_add(1) > 0 && f->sequence != c->last + 1) c->breaks.fetch_add(1);
  c->last = f->sequence;
}

// The image run.sh boots: firmware/build/qemu/glovekit-fw.elf (firmware/build.sh qemu), or the
// one GK_FW_QEMU_IMAGE names (a firmware build tree of one's own).
std::string qemu_image() {
  const char *env = std::getenv("GK_FW_QEMU_IMAGE");
  return env != nullptr && *env != 0 ? env : kSource + "/firmware/build/qemu/glovekit-fw.elf";
}

// firmware/qemu/run.sh as a child; its first stdout line is the pty. SIGTERM stops QEMU.
class QemuFirmware {
 public:
  QemuFirmware() {
    int out[2];
    if (::pipe(out) != 0) return;
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_adddup2(&actions, out[1], 1);
    posix_spawn_file_actions_addclose(&actions, out[0]);
    const std::string script = kSource + "/firmware/qemu/run.sh";
    const std::string image = qemu_image();
    char *argv[] = {const_cast<char *>("bash"), const_cast<char *>(script.c_str()),
                    const_cast<char *>(image.c_str()), nullptr};
    if (::posix_spawnp(&pid_, "bash", &actions, nullptr, argv, environ) != 0) pid_ = -1;
    posix_spawn_file_actions_destroy(&actions);
    ::close(out[1]);
    out_ = out[0];
  }
  ~QemuFirmware() {
    if (pid_ > 0) {
      ::kill(pid_, SIGTERM);
      int status = 0;
      ::waitpid(pid_, &status, 0);
    }
    if (out_ >= 0) ::close(out_);
  }
  QemuFirmware(const QemuFirmware &) = delete;
  QemuFirmware &operator=(const QemuFirmware &) = delete;

  /// The pty path from the first line, or "" if none came within 20 s.
  std::string pty() {
    std::string line;
    while (pid_ > 0 && out_ >= 0) {
      pollfd p{out_, POLLIN, 0};
      if (::poll(&p, 1, 20'000) != 1) return "";
      char c = 0;
      if (::read(out_, &c, 1) != 1) return "";
      if (c == '\n') return line;
      line.push_back(c);
    }
    return "";
  }

 private:
  pid_t pid_ = -1;
  int out_ = -1;
};

constexpr double kRadToDeg = 180.0 / std::numbers::pi;

// Angle of the rotation between two unit quaternions (w, x, y, z), rad: of a^-1 b, from its
// vector and scalar parts by atan2 (acos of the dot product loses half the digits near zero).
template <typename A, typename B>
double angle_between(const A &a, const B &b) {
  const Eigen::Quaterniond qa(a[0], a[1], a[2], a[3]);
  const Eigen::Quaterniond qb(b[0], b[1], b[2], b[3]);
  const Eigen::Quaterniond d = qa.conjugate() * qb;
  return 2.0 * std::atan2(d.vec().norm(), std::abs(d.w()));
}

double wrap_pi(double a) { return std::remainder(a, 2.0 * std::numbers::pi); }

struct ErrorStats {
  double sum_sq = 0.0;
  double worst = 0.0;
  std::uint64_t n = 0;
  void add(double e) {
    sum_sq += e * e;
    worst = std::max(worst, std::abs(e));
    ++n;
  }
  double rms() const { return n > 0 ? std::sqrt(sum_sq / static_cast<double>(n)) : 0.0; }
};

gk::skeleton::JointAngles truth_angles(const gk_fw_arm_truth &t) {
  gk::skeleton::JointAngles q;
  for (int d = 0; d < gk::skeleton::kDofCount; ++d) {
    q.rad[static_cast<std::size_t>(d)] = t.joint_angles_rad[d];
  }
  return q;
}

// The motion the QEMU image streams is the SDK's kinematic model moved through known angles: its
// segment orientations are skeleton::forward_kinematics() of its joint angles (eq. 24), its gyro
// rates are the time derivative of its orientations, its DOF names are the C API's, its angles
// stay inside the model's joint limits, and its holds are the poses the pose calibration expects
// (JointAngles::n_pose() and the forward pose). Needs no QEMU.
TEST(ArmMotion, IsTheSdkModelMovedThroughKnownAngles) {
  ASSERT_EQ(gk_init(nullptr), GK_OK);
  for (unsigned d = 0; d < GK_FW_ARM_DOFS; ++d) {
    EXPECT_STREQ(gk_fw_arm_dof_name(d), gk_dof_name(d)) << d;
  }
  ASSERT_EQ(gk_shutdown(), GK_OK);
  EXPECT_STREQ(gk_fw_arm_dof_name(GK_FW_ARM_DOFS), "");
  const gk::skeleton::Model model = gk::skeleton::Model::build(gk::skeleton::Side::Right);
  gk::skeleton::Data data;
  double worst_fk = 0.0;
  double worst_rate = 0.0;
  int phases_seen = 0;
  for (std::uint64_t t_us = 0; t_us < 2ull * GK_FW_ARM_CYCLE_US; t_us += 37'000) {
    gk_fw_arm_truth t{};
    gk_fw_arm_motion_truth(t_us, &t);
    const gk::skeleton::JointAngles q = truth_angles(t);
    EXPECT_TRUE(model.within_limits(q)) << "t = " << t_us << " us";
    gk::skeleton::forward_kinematics(model, q, data);
    for (int s = 0; s < gk::skeleton::kSegmentCount; ++s) {
      const Eigen::Quaterniond &m = data.q_body_from_segment[static_cast<std::size_t>(s)];
      const std::array<double, 4> sdk = {m.w(), m.x(), m.y(), m.z()};
      worst_fk = std::max(worst_fk, angle_between(sdk, t.q_body_from_segment[s]));
    }
    // The gyro against the orientation's central difference over +-50 us (the rate's change
    // over that span is below 1e-6 rad/s for these min-jerk moves).
    gk_fw_arm_truth before{};
    gk_fw_arm_truth after{};
    gk_fw_arm_motion_truth(t_us + 1'000'000'000ull - 50, &before);
    gk_fw_arm_motion_truth(t_us + 1'000'000'000ull + 50, &after);
    gk_fw_arm_truth here{};
    gk_fw_arm_motion_truth(t_us + 1'000'000'000ull, &here);
    if ((1'000'000'000ull + t_us) % GK_FW_ARM_CYCLE_US < 100) continue;  // the cycle's seam
    for (int u = 0; u < GK_FW_ARM_UNITS; ++u) {
      const Eigen::Quaterniond q0(before.q_enu_from_imu[u][0], before.q_enu_from_imu[u][1],
                                  before.q_enu_from_imu[u][2], before.q_enu_from_imu[u][3]);
      const Eigen::Quaterniond q1(after.q_enu_from_imu[u][0], after.q_enu_from_imu[u][1],
                                  after.q_enu_from_imu[u][2], after.q_enu_from_imu[u][3]);
      const Eigen::AngleAxisd turn(q0.conjugate() * q1);  // in the IMU's axes
      const Eigen::Vector3d rate = turn.axis() * turn.angle() / 100e-6;
      const Eigen::Vector3d gyro(here.gyro_imu_rad_s[u][0], here.gyro_imu_rad_s[u][1],
                                 here.gyro_imu_rad_s[u][2]);
      worst_rate = std::max(worst_rate, (rate - gyro).norm());
    }
    if (t.phase == GK_FW_ARM_PHASE_N_POSE || t.phase == GK_FW_ARM_PHASE_FORWARD) {
      const gk::skeleton::JointAngles pose = t.phase == GK_FW_ARM_PHASE_N_POSE
                                                 ? gk::skeleton::JointAngles::n_pose()
                                                 : gk::skeleton::JointAngles::forward_pose();
      for (int d = 0; d < gk::skeleton::kDofCount; ++d) {
        EXPECT_NEAR(t.joint_angles_rad[d], pose.rad[static_cast<std::size_t>(d)], 1e-12);
        EXPECT_EQ(t.joint_rates_rad_s[d], 0.0);
      }
      ++phases_seen;
    }
  }
  EXPECT_LT(worst_fk, 1e-9);
  EXPECT_LT(worst_rate, 1e-4);
  EXPECT_GT(phases_seen, 0);
  // The body frame: body +Y is up, body -Z faces GK_FW_ARM_HEADING_DEG clockwise from north.
  double q_wb[4];
  gk_fw_arm_q_enu_from_body(q_wb);
  const Eigen::Quaterniond wb(q_wb[0], q_wb[1], q_wb[2], q_wb[3]);
  EXPECT_LT((wb * Eigen::Vector3d::UnitY() - Eigen::Vector3d::UnitZ()).norm(), 1e-12);
  const Eigen::Vector3d fwd = wb * -Eigen::Vector3d::UnitZ();
  EXPECT_NEAR(std::atan2(fwd.x(), fwd.y()) * kRadToDeg, GK_FW_ARM_HEADING_DEG, 1e-9);
}

// What one end-to-end run measured (raw or compact), for the bounds and the record.
struct PoseRunResult {
  ErrorStats orientation_still;   // unit orientations vs truth in the calibration holds, rad
  ErrorStats orientation_moving;  // ... while the arm turns between them, rad
  ErrorStats tilt_still;          // the same for the up direction alone (gravity), rad
  ErrorStats tilt_moving;
  double heading_error_rad = 0.0;
  ErrorStats dof_hold;    // joint angles vs truth in the short holds of the moves, rad
  ErrorStats dof_moving;  // ... while moving, rad
  std::array<ErrorStats, GK_DOF_COUNT> per_dof{};
  ErrorStats tip_hold;    // fingertip positions vs truth in those holds, m
  ErrorStats tip_moving;  // ... while moving, m
  std::uint64_t poses = 0;
  double frame_period_s = 0.01;       // 1 / the glove's rate
  double max_unit_rate_rad_s = 0.0;   // the truth's fastest unit in the frames checked
  double max_joint_rate_rad_s = 0.0;  // the truth's fastest DOF in the poses checked
  double tip_sigma_sum_sq = 0.0;      // sum over the checked tips of the predicted variance, m^2
  double tip_sigma_max_m = 0.0;       // the largest predicted standard deviation, m
  double tip_lever_max_m = 0.0;       // the largest sqrt(sum_k |J_k|^2) of a tip, m
};

// The solver's model of a unit's measured tilt (skeleton::SolverParams::tilt_sigma_rad, 0.5 deg,
// "the QEKF's tilt ... good to a few tenths of a degree"). A joint angle is the relative rotation
// of two segments (eq. 23), so its error has about sqrt(2) times that.
const double kTiltSigmaRad = gk::skeleton::SolverParams{}.tilt_sigma_rad;
const double kJointSigmaRad = std::sqrt(2.0) * kTiltSigmaRad;

// Fingertip position error predicted from independent joint-angle errors of kJointSigmaRad through
// the forward kinematics (eqs. 24-25) linearised: d p_tip / d q_k = axis_k x (p_tip - p_k) for the
// DOFs k on the tip's chain, so sigma_tip^2 = kJointSigmaRad^2 sum_k |axis_k x (p_tip - p_k)|^2.
double tip_lever_m(const gk::skeleton::Model &model, const gk::skeleton::Data &fk, gk_joint tip) {
  const auto tip_joint = static_cast<gk::skeleton::Joint>(tip);
  const Eigen::Vector3d &p_tip = fk.p_body_joint_m[static_cast<std::size_t>(tip)];
  const int tip_segment = static_cast<int>(model.joint(tip_joint).segment);
  double sum_sq = 0.0;
  for (int k = 0; k < gk::skeleton::kDofCount; ++k) {
    const int seg = static_cast<int>(model.dof_segment(static_cast<gk::skeleton::Dof>(k)));
    bool on_chain = false;
    for (int s = tip_segment; s >= 0;
         s = model.segment(static_cast<gk::skeleton::Segment>(s)).parent) {
      on_chain = on_chain || s == seg;
    }
    if (!on_chain) continue;
    const Eigen::Vector3d lever = p_tip - fk.p_body_segment_m[static_cast<std::size_t>(seg)];
    sum_sq += fk.dof_axis_body[static_cast<std::size_t>(k)].cross(lever).squaredNorm();
  }
  return std::sqrt(sum_sq);
}

// Boots the image, opens it with @p query, runs the pose calibration through the C API on the
// image's N-pose and forward-pose holds, then checks the poses of the moves that follow against
// the motion's truth at each pose's device time.
void run_pose_end_to_end(const std::string &query, PoseRunResult &out) {
  struct stat st {};
  ASSERT_EQ(::stat(qemu_image().c_str(), &st), 0)
      << "no firmware image " << qemu_image() << ": run firmware/build.sh qemu";
  ASSERT_EQ(gk_init(nullptr), GK_OK);
  // Wall-clock seconds since the start, for the record of where the test's time goes.
  const auto t0 = std::chrono::steady_clock::now();
  const auto wall_s = [t0] {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  };
  {
    QemuFirmware qemu;
    const std::string pty = qemu.pty();
    ASSERT_EQ(pty.rfind("/dev/pts/", 0), 0u) << "run.sh printed '" << pty << "'";
    // The guest resumes about 1.3 s after the path is printed and says hello when it boots; if
    // QEMU is slow to start, the 2 s hello wait can end first: the next open's GET_INFO is then
    // answered by the running firmware (firmware/README.md, QEMU quirks).
    gk_device *d = nullptr;
    gk_result r = GK_ERROR_TIMEOUT;
    int attempts = 0;
    for (; attempts < 3 && r == GK_ERROR_TIMEOUT; ++attempts) {
      r = gk_device_open(&d, ("serial://" + pty + "?baud=115200" + query).c_str());
    }
    ASSERT_EQ(r, GK_OK) << gk_last_error_message();
    std::printf("wall %.2f s: opened (%d attempts)\n", wall_s(), attempts);
    gk_glove_info info{};
    info.struct_size = sizeof info;
    ASSERT_TRUE(gk_device_has_side(d, GK_SIDE_RIGHT));  // the image is a right glove
    const gk_side side = GK_SIDE_RIGHT;
    ASSERT_EQ(gk_device_get_glove_info(d, side, &info), GK_OK);
    EXPECT_EQ(info.unit_count, 18u);
    ASSERT_GT(info.rate_hz, 0.0f);
    EXPECT_GT(std::string(info.serial).size(), 0u);
    out.frame_period_s = 1.0 / static_cast<double>(info.rate_hz);

    SeqCheck seq;
    ASSERT_EQ(gk_device_set_frame_callback(d, check_seq, &seq), GK_OK);
    // Started before the stream so that the run sees it from its first frame
    // (docs/calibration.md); finished by hand once the status says done.
    ASSERT_EQ(gk_calibration_start(d, GK_CALIBRATION_POSE, 0), GK_OK) << gk_last_error_message();
    ASSERT_EQ(gk_device_start(d), GK_OK);

    // Frames until the run has both holds: every unit's orientation against the truth. The
    // image's cycle is 10.6 s; a stream that starts too late for the first N-pose hold gets the
    // next cycle's, so at most about two cycles of device time pass.
    gk_frame f{};
    f.struct_size = sizeof f;
    std::uint64_t last = 0;
    std::int64_t first_us = -1;
    bool done = false;
    while (!done) {
      ASSERT_EQ(gk_device_wait_frame(d, side, last, 3'000'000'000, &f), GK_OK)
          << gk_last_error_message();
      last = f.index;
      ASSERT_EQ(f.unit_count, 18u);
      if (first_us < 0) first_us = f.device_time_us;
      ASSERT_LT(f.device_time_us - first_us, 2 * static_cast<std::int64_t>(GK_FW_ARM_CYCLE_US))
          << "no pose calibration after two cycles of the motion";
      gk_fw_arm_truth t{};
      gk_fw_arm_motion_truth(static_cast<std::uint64_t>(f.device_time_us), &t);
      const bool still = t.phase == GK_FW_ARM_PHASE_N_POSE || t.phase == GK_FW_ARM_PHASE_FORWARD;
      // The filters start with the stream: their first second is convergence, not accuracy.
      const bool settled = f.device_time_us - first_us > 1'000'000;
      for (std::uint32_t u = 0; u < 18; ++u) {
        const gk_unit_sample &s = f.units[u];
        if (!settled) continue;
        out.max_unit_rate_rad_s = std::max(
            out.max_unit_rate_rad_s,
            Eigen::Vector3d(t.gyro_imu_rad_s[u][0], t.gyro_imu_rad_s[u][1], t.gyro_imu_rad_s[u][2])
                .norm());
        ASSERT_NE(s.flags & GK_UNIT_FLAG_ORIENTATION_VALID, 0u) << "unit " << u;
        const double e = angle_between(s.q_world_from_imu, t.q_enu_from_imu[u]);
        (still ? out.orientation_still : out.orientation_moving).add(e);
        // Tilt: up in the IMU's axes as measured (q^-1 * ENU up) against the true one.
        const Eigen::Quaterniond q(s.q_world_from_imu[0], s.q_world_from_imu[1],
                                   s.q_world_from_imu[2], s.q_world_from_imu[3]);
        const Eigen::Vector3d up = q.conjugate() * Eigen::Vector3d::UnitZ();
        const Eigen::Vector3d up_true(t.accel_imu_g[u][0], t.accel_imu_g[u][1],
                                      t.accel_imu_g[u][2]);
        const double tilt = std::atan2(up.cross(up_true).norm(), up.dot(up_true));
        (still ? out.tilt_still : out.tilt_moving).add(tilt);
      }
      gk_calibration_status status{};
      status.struct_size = sizeof status;
      ASSERT_EQ(gk_calibration_get_status(d, side, &status), GK_OK);
      done = status.done != 0;
    }
    std::printf(
        "wall %.2f s: stream from device time %.3f s, both holds found at %.3f s "
        "(cycle %.3f s)\n",
        wall_s(), static_cast<double>(first_us) * 1e-6,
        static_cast<double>(f.device_time_us) * 1e-6,
        std::fmod(static_cast<double>(f.device_time_us) * 1e-6, GK_FW_ARM_CYCLE_US * 1e-6));
    gk_calibration_report report{};
    report.struct_size = sizeof report;
    ASSERT_EQ(gk_calibration_finish(d, &report), GK_OK) << gk_last_error_message();
    ASSERT_EQ(report.ok, 1u) << report.message;
    for (int u = 0; u < GK_UNITS_PER_SIDE; ++u) {
      EXPECT_EQ(report.units[side][u].accepted, 1u)
          << "unit " << u << ": " << report.units[side][u].reason;
    }
    out.heading_error_rad = wrap_pi(static_cast<double>(report.heading_rad) -
                                    GK_FW_ARM_HEADING_DEG * std::numbers::pi / 180.0);

    // Poses from here on: the moves of this cycle, until the arm turns back to the N-pose.
    const gk::skeleton::Model model = gk::skeleton::Model::build(gk::skeleton::Side::Right);
    gk::skeleton::Data truth_fk;
    bool moves_seen = false;
    gk_hand_pose pose{};
    pose.struct_size = sizeof pose;
    std::uint64_t after = 0;
    for (;;) {
      ASSERT_EQ(gk_device_wait_pose(d, side, after, 3'000'000'000, &pose), GK_OK)
          << gk_last_error_message();
      after = pose.index;
      gk_fw_arm_truth t{};
      gk_fw_arm_motion_truth(static_cast<std::uint64_t>(pose.device_time_us), &t);
      const bool moving = t.phase == GK_FW_ARM_PHASE_MOVES;
      if (!moving && t.phase != GK_FW_ARM_PHASE_MOVES_HOLD) {
        if (moves_seen) break;  // the moves are over
        ASSERT_LT(pose.device_time_us - first_us,
                  3 * static_cast<std::int64_t>(GK_FW_ARM_CYCLE_US));
        continue;
      }
      moves_seen = true;
      ++out.poses;
      EXPECT_NE(pose.flags & GK_POSE_FLAG_ALL_VALID, 0u);
      EXPECT_EQ(pose.dof_valid, (1u << GK_DOF_COUNT) - 1u);
      for (int k = 0; k < GK_DOF_COUNT; ++k) {
        out.max_joint_rate_rad_s =
            std::max(out.max_joint_rate_rad_s, std::abs(t.joint_rates_rad_s[k]));
        const double e =
            wrap_pi(static_cast<double>(pose.joint_angles_rad[k]) - t.joint_angles_rad[k]);
        (moving ? out.dof_moving : out.dof_hold).add(e);
        out.per_dof[static_cast<std::size_t>(k)].add(e);
      }
      // Fingertips: the model's forward kinematics (eqs. 24-25) of the true angles, with the
      // engine's default body measurements (none are set here).
      gk::skeleton::forward_kinematics(model, truth_angles(t), truth_fk);
      for (const gk_joint tip : {GK_JOINT_THUMB_TIP, GK_JOINT_INDEX_TIP, GK_JOINT_MIDDLE_TIP,
                                 GK_JOINT_RING_TIP, GK_JOINT_LITTLE_TIP}) {
        const Eigen::Vector3d &p_true = truth_fk.p_body_joint_m[static_cast<std::size_t>(tip)];
        const float *p = pose.joints[tip].position_m;
        const double e = (Eigen::Vector3d(p[0], p[1], p[2]) - p_true).norm();
        (moving ? out.tip_moving : out.tip_hold).add(e);
        const double lever = tip_lever_m(model, truth_fk, tip);
        out.tip_sigma_sum_sq += kJointSigmaRad * kJointSigmaRad * lever * lever;
        out.tip_sigma_max_m = std::max(out.tip_sigma_max_m, kJointSigmaRad * lever);
        out.tip_lever_max_m = std::max(out.tip_lever_max_m, lever);
      }
    }
    std::printf("wall %.2f s: moves checked until device time %.3f s\n", wall_s(),
                static_cast<double>(pose.device_time_us) * 1e-6);
    gk_stats stats{};
    stats.struct_size = sizeof stats;
    ASSERT_EQ(gk_device_get_stats(d, side, &stats), GK_OK);
    EXPECT_EQ(stats.crc_errors, 0u);
    EXPECT_EQ(stats.framing_errors, 0u);
    EXPECT_EQ(stats.frames_lost, 0u);
    ASSERT_EQ(gk_device_stop(d), GK_OK);
    EXPECT_EQ(seq.breaks.load(), 0u);  // every frame, in order
    gk_device_close(d);
  }
  ASSERT_EQ(gk_shutdown(), GK_OK);
}

void record(const PoseRunResult &r) {
  const auto mdeg = [](double rad) { return static_cast<int>(std::lround(rad * kRadToDeg * 1e3)); };
  const auto um = [](double m) { return static_cast<int>(std::lround(m * 1e6)); };
  testing::Test::RecordProperty("orientation_still_rms_mdeg", mdeg(r.orientation_still.rms()));
  testing::Test::RecordProperty("orientation_still_worst_mdeg", mdeg(r.orientation_still.worst));
  testing::Test::RecordProperty("orientation_moving_rms_mdeg", mdeg(r.orientation_moving.rms()));
  testing::Test::RecordProperty("orientation_moving_worst_mdeg", mdeg(r.orientation_moving.worst));
  testing::Test::RecordProperty("heading_error_mdeg", mdeg(r.heading_error_rad));
  testing::Test::RecordProperty("joint_angle_hold_rms_mdeg", mdeg(r.dof_hold.rms()));
  testing::Test::RecordProperty("joint_angle_hold_worst_mdeg", mdeg(r.dof_hold.worst));
  testing::Test::RecordProperty("joint_angle_moving_rms_mdeg", mdeg(r.dof_moving.rms()));
  testing::Test::RecordProperty("joint_angle_moving_worst_mdeg", mdeg(r.dof_moving.worst));
  testing::Test::RecordProperty("fingertip_hold_rms_um", um(r.tip_hold.rms()));
  testing::Test::RecordProperty("fingertip_hold_worst_um", um(r.tip_hold.worst));
  testing::Test::RecordProperty("fingertip_moving_rms_um", um(r.tip_moving.rms()));
  testing::Test::RecordProperty("fingertip_moving_worst_um", um(r.tip_moving.worst));
  testing::Test::RecordProperty("poses_checked", static_cast<int>(r.poses));
  std::printf("orientation still rms/worst %.3f/%.3f deg, moving %.3f/%.3f deg (%llu/%llu)\n",
              r.orientation_still.rms() * kRadToDeg, r.orientation_still.worst * kRadToDeg,
              r.orientation_moving.rms() * kRadToDeg, r.orientation_moving.worst * kRadToDeg,
              static_cast<unsigned long long>(r.orientation_still.n),
              static_cast<unsigned long long>(r.orientation_moving.n));
  std::printf("tilt still rms/worst %.3f/%.3f deg, moving %.3f/%.3f deg\n",
              r.tilt_still.rms() * kRadToDeg, r.tilt_still.worst * kRadToDeg,
              r.tilt_moving.rms() * kRadToDeg, r.tilt_moving.worst * kRadToDeg);
  std::printf("heading error %.3f deg; poses %llu\n", r.heading_error_rad * kRadToDeg,
              static_cast<unsigned long long>(r.poses));
  std::printf("joint angles hold rms/worst %.3f/%.3f deg, moving %.3f/%.3f deg\n",
              r.dof_hold.rms() * kRadToDeg, r.dof_hold.worst * kRadToDeg,
              r.dof_moving.rms() * kRadToDeg, r.dof_moving.worst * kRadToDeg);
  for (int k = 0; k < GK_DOF_COUNT; ++k) {
    const ErrorStats &e = r.per_dof[static_cast<std::size_t>(k)];
    std::printf("  %-22s rms %.3f worst %.3f deg\n", gk_dof_name(static_cast<std::uint32_t>(k)),
                e.rms() * kRadToDeg, e.worst * kRadToDeg);
  }
  std::printf("fingertips hold rms/worst %.2f/%.2f mm, moving %.2f/%.2f mm\n",
              r.tip_hold.rms() * 1e3, r.tip_hold.worst * 1e3, r.tip_moving.rms() * 1e3,
              r.tip_moving.worst * 1e3);
}

// The bounds, from the solver's error model and the filter's step (both modes):
// - tilt of every unit (its up direction): in the holds within 3 tilt sigmas; while moving the
//   filter's prediction (eqs. 13, 18) turns each step by the gyro rate at one end of the step, up
//   to |omega|max Ts / 2 off the true mid-step rotation, on top;
// - the unit's full orientation and the calibration's heading: heading is the magnetometer's
//   (eq. 15), the solver's arm-unit heading sigma is 1 deg: 3 of them on top of the tilt bound;
// - joint angles (eq. 23, two segments): RMS within one joint sigma (sqrt 2 tilt sigmas), every
//   angle within 3 of them, while moving plus the relative filter lag |dtheta/dt|max Ts / 2;
// - fingertips: RMS within the sigma predicted from the joint sigma through eq. 24's Jacobian
//   (tip_lever_m()), every tip within 3 of the largest, while moving plus the lag's share.
// The same bounds hold in both modes: the engine (raw) and the image (compact) convert the counts
// with the same nominal scales and the AK8963 ASA values of the glove's calibration blob, which
// the image writes for its ideal register models at boot (port/qemu/qemu_main.c).
void check_bounds(const PoseRunResult &r) {
  const double lag_unit = r.max_unit_rate_rad_s * r.frame_period_s / 2.0;
  const double lag_joint = r.max_joint_rate_rad_s * r.frame_period_s / 2.0;
  const double heading_sigma = gk::skeleton::SolverParams{}.arm_heading_sigma_rad;
  EXPECT_LT(r.tilt_still.worst, 3.0 * kTiltSigmaRad);
  EXPECT_LT(r.tilt_moving.worst, 3.0 * kTiltSigmaRad + lag_unit);
  EXPECT_LT(r.orientation_still.worst, 3.0 * kTiltSigmaRad + 3.0 * heading_sigma);
  EXPECT_LT(r.orientation_moving.worst, 3.0 * kTiltSigmaRad + 3.0 * heading_sigma + lag_unit);
  EXPECT_LT(std::abs(r.heading_error_rad), 3.0 * heading_sigma);
  EXPECT_LT(r.dof_hold.rms(), kJointSigmaRad);
  EXPECT_LT(r.dof_moving.rms(), kJointSigmaRad);
  EXPECT_LT(r.dof_hold.worst, 3.0 * kJointSigmaRad);
  EXPECT_LT(r.dof_moving.worst, 3.0 * kJointSigmaRad + lag_joint);
  const std::uint64_t tips = r.tip_hold.n + r.tip_moving.n;
  ASSERT_GT(tips, 0u);
  const double tip_sigma_rms = std::sqrt(r.tip_sigma_sum_sq / static_cast<double>(tips));
  EXPECT_LT(r.tip_hold.rms(), tip_sigma_rms);
  EXPECT_LT(r.tip_moving.rms(), tip_sigma_rms);
  EXPECT_LT(r.tip_hold.worst, 3.0 * r.tip_sigma_max_m);
  EXPECT_LT(r.tip_moving.worst, 3.0 * r.tip_sigma_max_m + lag_joint * r.tip_lever_max_m);
  testing::Test::RecordProperty("bound_joint_angle_rms_mdeg",
                                static_cast<int>(std::lround(kJointSigmaRad * kRadToDeg * 1e3)));
  testing::Test::RecordProperty("bound_fingertip_rms_um",
                                static_cast<int>(std::lround(tip_sigma_rms * 1e6)));
  std::printf(
      "bounds: joint rms %.3f deg, worst %.3f (moving %.3f) deg; tip rms %.2f mm, worst "
      "%.2f (moving %.2f) mm; tilt worst %.3f (moving %.3f) deg\n",
      kJointSigmaRad * kRadToDeg, 3.0 * kJointSigmaRad * kRadToDeg,
      (3.0 * kJointSigmaRad + lag_joint) * kRadToDeg, tip_sigma_rms * 1e3,
      3.0 * r.tip_sigma_max_m * 1e3,
      (3.0 * r.tip_sigma_max_m + lag_joint * r.tip_lever_max_m) * 1e3,
      (3.0 * kTiltSigmaRad) * kRadToDeg, (3.0 * kTiltSigmaRad + lag_unit) * kRadToDeg);
}

// Raw mode: the engine fuses the image's raw samples, calibrates the poses, solves.
TEST(SerialFirmware, QemuImagePosesThroughTheCApi) {
  PoseRunResult r;
  run_pose_end_to_end("", r);
  record(r);
  EXPECT_GT(r.poses, 100u);
  check_bounds(r);
}

// Compact mode (issue 8; Fang et al. 2017 section 4.3: orientations fused on the MCU): the image
// runs the SDK's QEKF cross-compiled for the Cortex-M4F and sends COMPACT_SAMPLES, the engine
// calibrates the poses on those orientations and solves.
TEST(SerialFirmware, QemuImageCompactModePosesThroughTheCApi) {
  PoseRunResult r;
  run_pose_end_to_end("&mode=compact", r);
  record(r);
  EXPECT_GT(r.poses, 100u);
  check_bounds(r);
}

}  // namespace
