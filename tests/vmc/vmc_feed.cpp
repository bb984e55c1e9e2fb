// SPDX-License-Identifier: Apache-2.0
// The VMC judge's feed (tests/vmc/vmc_judge.py): streams a device through its pose calibration,
// sends every pose to the targets with gk::vmc::Sender and writes each pose it sent, so that the
// judge can compute the expected bones itself. Public C API only, like any tool.
//
//   gk_vmc_feed --uri URI --target HOST:PORT [--target ...] --poses N [--rate HZ] --out FILE
//
// --poses N: stop when every side has sent N poses. --rate HZ: at most HZ poses per second per
// side (the callback sleeps; on `sim://?realtime=0` that paces the simulator, which is read as
// fast as its reader goes); 0: no pacing. FILE: one line per pose sent (format in write_poses()).
// stdout: the time of one send() (p50, p99, max, us), then one line per target with what the
// sender counted. Exit 0, or 1 with a message.
#include <glovekit/glovekit.h>

#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "util/files.hpp"
#include "vmc/vmc_sender.hpp"

namespace {

struct Sent {
  gk_hand_pose pose;
  float t_s;  // the /VMC/Ext/T value the sender put in its bundles
};

struct Feed {
  gk::vmc::Sender *sender = nullptr;
  uint64_t wanted = 0;
  int64_t period_ns = 0;
  std::mutex mutex;
  std::condition_variable done;
  std::vector<Sent> sent;
  std::vector<int64_t> send_ns;  // how long each send() took: bones, bundles, every target
  uint64_t count[2] = {0, 0};
  int64_t next_ns[2] = {0, 0};
  bool present[2] = {false, false};

  bool finished() const {
    for (int s = 0; s < 2; ++s) {
      if (present[s] && count[s] < wanted) return false;
    }
    return true;
  }
};

void on_pose(gk_device * /*device*/, const gk_hand_pose *pose, void *payload) {
  auto *feed = static_cast<Feed *>(payload);
  const int s = pose->side == GK_SIDE_RIGHT ? 1 : 0;
  {
    std::lock_guard<std::mutex> lock(feed->mutex);
    if (feed->count[s] >= feed->wanted) return;  // this side is done; the other one runs on
    feed->count[s] += 1;
    feed->sent.push_back({*pose, feed->sender->time_s(pose->t_ns)});
  }
  const int64_t start_ns = gk_now_ns();
  feed->sender->send(*pose);
  const int64_t took_ns = gk_now_ns() - start_ns;
  {
    std::lock_guard<std::mutex> lock(feed->mutex);
    feed->send_ns.push_back(took_ns);
    if (feed->finished()) feed->done.notify_all();
  }
  if (feed->period_ns > 0) {
    // Pace this side: a receiver reads at a finite rate, and UDP drops what overflows its buffer.
    const int64_t now = gk_now_ns();
    int64_t &next = feed->next_ns[s];
    next = next == 0 ? now + feed->period_ns : std::max(next + feed->period_ns, now);
    std::this_thread::sleep_for(std::chrono::nanoseconds(next - now));
  }
}

/// One line per pose: `side t_s index` then for each of the GK_JOINT_COUNT joints `valid px py pz
/// qw qx qy qz`, every float with 9 significant digits (the exact float back).
bool write_poses(const std::string &path, const std::vector<Sent> &sent) {
  std::string text;
  char buf[160];
  for (const Sent &s : sent) {
    std::snprintf(buf, sizeof buf, "%s %.9g %llu", s.pose.side == GK_SIDE_RIGHT ? "right" : "left",
                  static_cast<double>(s.t_s), static_cast<unsigned long long>(s.pose.index));
    text += buf;
    for (const gk_joint_pose &j : s.pose.joints) {
      std::snprintf(buf, sizeof buf, " %u %.9g %.9g %.9g %.9g %.9g %.9g %.9g", j.valid,
                    static_cast<double>(j.position_m[0]), static_cast<double>(j.position_m[1]),
                    static_cast<double>(j.position_m[2]), static_cast<double>(j.orientation[0]),
                    static_cast<double>(j.orientation[1]), static_cast<double>(j.orientation[2]),
                    static_cast<double>(j.orientation[3]));
      text += buf;
    }
    text += "\n";
  }
  // The project's one file writer (docs/conventions.md "How GloveKit reads and writes files").
  return !gk::files::write_file(path, text, gk::files::FileMode::Shared).has_value();
}

int fail(const std::string &what) {
  std::fprintf(stderr, "gk_vmc_feed: %s\n", what.c_str());
  return 1;
}

}  // namespace

int main(int argc, char **argv) {
  std::string uri;
  std::string out;
  std::vector<std::string> targets;
  uint64_t poses = 0;
  double rate_hz = 0;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (i + 1 >= argc) return fail("missing value after " + a);
    const char *v = argv[++i];
    if (a == "--uri") {
      uri = v;
    } else if (a == "--target") {
      targets.emplace_back(v);
    } else if (a == "--poses") {
      poses = std::strtoull(v, nullptr, 10);
    } else if (a == "--rate") {
      rate_hz = std::strtod(v, nullptr);
    } else if (a == "--out") {
      out = v;
    } else {
      return fail("unknown option " + a);
    }
  }
  if (uri.empty() || out.empty() || poses == 0) {
    return fail("usage: --uri URI --target HOST:PORT... --poses N [--rate HZ] --out FILE");
  }
  std::string error;
  std::unique_ptr<gk::vmc::Sender> sender = gk::vmc::Sender::create(targets, &error);
  if (!sender) return fail(error);

  if (gk_init(nullptr) != GK_OK) return fail(gk_last_error_message());
  gk_device *device = nullptr;
  if (gk_device_open(&device, uri.c_str()) != GK_OK) return fail(gk_last_error_message());
  Feed feed;
  feed.sender = sender.get();
  feed.wanted = poses;
  feed.period_ns = rate_hz > 0 ? static_cast<int64_t>(1e9 / rate_hz) : 0;
  feed.present[0] = gk_device_has_side(device, GK_SIDE_LEFT) != 0;
  feed.present[1] = gk_device_has_side(device, GK_SIDE_RIGHT) != 0;
  bool ok =
      gk_device_set_pose_callback(device, on_pose, &feed) == GK_OK &&
      gk_calibration_start(device, GK_CALIBRATION_POSE, GK_CALIBRATION_FLAG_AUTO_FINISH) == GK_OK &&
      gk_device_start(device) == GK_OK;
  if (!ok) return fail(gk_last_error_message());
  {
    std::unique_lock<std::mutex> lock(feed.mutex);
    // Long enough for the calibration poses and N poses at the slowest rate used here, and
    // short of ctest's timeout, so that a run that does not finish says why.
    ok = feed.done.wait_for(lock, std::chrono::seconds(100), [&] { return feed.finished(); });
  }
  std::string why;
  if (!ok) {
    for (gk_side side : {GK_SIDE_LEFT, GK_SIDE_RIGHT}) {
      if (!gk_device_has_side(device, side)) continue;
      gk_calibration_status st{};
      st.struct_size = sizeof st;
      gk_calibration_get_status(device, side, &st);
      gk_link_state link = GK_LINK_STATE_STREAMING;
      gk_device_get_link_state(device, side, &link);
      std::lock_guard<std::mutex> lock(feed.mutex);
      why += std::string(side == GK_SIDE_RIGHT ? " right" : " left") + ": " +
             std::to_string(feed.count[side == GK_SIDE_RIGHT ? 1 : 0]) + " poses, calibration " +
             (st.done != 0 ? "done" : "not done") + " (" + st.reason + "), link " +
             gk_link_state_string(link) + ";";
    }
  }
  gk_device_stop(device);
  gk_device_set_pose_callback(device, nullptr, nullptr);
  gk_device_close(device);
  gk_shutdown();
  if (!ok) return fail("timed out before every side sent the poses asked for:" + why);
  if (!write_poses(out, feed.sent)) return fail("cannot write " + out);
  std::vector<int64_t> ns = feed.send_ns;
  std::sort(ns.begin(), ns.end());
  auto at = [&](double q) {
    return static_cast<double>(ns[static_cast<size_t>(q * static_cast<double>(ns.size() - 1))]) *
           1e-3;
  };
  if (!ns.empty()) {
    std::printf("send_us p50 %.1f p99 %.1f max %.1f\n", at(0.5), at(0.99), at(1.0));
  }
  for (const gk::vmc::TargetStats &t : sender->stats()) {
    std::printf("target %s poses %llu bundles %llu messages %llu failures %llu\n", t.target.c_str(),
                static_cast<unsigned long long>(sender->poses()),
                static_cast<unsigned long long>(t.bundles_sent),
                static_cast<unsigned long long>(t.messages_sent),
                static_cast<unsigned long long>(t.send_failures));
  }
  return 0;
}
