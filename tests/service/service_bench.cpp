// SPDX-License-Identifier: Apache-2.0
// gk_service_bench: glovekitd's figures against issue 22's targets (docs/service.md "Figures").
// Prints, from one run on sim:// (raw frames, 100 Hz per side, realistic sensor errors):
//  1. 10 local clients: frames lost, added latency p50/p99 (client's gk_now_ns() on decoding a
//     FRAME minus the frame's received_ns, both the host clock), against the in-process engine's
//     own (frame callback's gk_now_ns() minus received_ns);
//  2. the service's CPU per frame (its /proc/PID/stat utime+stime over the window) against the
//     in-process engine's (getrusage(RUSAGE_SELF) of a process that only opens sim:// and counts
//     frames, over the same window), with 1 and with 10 clients;
//  3. one client of the 10 stalled for 5 s: what the others lost, the stalled one's GAP count and
//     whether it resumed.
// Usage: gk_service_bench [--glovekitd PATH] [--seconds S]
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "service/service_harness.hpp"

namespace {

using gk::test::ServiceProcess;
using gk::test::TestClient;

double cpu_s_of(pid_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/stat");
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  size_t close = text.rfind(')');  // the command name may hold spaces
  if (close == std::string::npos) return 0;
  std::vector<std::string> fields;
  size_t pos = close + 2;
  while (pos < text.size()) {
    size_t end = text.find(' ', pos);
    if (end == std::string::npos) end = text.size();
    fields.push_back(text.substr(pos, end - pos));
    pos = end + 1;
  }
  // fields[0] is field 3 (state); utime is field 14, stime 15.
  if (fields.size() < 13) return 0;
  double ticks = std::stod(fields[11]) + std::stod(fields[12]);
  return ticks / static_cast<double>(sysconf(_SC_CLK_TCK));
}

double percentile(std::vector<int64_t> v, double p) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  size_t i =
      std::min(v.size() - 1, static_cast<size_t>(p * static_cast<double>(v.size() - 1) + 0.5));
  return static_cast<double>(v[i]);
}

struct ClientResult {
  uint64_t frames = 0;
  uint64_t lost_untold = 0;  // index jumps not announced by a GAP
  uint64_t gap_dropped = 0;  // frames announced as dropped
  uint64_t after_stall = 0;  // frames received after the stall ended
  std::vector<int64_t> latency_ns;
};

// Reads frames for [start, end) of the host clock; a stalled client sleeps [stall_from, stall_to).
void run_client(TestClient &c, int64_t start_ns, int64_t end_ns, int64_t stall_from,
                int64_t stall_to, ClientResult *out) {
  auto m = std::make_unique<gk_svc_message>();
  uint64_t last[2] = {0, 0}, announced[2] = {0, 0};
  out->latency_ns.reserve(4096);
  for (;;) {
    int64_t now = gk_now_ns();
    if (now >= end_ns) break;
    if (now >= stall_from && now < stall_to) {
      std::this_thread::sleep_for(std::chrono::nanoseconds(stall_to - now));
      continue;
    }
    if (!c.next(m.get(), 0.2)) continue;
    int64_t received = gk_now_ns();
    if (m->type == GK_SVC_MSG_GAP && m->body.gap.stream == GK_SVC_STREAM_FRAMES) {
      announced[m->body.gap.side] += m->body.gap.dropped;
      out->gap_dropped += m->body.gap.dropped;
      continue;
    }
    if (m->type != GK_SVC_MSG_FRAME) continue;
    const gk_frame &f = m->body.frame;
    int s = f.side;
    if (last[s] != 0 && f.index > last[s] + 1 + announced[s])
      out->lost_untold += f.index - last[s] - 1 - announced[s];
    last[s] = f.index;
    announced[s] = 0;
    if (received < start_ns) continue;
    ++out->frames;
    if (stall_to > 0 && received >= stall_to) ++out->after_stall;
    out->latency_ns.push_back(received - f.received_ns);
  }
}

struct Window {
  double cpu_s = 0;
  uint64_t frames = 0;  // both sides, as produced by the device (client 0's count)
  std::vector<ClientResult> clients;
};

Window serve(const std::string &glovekitd, int n_clients, double seconds, double stall_s) {
  Window w;
  ServiceProcess service(glovekitd, {"--device", "sim://", "--log-level", "warning"});
  if (!service.ready()) {
    std::fprintf(stderr, "glovekitd did not start:\n%s\n", service.log().c_str());
    std::exit(1);
  }
  std::vector<std::unique_ptr<TestClient>> clients;
  for (int i = 0; i < n_clients; ++i) {
    auto c = TestClient::connect_unix(service.socket_path());
    if (!c || !c->hello(GK_SVC_WANT_FRAMES, GK_SVC_SIDES_ALL, nullptr, "bench")) {
      std::fprintf(stderr, "client %d refused: %s\n", i, c ? c->refused.text : "no connection");
      std::exit(1);
    }
    clients.push_back(std::move(c));
  }
  w.clients.resize(clients.size());
  int64_t start = gk_now_ns() + 500'000'000;  // warm-up: queues and caches settle
  int64_t end = start + static_cast<int64_t>(seconds * 1e9);
  int64_t stall_from = stall_s > 0 ? start + 1'000'000'000 : 0;
  int64_t stall_to = stall_s > 0 ? stall_from + static_cast<int64_t>(stall_s * 1e9) : 0;
  std::vector<std::thread> threads;
  for (size_t i = 0; i < clients.size(); ++i) {
    bool stalls = stall_s > 0 && i == clients.size() - 1;
    threads.emplace_back(run_client, std::ref(*clients[i]), start, end, stalls ? stall_from : 0,
                         stalls ? stall_to : 0, &w.clients[i]);
  }
  while (gk_now_ns() < start) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  double cpu0 = cpu_s_of(service.pid());
  while (gk_now_ns() < end) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  double cpu1 = cpu_s_of(service.pid());
  for (auto &t : threads) t.join();
  w.cpu_s = cpu1 - cpu0;
  w.frames = w.clients[0].frames;
  return w;
}

struct InProcess {
  double cpu_s = 0;
  uint64_t frames = 0;
  double p50_ns = 0, p99_ns = 0;
};

std::atomic<uint64_t> g_frames{0};
std::mutex g_latency_mu;
std::vector<int64_t> g_latency;
std::atomic<bool> g_measuring{false};

void count_frame(gk_device *, const gk_frame *frame, void *) {
  if (!g_measuring.load(std::memory_order_relaxed)) return;
  int64_t now = gk_now_ns();
  g_frames.fetch_add(1, std::memory_order_relaxed);
  std::lock_guard<std::mutex> lock(g_latency_mu);
  g_latency.push_back(now - frame->received_ns);
}

// The engine alone, in its own process (its getrusage is then its own): sim:// opened through the
// public API, a frame callback that only counts.
InProcess in_process(double seconds) {
  int fds[2];
  if (::pipe(fds) != 0) std::exit(1);
  pid_t pid = ::fork();
  if (pid == 0) {
    ::close(fds[0]);
    gk_init(nullptr);
    gk_device *device = nullptr;
    if (gk_device_open(&device, "sim://") != GK_OK) ::_exit(1);
    gk_device_set_frame_callback(device, count_frame, nullptr);
    gk_device_start(device);
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
    rusage r0{}, r1{};
    getrusage(RUSAGE_SELF, &r0);
    g_measuring = true;
    std::this_thread::sleep_for(std::chrono::nanoseconds(static_cast<int64_t>(seconds * 1e9)));
    g_measuring = false;
    getrusage(RUSAGE_SELF, &r1);
    auto sec = [](const timeval &t) {
      return static_cast<double>(t.tv_sec) + static_cast<double>(t.tv_usec) * 1e-6;
    };
    InProcess out;
    out.cpu_s = sec(r1.ru_utime) + sec(r1.ru_stime) - sec(r0.ru_utime) - sec(r0.ru_stime);
    out.frames = g_frames.load();
    {
      std::lock_guard<std::mutex> lock(g_latency_mu);
      out.p50_ns = percentile(g_latency, 0.5);
      out.p99_ns = percentile(g_latency, 0.99);
    }
    ssize_t n = ::write(fds[1], &out, sizeof out);
    (void)n;
    gk_device_close(device);
    gk_shutdown();
    ::_exit(0);
  }
  ::close(fds[1]);
  InProcess out;
  if (::read(fds[0], &out, sizeof out) != static_cast<ssize_t>(sizeof out)) std::exit(1);
  ::close(fds[0]);
  int status = 0;
  ::waitpid(pid, &status, 0);
  return out;
}

}  // namespace

int main(int argc, char **argv) {
  std::string glovekitd = GK_GLOVEKITD_PATH;
  double seconds = 10.0;
  for (int i = 1; i + 1 < argc; i += 2) {
    if (std::strcmp(argv[i], "--glovekitd") == 0)
      glovekitd = argv[i + 1];
    else if (std::strcmp(argv[i], "--seconds") == 0)
      seconds = std::atof(argv[i + 1]);
    else {
      std::fprintf(stderr, "usage: %s [--glovekitd PATH] [--seconds S]\n", argv[0]);
      return 2;
    }
  }
  std::printf("glovekitd bench: sim:// (raw, 2 sides x 100 Hz, sensor errors), %.0f s windows\n",
              seconds);
  InProcess engine = in_process(seconds);
  double engine_us = engine.cpu_s * 1e6 / static_cast<double>(std::max<uint64_t>(engine.frames, 1));
  std::printf(
      "in-process engine: %llu frames, CPU %.1f us/frame, callback latency p50 %.0f us "
      "p99 %.0f us\n",
      static_cast<unsigned long long>(engine.frames), engine_us, engine.p50_ns / 1e3,
      engine.p99_ns / 1e3);

  for (int n : {1, 10}) {
    Window w = serve(glovekitd, n, seconds, 0);
    std::vector<int64_t> all;
    uint64_t lost = 0, told = 0;
    for (auto &c : w.clients) {
      all.insert(all.end(), c.latency_ns.begin(), c.latency_ns.end());
      lost += c.lost_untold;
      told += c.gap_dropped;
    }
    double service_us = w.cpu_s * 1e6 / static_cast<double>(std::max<uint64_t>(w.frames, 1));
    double p50 = percentile(all, 0.5), p99 = percentile(all, 0.99);
    std::printf(
        "%2d clients: %llu frames each (client 0), lost %llu (+%llu told by GAP); "
        "receive latency p50 %.0f us p99 %.0f us, added over the engine's p50 %.0f us "
        "p99 %.0f us; service CPU %.1f us/frame = %.2fx the engine's\n",
        n, static_cast<unsigned long long>(w.frames), static_cast<unsigned long long>(lost),
        static_cast<unsigned long long>(told), p50 / 1e3, p99 / 1e3, (p50 - engine.p50_ns) / 1e3,
        (p99 - engine.p99_ns) / 1e3, service_us, service_us / engine_us);
  }

  Window stalled = serve(glovekitd, 10, std::max(seconds, 8.0), 5.0);
  uint64_t others_lost = 0, others_told = 0;
  for (size_t i = 0; i + 1 < stalled.clients.size(); ++i) {
    others_lost += stalled.clients[i].lost_untold;
    others_told += stalled.clients[i].gap_dropped;
  }
  const ClientResult &s = stalled.clients.back();
  std::printf(
      "client stalled 5 s (of 10): the 9 others lost %llu (+%llu told by GAP); the "
      "stalled one was told of %llu dropped frames by GAP, lost %llu untold, and "
      "received %llu frames after it resumed\n",
      static_cast<unsigned long long>(others_lost), static_cast<unsigned long long>(others_told),
      static_cast<unsigned long long>(s.gap_dropped),
      static_cast<unsigned long long>(s.lost_untold),
      static_cast<unsigned long long>(s.after_stall));
  return 0;
}
