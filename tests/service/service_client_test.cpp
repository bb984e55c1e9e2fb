// SPDX-License-Identifier: Apache-2.0
// The service:// client against a real glovekitd (samples/service), through the public C API only:
// what a program sees when it opens service:// instead of the glove.
#include <fcntl.h>
#include <glovekit/glovekit.h>
#include <gtest/gtest.h>
#include <sys/mman.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <map>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "protocol/gk_protocol.h"
#include "protocol/gk_service_proto.h"
#include "protocol/gk_service_proto_ring.h"
#include "service/service_client_harness.hpp"

namespace {

using gk::test::ServiceProcess;
using namespace std::chrono_literals;

std::string last_error() { return gk_last_error_message(); }

/// Every log message of the library (the client logs the other clients' EVENTs there).
struct LogCapture {
  std::mutex mutex;
  std::vector<std::string> lines;
  static void on_log(gk_log_level, const char *message, void *payload) {
    auto *self = static_cast<LogCapture *>(payload);
    std::lock_guard lock(self->mutex);
    self->lines.emplace_back(message);
  }
  bool contains(const std::string &text) {
    std::lock_guard lock(mutex);
    for (const auto &l : lines) {
      if (l.find(text) != std::string::npos) return true;
    }
    return false;
  }
  std::size_t count(const std::string &text) {
    std::lock_guard lock(mutex);
    std::size_t n = 0;
    for (const auto &l : lines) n += l.find(text) != std::string::npos ? 1 : 0;
    return n;
  }
  std::string all() {
    std::lock_guard lock(mutex);
    std::string out;
    for (const auto &l : lines) out += l + "\n";
    return out;
  }
  bool wait_for(const std::string &text, std::chrono::milliseconds limit = 5s) {
    const auto until = std::chrono::steady_clock::now() + limit;
    while (std::chrono::steady_clock::now() < until) {
      if (contains(text)) return true;
      std::this_thread::sleep_for(5ms);
    }
    return contains(text);
  }
};

/// The frames and poses a device's callbacks saw, by side and the service's device time.
struct Seen {
  std::mutex mutex;
  std::map<std::pair<int, std::int64_t>, gk_frame> frames;
  std::map<std::pair<int, std::int64_t>, gk_hand_pose> poses;
  static void on_frame(gk_device *, const gk_frame *f, void *payload) {
    auto *self = static_cast<Seen *>(payload);
    std::lock_guard lock(self->mutex);
    self->frames[{f->side, f->device_time_us}] = *f;
  }
  static void on_pose(gk_device *, const gk_hand_pose *p, void *payload) {
    auto *self = static_cast<Seen *>(payload);
    std::lock_guard lock(self->mutex);
    self->poses[{p->side, p->device_time_us}] = *p;
  }
};

struct LinkLog {
  std::mutex mutex;
  std::vector<gk_link_state> states;
  static void on_link(gk_device *, gk_side, gk_link_state state, const char *, void *payload) {
    auto *self = static_cast<LinkLog *>(payload);
    std::lock_guard lock(self->mutex);
    self->states.push_back(state);
  }
  bool saw(gk_link_state state) {
    std::lock_guard lock(mutex);
    for (auto s : states) {
      if (s == state) return true;
    }
    return false;
  }
};

class ServiceClient : public ::testing::Test {
 protected:
  void SetUp() override {
    gk_set_log_callback(LogCapture::on_log, GK_LOG_LEVEL_INFO, &log_);
    ASSERT_EQ(gk_init(nullptr), GK_OK);
  }
  void TearDown() override {
    for (gk_device *d : devices_) gk_device_close(d);
    gk_shutdown();
    gk_set_log_callback(nullptr, GK_LOG_LEVEL_WARNING, nullptr);
  }
  gk_device *open(const std::string &uri) {
    gk_device *d = nullptr;
    EXPECT_EQ(gk_device_open(&d, uri.c_str()), GK_OK) << uri << ": " << last_error();
    if (d != nullptr) devices_.push_back(d);
    return d;
  }
  ServiceProcess service_;
  LogCapture log_;
  std::vector<gk_device *> devices_;
};

TEST_F(ServiceClient, OpensStreamsAndCloses) {
  std::string why;
  ASSERT_TRUE(service_.start("sim://?side=left", false, &why)) << why;
  gk_device *d = open(service_.uri());
  ASSERT_NE(d, nullptr);
  EXPECT_EQ(gk_device_has_side(d, GK_SIDE_LEFT), 1);
  EXPECT_EQ(gk_device_has_side(d, GK_SIDE_RIGHT), 0);
  gk_glove_info info = GK_GLOVE_INFO_INIT;
  ASSERT_EQ(gk_device_get_glove_info(d, GK_SIDE_LEFT, &info), GK_OK) << last_error();
  EXPECT_EQ(info.side, GK_SIDE_LEFT);
  EXPECT_EQ(info.unit_count, static_cast<uint32_t>(GK_UNITS_PER_SIDE));
  EXPECT_GT(info.rate_hz, 0.0f);
  gk_frame f = GK_FRAME_INIT;
  EXPECT_EQ(gk_device_get_glove_info(d, GK_SIDE_RIGHT, &info), GK_ERROR_NOT_FOUND);
  ASSERT_EQ(gk_device_start(d), GK_OK);
  uint64_t last = 0;
  for (int i = 0; i < 50; ++i) {
    ASSERT_EQ(gk_device_wait_frame(d, GK_SIDE_LEFT, last, 5'000'000'000, &f), GK_OK)
        << last_error();
    EXPECT_GT(f.index, last);
    last = f.index;
  }
  gk_link_state state = GK_LINK_STATE_ENDED;
  ASSERT_EQ(gk_device_get_link_state(d, GK_SIDE_LEFT, &state), GK_OK);
  EXPECT_EQ(state, GK_LINK_STATE_STREAMING);
  gk_stats s = GK_STATS_INIT;
  ASSERT_EQ(gk_device_get_stats(d, GK_SIDE_LEFT, &s), GK_OK) << last_error();
  EXPECT_GE(s.frames, 50u);
  // Counted from this client's start, not the service's (which ran before): no index beyond the
  // frames received since. (Not a fixed 60: each wait returns the newest frame, and a test thread
  // held off the CPU for 100 ms under load skips 10; it failed so once in 30 runs.)
  EXPECT_LE(last, s.frames);
  EXPECT_GT(s.bytes, 0u);  // the service's link figures
  EXPECT_EQ(s.gaps, 0u);
  ASSERT_EQ(gk_device_stop(d), GK_OK);
  EXPECT_EQ(gk_device_get_latest_frame(d, GK_SIDE_LEFT, &f), GK_OK);  // stays readable
}

TEST_F(ServiceClient, EveryFrameSentBeforeALinkStateComesBeforeIt) {
  // Frames come through the shared ring, link states through the socket: the LINK_STATE carries
  // the ring's position, and the client takes it only after the frames before it
  // (docs/service-protocol.md "The ring"). A finite source at 1000 Hz ends: the ENDED is told
  // after its last frame, never before.
  std::string why;
  ASSERT_TRUE(service_.start("sim://?side=left&rate=1000&frames=1200", false, &why)) << why;
  gk_device *d = open(service_.uri());
  ASSERT_NE(d, nullptr);
  struct Order {
    std::atomic<std::uint64_t> frames{0};
    std::atomic<std::uint64_t> at_ended{0};
    std::atomic<bool> ended{false};
  } order;
  const auto on_frame = [](gk_device *, const gk_frame *, void *payload) {
    static_cast<Order *>(payload)->frames.fetch_add(1);
  };
  const auto on_link = [](gk_device *, gk_side, gk_link_state state, const char *, void *payload) {
    auto *o = static_cast<Order *>(payload);
    if (state != GK_LINK_STATE_ENDED) return;
    o->at_ended = o->frames.load();
    o->ended = true;
  };
  ASSERT_EQ(gk_device_set_frame_callback(d, on_frame, &order), GK_OK);
  ASSERT_EQ(gk_device_set_link_callback(d, on_link, &order), GK_OK);
  ASSERT_EQ(gk_device_start(d), GK_OK);
  const auto until = std::chrono::steady_clock::now() + 20s;
  while (!order.ended && std::chrono::steady_clock::now() < until)
    std::this_thread::sleep_for(10ms);
  ASSERT_TRUE(order.ended) << log_.all();
  std::this_thread::sleep_for(300ms);  // a frame that came after the ENDED would be counted now
  EXPECT_GT(order.at_ended.load(), 500u);
  EXPECT_EQ(order.frames.load(), order.at_ended.load());
  gk_stats s = GK_STATS_INIT;
  ASSERT_EQ(gk_device_get_stats(d, GK_SIDE_LEFT, &s), GK_OK) << last_error();
  EXPECT_EQ(s.gaps, 0u);
  ASSERT_EQ(gk_device_set_frame_callback(d, nullptr, nullptr), GK_OK);
  ASSERT_EQ(gk_device_set_link_callback(d, nullptr, nullptr), GK_OK);
}

TEST_F(ServiceClient, RefusesWhatTheServiceCannotDoWithAClearError) {
  std::string why;
  ASSERT_TRUE(service_.start("sim://?side=left", false, &why)) << why;
  gk_device *d = open(service_.uri());
  ASSERT_NE(d, nullptr);
  gk_unit_sample units[GK_UNITS_PER_SIDE] = {};
  EXPECT_EQ(gk_device_push_samples(d, GK_SIDE_LEFT, 0, units, GK_UNITS_PER_SIDE),
            GK_ERROR_BAD_STATE);
  EXPECT_NE(last_error().find("feed://"), std::string::npos) << last_error();
  // Argument checks happen here, as in-process; the service's refusals come back with its words.
  EXPECT_EQ(gk_device_set_angle_convention(d, static_cast<gk_angle_convention>(256)),
            GK_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(gk_calibration_get_report(d, nullptr), GK_ERROR_INVALID_ARGUMENT);
  gk_calibration_report report = GK_CALIBRATION_REPORT_INIT;
  EXPECT_EQ(gk_calibration_get_report(d, &report), GK_ERROR_NOT_FOUND) << last_error();
  EXPECT_EQ(gk_calibration_finish(d, &report), GK_ERROR_BAD_STATE) << last_error();
  EXPECT_EQ(gk_device_set_angle_convention(d, GK_ANGLE_CONVENTION_ANATOMICAL), GK_OK);
  gk_angle_convention convention = GK_ANGLE_CONVENTION_FORWARD;
  ASSERT_EQ(gk_device_get_angle_convention(d, &convention), GK_OK) << last_error();
  EXPECT_EQ(convention, GK_ANGLE_CONVENTION_ANATOMICAL);
}

TEST_F(ServiceClient, AnAbsentServiceIsAClearError) {
  gk_device *d = nullptr;
  const std::string uri = "service://?socket=" + service_.dir() + "/nobody.sock";
  EXPECT_EQ(gk_device_open(&d, uri.c_str()), GK_ERROR_NOT_FOUND);
  EXPECT_EQ(d, nullptr);
  EXPECT_NE(last_error().find("glovekitd --device"), std::string::npos) << last_error();
  EXPECT_EQ(gk_device_open(&d, "service://?sockett=x"), GK_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(last_error().find("sockett"), std::string::npos) << last_error();
  EXPECT_EQ(gk_device_open(&d, "service://localhost"), GK_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(last_error().find("HOST:PORT"), std::string::npos) << last_error();
}

std::string uri_of(const gk_device *d) {
  uint32_t length = 0;
  char buffer[GK_URI_CAPACITY] = {};
  EXPECT_EQ(gk_device_get_uri(d, buffer, sizeof buffer, &length), GK_OK) << last_error();
  return buffer;
}

TEST_F(ServiceClient, AutoOpensTheServiceWhenOneAnswersAndSaysSo) {
  std::string why;
  ASSERT_TRUE(service_.start("sim://?side=left", false, &why)) << why;
  gk_device *d = open("auto://?socket=" + service_.socket_path() + "&seed=5");
  ASSERT_NE(d, nullptr);
  EXPECT_EQ(uri_of(d), service_.uri());
  EXPECT_TRUE(log_.contains("auto://: using the GloveKit service at " + service_.socket_path()))
      << log_.all();
  EXPECT_EQ(gk_device_has_side(d, GK_SIDE_RIGHT), 0);  // the service's device, not sim://
  ASSERT_EQ(gk_device_start(d), GK_OK);
  gk_frame f = GK_FRAME_INIT;
  EXPECT_EQ(gk_device_wait_frame(d, GK_SIDE_LEFT, 0, 5'000'000'000, &f), GK_OK) << last_error();
  // The same through GLOVEKIT_SERVICE_SOCKET (the probe's socket without a URI key).
  ASSERT_EQ(::setenv("GLOVEKIT_SERVICE_SOCKET", service_.socket_path().c_str(), 1), 0);
  gk_device *e = open("auto://");
  ::unsetenv("GLOVEKIT_SERVICE_SOCKET");
  ASSERT_NE(e, nullptr);
  EXPECT_EQ(uri_of(e), service_.uri());
  EXPECT_TRUE(log_.contains("(GLOVEKIT_SERVICE_SOCKET)")) << log_.all();
}

TEST_F(ServiceClient, AutoWithoutAServiceOpensTheSimulatorAndSaysWhy) {
  const std::string nobody = service_.dir() + "/nobody.sock";
  ASSERT_EQ(::setenv("GLOVEKIT_SERVICE_SOCKET", nobody.c_str(), 1), 0);
  gk_device *d = open("auto://?seed=2&realtime=0");
  ::unsetenv("GLOVEKIT_SERVICE_SOCKET");
  ASSERT_NE(d, nullptr);
  EXPECT_EQ(uri_of(d), "sim://?seed=2&realtime=0");
  EXPECT_TRUE(log_.contains("auto://: no GloveKit service at " + nobody)) << log_.all();
  EXPECT_TRUE(log_.contains("using the simulator sim://?seed=2&realtime=0")) << log_.all();
}

TEST_F(ServiceClient, AutoFallsBackToTheSimulatorWhenTheServiceRefuses) {
  std::string why;
  ASSERT_TRUE(service_.start("sim://?side=left", false, &why, {"--max-clients", "1"})) << why;
  ASSERT_NE(open(service_.uri()), nullptr);
  gk_device *d = open("auto://?socket=" + service_.socket_path());
  ASSERT_NE(d, nullptr);
  EXPECT_EQ(uri_of(d), "sim://");
  EXPECT_TRUE(log_.contains("the GloveKit service did not open")) << log_.all();
  EXPECT_TRUE(log_.contains("FULL")) << log_.all();
}

TEST_F(ServiceClient, AFullServiceIsAClearError) {
  std::string why;
  ASSERT_TRUE(service_.start("sim://?side=left", false, &why, {"--max-clients", "1"})) << why;
  ASSERT_NE(open(service_.uri()), nullptr);
  gk_device *second = nullptr;
  EXPECT_EQ(gk_device_open(&second, service_.uri().c_str()), GK_ERROR_BAD_STATE);
  EXPECT_NE(last_error().find("FULL"), std::string::npos) << last_error();
  EXPECT_EQ(second, nullptr);
}

TEST_F(ServiceClient, AClientThatReadsTooSlowlyIsToldHowManyFramesItLost) {
  std::string why;
  // 1000 frames/s into the smallest ring and queue (64 KiB: about 60 frames): a callback that
  // holds the reader for 1.5 s overflows them. (A ThreadSanitizer build of the service makes
  // about 130 of those frames a second on a loaded machine: the default 1 MiB ring held them.)
  ASSERT_TRUE(service_.start("sim://?side=left&rate=1000", false, &why,
                             {"--queue-kib", "64", "--ring-kib", "64"}))
      << why;
  gk_device *d = open(service_.uri());
  ASSERT_NE(d, nullptr);
  std::atomic<int> calls{0};
  const auto stall = [](gk_device *, const gk_frame *, void *payload) {
    if (static_cast<std::atomic<int> *>(payload)->fetch_add(1) == 10) {
      std::this_thread::sleep_for(1500ms);
    }
  };
  ASSERT_EQ(gk_device_set_frame_callback(d, stall, &calls), GK_OK);
  ASSERT_EQ(gk_device_start(d), GK_OK);
  gk_stats s = GK_STATS_INIT;
  const auto until = std::chrono::steady_clock::now() + 10s;
  do {
    std::this_thread::sleep_for(50ms);
    ASSERT_EQ(gk_device_get_stats(d, GK_SIDE_LEFT, &s), GK_OK) << last_error();
  } while (s.gaps == 0 && std::chrono::steady_clock::now() < until);
  EXPECT_GE(s.gaps, 1u);
  EXPECT_GT(s.frames_lost, 0u);
  EXPECT_TRUE(log_.contains("dropped")) << log_.all();
  // It streams on after the gap; its index jumps by the frames it lost.
  gk_frame f = GK_FRAME_INIT;
  ASSERT_EQ(gk_device_get_latest_frame(d, GK_SIDE_LEFT, &f), GK_OK);
  EXPECT_GT(f.index, s.frames);
  ASSERT_EQ(gk_device_set_frame_callback(d, nullptr, nullptr), GK_OK);
}

TEST_F(ServiceClient, ListShowsTheGlovesOfTheLocalService) {
  std::string why;
  ASSERT_TRUE(service_.start("sim://", false, &why)) << why;
  const std::string command = "XDG_RUNTIME_DIR=" + service_.runtime_dir() +
                              " GLOVEKIT_CONFIG_DIR=" + service_.config_dir() +
                              " " GK_TEST_GLOVEKIT_CLI " list --json";
  FILE *pipe = ::popen(command.c_str(), "r");
  ASSERT_NE(pipe, nullptr);
  std::string out;
  char buffer[4096];
  for (std::size_t n; (n = std::fread(buffer, 1, sizeof buffer, pipe)) > 0;) out.append(buffer, n);
  EXPECT_EQ(::pclose(pipe), 0);
  EXPECT_NE(out.find("\"service:///left\""), std::string::npos) << out;
  EXPECT_NE(out.find("\"service:///right\""), std::string::npos) << out;
  EXPECT_NE(out.find("SIM-L-"), std::string::npos) << out;  // the glove's serial, from the service
}

TEST_F(ServiceClient, TcpNeedsTheUsersToken) {
  std::string why;
  ASSERT_TRUE(service_.start("sim://?side=left", true, &why)) << why;
  ASSERT_GT(service_.tcp_port(), 0u);
  const std::string base = "service://127.0.0.1:" + std::to_string(service_.tcp_port());
  gk_device *d = open(base + "?token_file=" + service_.dir() + "/token");
  ASSERT_NE(d, nullptr);
  ASSERT_EQ(gk_device_start(d), GK_OK);
  gk_frame f = GK_FRAME_INIT;
  EXPECT_EQ(gk_device_wait_frame(d, GK_SIDE_LEFT, 0, 5'000'000'000, &f), GK_OK) << last_error();

  // Another token (a valid file, mode 0600): refused by the service, and said so.
  const std::string wrong = service_.dir() + "/wrong-token";
  {
    std::ofstream out(wrong);
    out << std::string(64, 'a') << "\n";
  }
  std::filesystem::permissions(
      wrong, std::filesystem::perms::owner_read | std::filesystem::perms::owner_write);
  gk_device *refused = nullptr;
  EXPECT_EQ(gk_device_open(&refused, (base + "?token_file=" + wrong).c_str()),
            GK_ERROR_PERMISSION_DENIED);
  EXPECT_NE(last_error().find("TOKEN"), std::string::npos) << last_error();
  EXPECT_EQ(last_error().find(std::string(64, 'a')), std::string::npos);  // no secret in it
  // No token file at all.
  EXPECT_EQ(gk_device_open(&refused, (base + "?token_file=" + service_.dir() + "/none").c_str()),
            GK_ERROR_PERMISSION_DENIED);
  EXPECT_EQ(refused, nullptr);
}

TEST_F(ServiceClient, ReconnectsAfterTheServiceRestarts) {
  std::string why;
  ASSERT_TRUE(service_.start("sim://?side=left", false, &why)) << why;
  gk_device *d = open(service_.uri());
  ASSERT_NE(d, nullptr);
  LinkLog links;
  ASSERT_EQ(gk_device_set_link_callback(d, LinkLog::on_link, &links), GK_OK);
  ASSERT_EQ(gk_device_start(d), GK_OK);
  gk_frame f = GK_FRAME_INIT;
  ASSERT_EQ(gk_device_wait_frame(d, GK_SIDE_LEFT, 0, 5'000'000'000, &f), GK_OK) << last_error();
  EXPECT_EQ(service_.stop(), 0);
  const auto until = std::chrono::steady_clock::now() + 5s;
  while (!links.saw(GK_LINK_STATE_RECONNECTING) && std::chrono::steady_clock::now() < until) {
    std::this_thread::sleep_for(5ms);
  }
  EXPECT_TRUE(links.saw(GK_LINK_STATE_DISCONNECTED));
  EXPECT_TRUE(links.saw(GK_LINK_STATE_RECONNECTING));
  gk_link_state state = GK_LINK_STATE_STREAMING;
  ASSERT_EQ(gk_device_get_link_state(d, GK_SIDE_LEFT, &state), GK_OK);
  EXPECT_EQ(state, GK_LINK_STATE_RECONNECTING);
  gk_calibration_report report = GK_CALIBRATION_REPORT_INIT;
  EXPECT_EQ(gk_calibration_get_report(d, &report), GK_ERROR_DISCONNECTED) << last_error();

  // The frames the old service sent before it stopped are read before its end is: wait for one
  // newer than the last of them, i.e. one of the new service's.
  ASSERT_EQ(gk_device_get_latest_frame(d, GK_SIDE_LEFT, &f), GK_OK) << last_error();
  ASSERT_TRUE(service_.start("sim://?side=left", false, &why)) << why;
  const uint64_t before = f.index;
  ASSERT_EQ(gk_device_wait_frame(d, GK_SIDE_LEFT, before, 10'000'000'000, &f), GK_OK)
      << last_error();
  EXPECT_GT(f.index, before);  // the count goes on across the restart
  EXPECT_TRUE(links.saw(GK_LINK_STATE_STREAMING) || links.saw(GK_LINK_STATE_CONNECTED));
  EXPECT_TRUE(log_.contains("reconnected to"));
}

TEST_F(ServiceClient, TwoClientsSeeTheSameFramesAndPosesAndEachOthersCalibration) {
  std::string why;
  // The calibration script: the N-pose held from the start, the forward pose at 6.5-9 s.
  ASSERT_TRUE(service_.start("sim://?motion=calibration&side=left", false, &why)) << why;
  // a reads its frames and poses from the shared ring, b from its socket (ring=0): both paths
  // must deliver the same values, bit for bit.
  gk_device *a = open(service_.uri() + "&name=client-a");
  gk_device *b = open(service_.uri() + "&name=client-b&ring=0");
  ASSERT_NE(a, nullptr);
  ASSERT_NE(b, nullptr);
  Seen seen_a, seen_b;
  for (auto [d, s] : {std::pair{a, &seen_a}, std::pair{b, &seen_b}}) {
    ASSERT_EQ(gk_device_set_frame_callback(d, Seen::on_frame, s), GK_OK);
    ASSERT_EQ(gk_device_set_pose_callback(d, Seen::on_pose, s), GK_OK);
    ASSERT_EQ(gk_device_start(d), GK_OK);
  }
  // The wizard on client a.
  ASSERT_EQ(gk_calibration_start(a, GK_CALIBRATION_POSE, 0), GK_OK) << last_error();
  EXPECT_TRUE(log_.wait_for("CALIBRATION_STARTED by client")) << log_.all();
  gk_calibration_status st = GK_CALIBRATION_STATUS_INIT;
  const auto until = std::chrono::steady_clock::now() + 40s;
  do {
    std::this_thread::sleep_for(20ms);
    ASSERT_EQ(gk_calibration_get_status(b, GK_SIDE_LEFT, &st), GK_OK) << last_error();
  } while (st.done == 0 && std::chrono::steady_clock::now() < until);
  ASSERT_EQ(st.done, 1u) << st.reason;
  EXPECT_EQ(st.kind, GK_CALIBRATION_POSE);  // b sees a's run
  gk_calibration_report report = GK_CALIBRATION_REPORT_INIT;
  ASSERT_EQ(gk_calibration_finish(a, &report), GK_OK) << last_error();
  EXPECT_EQ(report.ok, 1u);
  ASSERT_EQ(gk_calibration_get_report(b, &report), GK_OK) << last_error();
  EXPECT_EQ(report.kind, GK_CALIBRATION_POSE);

  gk_hand_pose pose = GK_HAND_POSE_INIT;
  ASSERT_EQ(gk_device_wait_pose(a, GK_SIDE_LEFT, 0, 5'000'000'000, &pose), GK_OK) << last_error();
  ASSERT_EQ(gk_device_wait_pose(b, GK_SIDE_LEFT, 0, 5'000'000'000, &pose), GK_OK) << last_error();

  const std::string store = service_.dir() + "/store";
  std::filesystem::create_directories(store);
  ASSERT_EQ(gk_calibration_save(a, store.c_str()), GK_OK) << last_error();
  EXPECT_FALSE(std::filesystem::is_empty(store));
  const std::string recording = service_.dir() + "/take.gkrec";
  ASSERT_EQ(gk_device_record_start(a, recording.c_str()), GK_OK) << last_error();
  uint64_t last = pose.index;
  for (int i = 0; i < 20; ++i) {
    ASSERT_EQ(gk_device_wait_pose(a, GK_SIDE_LEFT, last, 5'000'000'000, &pose), GK_OK);
    last = pose.index;
  }
  ASSERT_EQ(gk_device_record_stop(a), GK_OK) << last_error();
  EXPECT_GT(std::filesystem::file_size(recording), 1000u);
  for (gk_device *d : {a, b}) ASSERT_EQ(gk_device_stop(d), GK_OK);

  // b learnt of what a did, through the service's EVENTs (logged by the library); a, which did
  // it, was not told: one line each.
  EXPECT_TRUE(log_.wait_for("RECORDING_STOPPED by client")) << log_.all();
  for (const char *kind : {"CALIBRATION_STARTED", "CALIBRATION_FINISHED", "CALIBRATION_SAVED",
                           "RECORDING_STARTED", "RECORDING_STOPPED"}) {
    EXPECT_EQ(log_.count(std::string(kind) + " by client"), 1u) << kind << "\n" << log_.all();
  }

  // Bit for bit: every frame and pose both saw, all of their bytes but the index (each client
  // counts from its own start: the two differ by one constant).
  std::lock_guard la(seen_a.mutex), lb(seen_b.mutex);
  std::size_t frames_compared = 0, poses_compared = 0;
  std::optional<std::int64_t> frame_offset;
  for (const auto &[key, fa] : seen_a.frames) {
    const auto it = seen_b.frames.find(key);
    if (it == seen_b.frames.end()) continue;
    gk_frame fb = it->second;
    const auto offset = static_cast<std::int64_t>(fa.index) - static_cast<std::int64_t>(fb.index);
    if (!frame_offset) frame_offset = offset;
    EXPECT_EQ(offset, *frame_offset);
    fb.index = fa.index;
    EXPECT_EQ(std::memcmp(&fa, &fb, sizeof fa), 0) << "frame at " << key.second << " us";
    ++frames_compared;
  }
  for (const auto &[key, pa] : seen_a.poses) {
    const auto it = seen_b.poses.find(key);
    if (it == seen_b.poses.end()) continue;
    gk_hand_pose pb = it->second;
    EXPECT_EQ(static_cast<std::int64_t>(pa.index) - static_cast<std::int64_t>(pb.index),
              *frame_offset);
    pb.index = pa.index;
    EXPECT_EQ(std::memcmp(&pa, &pb, sizeof pa), 0) << "pose at " << key.second << " us";
    ++poses_compared;
  }
  EXPECT_GT(frames_compared, 300u);
  EXPECT_GT(poses_compared, 15u);
}

}  // namespace

namespace {

// A message as a 1.0 peer writes it: minor 0, without the fields minor 1 appended (@p cut bytes),
// CRC-32C and COBS framing as docs/service-protocol.md says.
std::vector<std::uint8_t> minor_zero_wire(const gk_svc_message &m, std::size_t cut) {
  std::vector<std::uint8_t> packet(GK_SVC_MAX_PACKET_BYTES);
  std::size_t len = 0;
  EXPECT_EQ(gk_svc_serialize(packet.data(), packet.size(), &len, &m), GK_SVC_OK);
  packet.resize(len - cut);
  packet[1] = 0;
  const std::uint32_t crc = gk_proto_crc32c(0, packet.data(), packet.size());
  for (int i = 0; i < 4; ++i) packet.push_back(static_cast<std::uint8_t>(crc >> (8 * i)));
  std::vector<std::uint8_t> wire(packet.size() + packet.size() / 254 + 8);
  std::size_t n = 0;
  gk_proto_cobs_encode(wire.data() + 1, wire.size() - 2, &n, packet.data(), packet.size());
  wire[0] = 0;
  wire[1 + n] = 0;
  wire.resize(n + 2);
  return wire;
}

// A service of @p minor that grants the ring and sends its descriptor alone with the WELCOME (as
// a 1.2 service does; at minor 3 the waiter page is missing), then writes frames of the left
// side into the ring every 5 ms, waking after each (a 1.2 writer's wake), until @p done.
void serve_ring_without_a_waiter_page(int listener, std::uint8_t minor, std::atomic<bool> &done) {
  int fd = ::accept(listener, nullptr, nullptr);
  if (fd < 0) return;
  auto decoder = std::make_unique<gk_svc_decoder>();
  gk_svc_decoder_init(decoder.get(), GK_SVC_ROLE_SERVICE);
  auto m = std::make_unique<gk_svc_message>();
  std::uint8_t buffer[4096];
  bool greeted = false;
  while (!greeted) {
    ssize_t n = ::recv(fd, buffer, sizeof buffer, 0);
    if (n <= 0) break;
    const std::uint8_t *p = buffer;
    std::size_t left = static_cast<std::size_t>(n);
    while (!greeted &&
           gk_svc_decoder_next(decoder.get(), &p, &left, m.get(), nullptr) == GK_SVC_NEXT_MESSAGE) {
      greeted = m->type == GK_SVC_MSG_HELLO;
    }
  }
  constexpr std::uint32_t kData = GK_SVC_RING_MIN_DATA;
  const std::size_t ring_len = gk_svc_ring_size(kData);
  const int ring_fd = ::memfd_create("fake-ring", MFD_CLOEXEC | MFD_ALLOW_SEALING);
  void *mem = MAP_FAILED;
  gk_svc_ring_writer writer{};
  if (ring_fd < 0 || ::ftruncate(ring_fd, static_cast<off_t>(ring_len)) != 0 ||
      (mem = ::mmap(nullptr, ring_len, PROT_READ | PROT_WRITE, MAP_SHARED, ring_fd, 0)) ==
          MAP_FAILED ||
      gk_svc_ring_init(&writer, mem, ring_len, kData) != GK_SVC_OK ||
      ::fcntl(ring_fd, F_ADD_SEALS, F_SEAL_SHRINK | F_SEAL_GROW) != 0) {
    ADD_FAILURE() << "the fake ring: " << std::strerror(errno);
    ::close(fd);
    return;
  }
  auto w = std::make_unique<gk_svc_message>();
  w->type = GK_SVC_MSG_WELCOME;
  w->body.welcome.client_id = 7;
  w->body.welcome.wants = GK_SVC_WANT_ALL;
  w->body.welcome.sides = GK_SVC_SIDES_ALL;
  w->body.welcome.caps = GK_SVC_CAP_RING;
  std::strcpy(w->body.welcome.service_name, "glovekitd 0.12.2");
  std::strcpy(w->body.welcome.device_uri, "sim://");
  w->body.welcome.side[0].present = 1;
  w->body.welcome.side[0].link_state = GK_LINK_STATE_STREAMING;
  w->body.welcome.side[0].glove_info = GK_GLOVE_INFO_INIT;
  w->body.welcome.side[0].glove_info.side = GK_SIDE_LEFT;
  w->body.welcome.side[1].glove_info.side = GK_SIDE_RIGHT;
  std::vector<std::uint8_t> bytes(GK_SVC_MAX_FRAME_BYTES);
  std::size_t len = 0;
  EXPECT_EQ(gk_svc_encode_as(bytes.data(), bytes.size(), &len, w.get(), minor), GK_SVC_OK);
  iovec iov{bytes.data(), len};
  alignas(cmsghdr) char control[CMSG_SPACE(sizeof(int))] = {};
  msghdr msg{};
  msg.msg_iov = &iov;
  msg.msg_iovlen = 1;
  msg.msg_control = control;
  msg.msg_controllen = sizeof control;
  cmsghdr *cm = CMSG_FIRSTHDR(&msg);
  cm->cmsg_level = SOL_SOCKET;
  cm->cmsg_type = SCM_RIGHTS;
  cm->cmsg_len = CMSG_LEN(sizeof(int));
  std::memcpy(CMSG_DATA(cm), &ring_fd, sizeof(int));
  EXPECT_GT(::sendmsg(fd, &msg, MSG_NOSIGNAL), 0);
  gk_frame frame = GK_FRAME_INIT;
  frame.side = GK_SIDE_LEFT;
  for (std::uint64_t i = 1; !done && i < 2000; ++i) {
    frame.index = i;
    frame.device_time_us = static_cast<std::int64_t>(i) * 10000;
    EXPECT_EQ(gk_svc_encode_frame(bytes.data(), bytes.size(), &len, &frame), GK_SVC_OK);
    EXPECT_EQ(gk_svc_ring_write(&writer, 0, GK_SVC_STREAM_FRAMES, i, bytes.data(), len), GK_SVC_OK);
    gk_svc_ring_wake(&writer);
    std::this_thread::sleep_for(5ms);
  }
  ::munmap(mem, ring_len);
  ::close(ring_fd);
  ::close(fd);
}

TEST_F(ServiceClient, ARingWithoutAWaiterPageIsReadFromAOneTwoServiceRefusedFromAOneThree) {
  // 1.3 client, 1.2 service: the WELCOME (minor 2) brings the ring alone; the client reads it
  // and announces nothing (the 1.2 service wakes after every record). A WELCOME of minor 3 that
  // grants the ring without its waiter page would leave the reader to its backstop: refused,
  // naming what is missing.
  for (std::uint8_t minor : {std::uint8_t{2}, std::uint8_t{3}}) {
    const std::string dir = service_.runtime_dir() + "/ring" + std::to_string(minor);
    std::filesystem::create_directories(dir);
    const std::string path = dir + "/old.sock";
    int listener = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
    ASSERT_GE(listener, 0);
    sockaddr_un addr{};
    addr.sun_family = AF_UNIX;
    std::strncpy(addr.sun_path, path.c_str(), sizeof addr.sun_path - 1);
    ASSERT_EQ(::bind(listener, reinterpret_cast<sockaddr *>(&addr), sizeof addr), 0);
    ASSERT_EQ(::listen(listener, 1), 0);
    std::atomic<bool> done{false};
    std::thread old_service(
        [&, minor] { serve_ring_without_a_waiter_page(listener, minor, done); });
    const std::string uri = "service://?socket=" + path;
    if (minor == 2) {
      gk_device *d = open(uri);
      ASSERT_NE(d, nullptr) << last_error();
      ASSERT_EQ(gk_device_start(d), GK_OK);
      gk_frame frame = GK_FRAME_INIT;
      std::uint64_t last = 0;
      for (int i = 0; i < 20; ++i) {
        ASSERT_EQ(gk_device_wait_frame(d, GK_SIDE_LEFT, last, 5'000'000'000, &frame), GK_OK)
            << last_error();
        EXPECT_EQ(frame.index, last + 1);
        last = frame.index;
      }
    } else {
      gk_device *d = nullptr;
      EXPECT_NE(gk_device_open(&d, uri.c_str()), GK_OK);
      EXPECT_EQ(d, nullptr);
      EXPECT_NE(last_error().find("sent no waiter page"), std::string::npos) << last_error();
    }
    done = true;
    for (gk_device *open_device : devices_) gk_device_close(open_device);
    devices_.clear();
    old_service.join();
    ::close(listener);
  }
}

}  // namespace

// A service of protocol 1.0 (no caps in its WELCOME, no ring): this client asks for the ring,
// is not granted it, and streams over the socket as before.
TEST_F(ServiceClient, AServiceOfMinorOneIsHeardWithoutTheRingHead) {
  // GloveKit 0.12.0's service speaks 1.1: its LINK_STATE ends with the text (ring_head is minor
  // 2's). The client takes it as it is, no ordering with the ring, and stays connected.
  const std::string dir = service_.runtime_dir() + "/v11";
  std::filesystem::create_directories(dir);
  const std::string path = dir + "/v11.sock";
  int listener = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
  ASSERT_GE(listener, 0);
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  std::strncpy(addr.sun_path, path.c_str(), sizeof addr.sun_path - 1);
  ASSERT_EQ(::bind(listener, reinterpret_cast<sockaddr *>(&addr), sizeof addr), 0);
  ASSERT_EQ(::listen(listener, 1), 0);
  std::atomic<bool> done{false};
  std::thread old_service([&] {
    int fd = ::accept(listener, nullptr, nullptr);
    if (fd < 0) return;
    auto decoder = std::make_unique<gk_svc_decoder>();
    gk_svc_decoder_init(decoder.get(), GK_SVC_ROLE_SERVICE);
    auto m = std::make_unique<gk_svc_message>();
    std::uint8_t buffer[4096];
    bool greeted = false;
    while (!greeted) {
      ssize_t n = ::recv(fd, buffer, sizeof buffer, 0);
      if (n <= 0) break;
      const std::uint8_t *p = buffer;
      std::size_t left = static_cast<std::size_t>(n);
      while (!greeted && gk_svc_decoder_next(decoder.get(), &p, &left, m.get(), nullptr) ==
                             GK_SVC_NEXT_MESSAGE) {
        greeted = m->type == GK_SVC_MSG_HELLO;
      }
    }
    std::vector<std::uint8_t> bytes(GK_SVC_MAX_FRAME_BYTES);
    std::size_t len = 0;
    auto send_v11 = [&](const gk_svc_message &message) {
      return gk_svc_encode_as(bytes.data(), bytes.size(), &len, &message, 1) == GK_SVC_OK &&
             ::send(fd, bytes.data(), len, MSG_NOSIGNAL) > 0;
    };
    auto w = std::make_unique<gk_svc_message>();
    w->type = GK_SVC_MSG_WELCOME;
    w->body.welcome.client_id = 7;
    w->body.welcome.wants = GK_SVC_WANT_ALL;
    w->body.welcome.sides = GK_SVC_SIDES_ALL;
    std::strcpy(w->body.welcome.service_name, "glovekitd 0.12.0");
    std::strcpy(w->body.welcome.device_uri, "sim://");
    w->body.welcome.side[0].present = 1;
    w->body.welcome.side[0].link_state = GK_LINK_STATE_STREAMING;
    w->body.welcome.side[0].glove_info = GK_GLOVE_INFO_INIT;
    w->body.welcome.side[0].glove_info.side = GK_SIDE_LEFT;
    w->body.welcome.side[1].glove_info.side = GK_SIDE_RIGHT;
    send_v11(*w);  // caps 0: no ring
    auto f = std::make_unique<gk_svc_message>();
    f->type = GK_SVC_MSG_FRAME;
    f->body.frame = GK_FRAME_INIT;
    f->body.frame.side = GK_SIDE_LEFT;
    auto l = std::make_unique<gk_svc_message>();
    l->type = GK_SVC_MSG_LINK_STATE;
    l->body.link_state.side = GK_SIDE_LEFT;
    l->body.link_state.state = GK_LINK_STATE_ENDED;
    std::strcpy(l->body.link_state.text, "the recording ended");
    for (std::uint64_t i = 1; !done && i < 2000; ++i) {
      f->body.frame.index = i;
      f->body.frame.device_time_us = static_cast<std::int64_t>(i) * 10000;
      if (!send_v11(*f)) break;
      if (i == 30 && !send_v11(*l)) break;
      std::this_thread::sleep_for(5ms);
    }
    ::close(fd);
  });
  gk_device *d = open("service://?socket=" + path);
  ASSERT_NE(d, nullptr);
  LinkLog links;
  ASSERT_EQ(gk_device_set_link_callback(d, LinkLog::on_link, &links), GK_OK);
  ASSERT_EQ(gk_device_start(d), GK_OK);
  const auto until = std::chrono::steady_clock::now() + 5s;
  while (!links.saw(GK_LINK_STATE_ENDED) && std::chrono::steady_clock::now() < until) {
    std::this_thread::sleep_for(5ms);
  }
  EXPECT_TRUE(links.saw(GK_LINK_STATE_ENDED)) << last_error();
  EXPECT_FALSE(links.saw(GK_LINK_STATE_DISCONNECTED));  // nothing refused: the same connection
  EXPECT_FALSE(links.saw(GK_LINK_STATE_RECONNECTING));
  done = true;
  gk_device_close(d);
  devices_.clear();
  old_service.join();
  ::close(listener);
}

TEST_F(ServiceClient, AServiceOfMinorZeroServesThisClientOverTheSocket) {
  const std::string dir = service_.runtime_dir() + "/old";
  std::filesystem::create_directories(dir);
  const std::string path = dir + "/old.sock";
  int listener = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
  ASSERT_GE(listener, 0);
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  std::strncpy(addr.sun_path, path.c_str(), sizeof addr.sun_path - 1);
  ASSERT_EQ(::bind(listener, reinterpret_cast<sockaddr *>(&addr), sizeof addr), 0);
  ASSERT_EQ(::listen(listener, 1), 0);
  std::atomic<std::uint32_t> hello_caps{0xFFFFFFFFu};
  std::atomic<bool> done{false};
  std::thread old_service([&] {
    int fd = ::accept(listener, nullptr, nullptr);
    if (fd < 0) return;
    auto decoder = std::make_unique<gk_svc_decoder>();
    gk_svc_decoder_init(decoder.get(), GK_SVC_ROLE_SERVICE);
    auto m = std::make_unique<gk_svc_message>();
    std::uint8_t buffer[4096];
    bool greeted = false;
    while (!greeted) {
      ssize_t n = ::recv(fd, buffer, sizeof buffer, 0);
      if (n <= 0) break;
      const std::uint8_t *p = buffer;
      std::size_t left = static_cast<std::size_t>(n);
      while (!greeted && gk_svc_decoder_next(decoder.get(), &p, &left, m.get(), nullptr) ==
                             GK_SVC_NEXT_MESSAGE) {
        greeted = m->type == GK_SVC_MSG_HELLO;
        if (greeted) hello_caps = m->body.hello.caps;
      }
    }
    auto w = std::make_unique<gk_svc_message>();
    w->type = GK_SVC_MSG_WELCOME;
    w->body.welcome.client_id = 7;
    w->body.welcome.wants = GK_SVC_WANT_ALL;
    w->body.welcome.sides = GK_SVC_SIDES_ALL;
    std::strcpy(w->body.welcome.service_name, "glovekitd 0.11.0");
    std::strcpy(w->body.welcome.device_uri, "sim://");
    w->body.welcome.side[0].present = 1;
    w->body.welcome.side[0].link_state = GK_LINK_STATE_STREAMING;
    w->body.welcome.side[0].glove_info = GK_GLOVE_INFO_INIT;
    w->body.welcome.side[0].glove_info.side = GK_SIDE_LEFT;
    w->body.welcome.side[1].glove_info.side = GK_SIDE_RIGHT;
    auto bytes = minor_zero_wire(*w, 4);  // no caps
    ::send(fd, bytes.data(), bytes.size(), MSG_NOSIGNAL);
    auto f = std::make_unique<gk_svc_message>();
    f->type = GK_SVC_MSG_FRAME;
    f->body.frame = GK_FRAME_INIT;
    f->body.frame.side = GK_SIDE_LEFT;
    for (std::uint64_t i = 1; !done && i < 2000; ++i) {
      f->body.frame.index = i;
      f->body.frame.device_time_us = static_cast<std::int64_t>(i) * 10000;
      bytes = minor_zero_wire(*f, 0);
      if (::send(fd, bytes.data(), bytes.size(), MSG_NOSIGNAL) <= 0) break;
      std::this_thread::sleep_for(5ms);
    }
    ::close(fd);
  });
  gk_device *d = open("service://?socket=" + path);
  ASSERT_NE(d, nullptr);
  EXPECT_EQ(hello_caps.load(), static_cast<std::uint32_t>(GK_SVC_CAP_RING));  // it asked
  ASSERT_EQ(gk_device_start(d), GK_OK);
  gk_frame frame = GK_FRAME_INIT;
  std::uint64_t last = 0;
  for (int i = 0; i < 20; ++i) {
    ASSERT_EQ(gk_device_wait_frame(d, GK_SIDE_LEFT, last, 5'000'000'000, &frame), GK_OK)
        << last_error();
    last = frame.index;
  }
  EXPECT_GE(last, 20u);
  done = true;
  gk_device_close(d);
  devices_.clear();
  old_service.join();
  ::close(listener);
}
