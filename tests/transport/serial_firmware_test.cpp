// End to end: the real firmware image in QEMU (firmware/qemu/run.sh, USART1 on a pty) opened as
// serial://PTY through the C API: its hello, its replies to GET_INFO and START, and its frames
// decoded and fused by the engine. Label `firmware`: needs qemu-system-arm and
// `firmware/build.sh qemu`.
#include <fcntl.h>
#include <glovekit/glovekit.h>
#include <gtest/gtest.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <string>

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
    char *argv[] = {const_cast<char *>("bash"), const_cast<char *>(script.c_str()), nullptr};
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

TEST(SerialFirmware, QemuImageStreamsThroughTheCApi) {
  struct stat st {};
  ASSERT_EQ(::stat((kSource + "/firmware/build/qemu/glovekit-fw.elf").c_str(), &st), 0)
      << "no firmware image: run firmware/build.sh qemu";
  ASSERT_EQ(gk_init(nullptr), GK_OK);
  {
    QemuFirmware qemu;
    const std::string pty = qemu.pty();
    ASSERT_EQ(pty.rfind("/dev/pts/", 0), 0u) << "run.sh printed '" << pty << "'";
    // The guest resumes about 1.3 s after the path is printed and says hello when it boots; if
    // QEMU is slow to start, the 2 s hello wait can end first: the next open's GET_INFO is then
    // answered by the running firmware (firmware/README.md, QEMU quirks).
    gk_device *d = nullptr;
    gk_result r = GK_ERROR_TIMEOUT;
    for (int attempt = 0; attempt < 3 && r == GK_ERROR_TIMEOUT; ++attempt) {
      r = gk_device_open(&d, ("serial://" + pty + "?baud=115200").c_str());
    }
    ASSERT_EQ(r, GK_OK) << gk_last_error_message();
    gk_glove_info info{};
    info.struct_size = sizeof info;
    const gk_side side = gk_device_has_side(d, GK_SIDE_RIGHT) ? GK_SIDE_RIGHT : GK_SIDE_LEFT;
    ASSERT_EQ(gk_device_get_glove_info(d, side, &info), GK_OK);
    EXPECT_EQ(info.unit_count, 18u);
    EXPECT_GT(info.rate_hz, 0.0f);
    EXPECT_GT(std::string(info.serial).size(), 0u);

    SeqCheck seq;
    ASSERT_EQ(gk_device_set_frame_callback(d, check_seq, &seq), GK_OK);
    ASSERT_EQ(gk_device_start(d), GK_OK);
    gk_frame f{};
    f.struct_size = sizeof f;
    std::uint64_t last = 0;
    while (last < 100) {
      ASSERT_EQ(gk_device_wait_frame(d, side, last, 3'000'000'000, &f), GK_OK)
          << gk_last_error_message();
      last = f.index;  // the newest frame; QEMU delivers several at once
    }
    EXPECT_EQ(f.unit_count, 18u);
    int valid = 0;
    for (const gk_unit_sample &u : f.units) {
      valid += (u.flags & GK_UNIT_FLAG_ORIENTATION_VALID) != 0 ? 1 : 0;
    }
    EXPECT_EQ(valid, 18);
    gk_stats stats{};
    stats.struct_size = sizeof stats;
    ASSERT_EQ(gk_device_get_stats(d, side, &stats), GK_OK);
    EXPECT_EQ(stats.crc_errors, 0u);
    EXPECT_EQ(stats.framing_errors, 0u);
    EXPECT_EQ(stats.frames_lost, 0u);
    ASSERT_EQ(gk_device_stop(d), GK_OK);
    EXPECT_GE(seq.frames.load(), 100u);
    EXPECT_EQ(seq.breaks.load(), 0u);  // every frame, in order
    gk_device_close(d);
  }
  ASSERT_EQ(gk_shutdown(), GK_OK);
}

}  // namespace
