// SPDX-License-Identifier: Apache-2.0
// gk_service_bench: glovekitd's figures against issue 22's targets (docs/service.md "Figures").
// Prints, from one run on sim:// (raw frames, 100 Hz per side, realistic sensor errors):
//  1. 10 local clients: frames lost, added latency p50/p99 (client's gk_now_ns() on decoding a
//     FRAME minus the frame's received_ns, both the host clock), against the in-process engine's
//     own (frame callback's gk_now_ns() minus received_ns);
//  2. the service's CPU per frame (its /proc/PID/stat utime+stime over the window) against the
//     in-process engine's (a process that only opens sim:// and counts frames, over a window as
//     long), both summed over their threads' /proc/PID/task/*/schedstat, with 1 and with 10
//     clients, and what each further client costs;
//  3. one client of the 10 stalled for 5 s: what the others lost, the stalled one's GAP count and
//     whether it resumed;
//  4. the clients' own CPU per frame (their threads' CPU clocks over the window), and the total of
//     service and clients against the engine: with the ring the readers wake each other
//     (docs/service-protocol.md "Waking"), so the wake-ups the service no longer does are theirs.
//  5. with the ring, how the readers woke: by their own timer (paced, docs/service-protocol.md
//     "Waking"), or on the futex, and the share of frames that found a reader on the futex,
//     i.e. that needed the writer's wake-up of another process; and how many records the
//     service's writer woke a reader after (protocol 1.3: only when a reader announced a wait),
//     from its log when it stops (over its whole run, the warm-up too).
// Each twice: the clients reading their sockets, then the shared ring (minor 1).
// Usage: gk_service_bench [--glovekitd PATH] [--seconds S] [--pass N] [--lag NS] [--fixed-lag]
//                         [--ring-only] [--no-stall] [--always-wake]
//   --pass N: how many waiters a ring reader wakes on (default GK_SVC_RING_PASS_WAKES; 1: a
//   chain; 0: none, the readers of a service that wakes them all, as before protocol 1.1's
//   wake chain, for `--glovekitd` of such a build).
//   --lag NS: the longest a pacing reader looks after a frame is due (default
//   GK_SVC_RING_PACE_LAG_NS); -1: no pacing, every wait on the futex as before 0.12.2.
//   --fixed-lag: always that long (as 0.12.1's readers), not the lag learnt from the frames'
//   lateness (at least GK_SVC_RING_PACE_MIN_LAG_NS).
//   --no-stall: skip 3. (the stalled client).
//   --always-wake: glovekitd --ring-always-wake, a wake after every record as before protocol
//   1.3 (the before of the same build, to alternate with the default in one session).
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "service/service_harness.hpp"

namespace {

using gk::test::ServiceProcess;
using gk::test::TestClient;

// CPU time of every thread of @p pid, in seconds, from /proc/PID/task/*/schedstat (its first
// field: nanoseconds on a CPU). /proc/PID/stat's utime+stime count 10 ms ticks, too coarse for a
// window of a few seconds at tens of microseconds per frame. The same reading for the service and
// the in-process engine, so their ratio compares like with like.
double cpu_s_of(pid_t pid) {
  std::error_code ec;
  double total_ns = 0;
  for (const auto &task :
       std::filesystem::directory_iterator("/proc/" + std::to_string(pid) + "/task", ec)) {
    std::ifstream in(task.path() / "schedstat");
    double on_cpu_ns = 0;
    if (in >> on_cpu_ns) total_ns += on_cpu_ns;
  }
  return total_ns * 1e-9;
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
  double cpu_s = 0;          // this client's thread over [start, end) (CLOCK_THREAD_CPUTIME_ID)
  std::vector<int64_t> latency_ns;
  // Ring readers, over the window: waits ended by the reader's own timer with news, waits whose
  // timer found nothing, futex waits ended by a wake; and the frames (index * 2 + side) that
  // came first after a futex wake, i.e. that found this reader on the futex.
  uint64_t paced = 0, paced_late = 0, futex_woken = 0;
  std::vector<uint64_t> futex_frames;
  int64_t lag_ns[2] = {0, 0};  // the lag learnt for each side's frames at the end
};

// Reads frames for [start, end) of the host clock; a stalled client sleeps [stall_from, stall_to).
void run_client(TestClient &c, int64_t start_ns, int64_t end_ns, int64_t stall_from,
                int64_t stall_to, ClientResult *out) {
  auto m = std::make_unique<gk_svc_message>();
  uint64_t last[2] = {0, 0}, announced[2] = {0, 0};
  out->latency_ns.reserve(4096);
  // The thread's own CPU clock: a figure of the process would lose a thread that ends before it
  // is read.
  const auto thread_cpu_s = [] {
    timespec ts{};
    ::clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
    return static_cast<double>(ts.tv_sec) + static_cast<double>(ts.tv_nsec) * 1e-9;
  };
  double cpu0 = -1;
  gk_svc_ring_set_timer_slack();  // as the SDK's ring thread
  const gk_svc_ring_reader *ring = c.has_ring() ? &c.ring() : nullptr;
  gk_svc_ring_reader at_start{};
  uint64_t futex_woken_seen = 0;
  for (;;) {
    int64_t now = gk_now_ns();
    if (now >= end_ns) break;
    if (cpu0 < 0 && now >= start_ns) {
      cpu0 = thread_cpu_s();
      if (ring != nullptr) at_start = *ring;
    }
    if (now >= stall_from && now < stall_to) {
      std::this_thread::sleep_for(std::chrono::nanoseconds(stall_to - now));
      continue;
    }
    if (!c.next_stream(m.get(), 0.2)) continue;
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
    if (ring != nullptr && ring->futex_woken != futex_woken_seen) {
      futex_woken_seen = ring->futex_woken;
      out->futex_frames.push_back(f.index * 2 + static_cast<uint64_t>(s));
    }
    if (stall_to > 0 && received >= stall_to) ++out->after_stall;
    out->latency_ns.push_back(received - f.received_ns);
  }
  out->cpu_s = cpu0 < 0 ? 0 : thread_cpu_s() - cpu0;
  if (ring != nullptr && cpu0 >= 0) {
    out->paced = ring->paced - at_start.paced;
    out->paced_late = ring->paced_late - at_start.paced_late;
    out->futex_woken = ring->futex_woken - at_start.futex_woken;
    for (int s = 0; s < 2; ++s) out->lag_ns[s] = ring->pace[s][GK_SVC_STREAM_FRAMES].lag_ns;
  }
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
uint32_t g_pass_wakes = GK_SVC_RING_PASS_WAKES;
int64_t g_pace_lag_ns = GK_SVC_RING_PACE_LAG_NS;
bool g_fixed_lag = false;
bool g_always_wake = false;

void count_frame(gk_device *, const gk_frame *frame, void *) {
  if (!g_measuring.load(std::memory_order_relaxed)) return;
  int64_t now = gk_now_ns();
  g_frames.fetch_add(1, std::memory_order_relaxed);
  std::lock_guard<std::mutex> lock(g_latency_mu);
  g_latency.push_back(now - frame->received_ns);
}

// One sleep, not a poll: the in-process engine's figure must not carry a thousand wake-ups a
// second of its measuring thread.
void sleep_until_ns(int64_t t_ns) {
  for (int64_t now = gk_now_ns(); now < t_ns; now = gk_now_ns())
    std::this_thread::sleep_for(std::chrono::nanoseconds(t_ns - now));
}

// The engine alone, in its own process (its CPU time is then its own): sim:// opened through the
// public API, a frame callback that only counts. Started just before the service (so both are as
// old) and measured over the service's window, [start_ns, end_ns) of the host clock, which
// in_process_window() sends it: both see the same load of the machine. in_process_result()
// collects its figures.
struct InProcessChild {
  pid_t pid = -1;
  int window_fd = -1;  // parent -> child: start_ns, end_ns
  int result_fd = -1;  // child -> parent: InProcess
};

InProcessChild in_process_start() {
  int window[2], result[2];
  if (::pipe(window) != 0 || ::pipe(result) != 0) std::exit(1);
  pid_t pid = ::fork();
  if (pid == 0) {
    ::close(window[1]);
    ::close(result[0]);
    gk_init(nullptr);
    gk_device *device = nullptr;
    if (gk_device_open(&device, "sim://") != GK_OK) ::_exit(1);
    gk_device_set_frame_callback(device, count_frame, nullptr);
    gk_device_start(device);
    int64_t times[2] = {0, 0};
    if (::read(window[0], times, sizeof times) != static_cast<ssize_t>(sizeof times)) ::_exit(1);
    const int64_t end_ns = times[1];
    sleep_until_ns(times[0]);
    double cpu0 = cpu_s_of(::getpid());
    g_measuring = true;
    sleep_until_ns(end_ns);
    g_measuring = false;
    double cpu1 = cpu_s_of(::getpid());
    InProcess out;
    out.cpu_s = cpu1 - cpu0;
    out.frames = g_frames.load();
    {
      std::lock_guard<std::mutex> lock(g_latency_mu);
      out.p50_ns = percentile(g_latency, 0.5);
      out.p99_ns = percentile(g_latency, 0.99);
    }
    ssize_t n = ::write(result[1], &out, sizeof out);
    (void)n;
    gk_device_close(device);
    gk_shutdown();
    ::_exit(0);
  }
  ::close(window[0]);
  ::close(result[1]);
  return {pid, window[1], result[0]};
}

void in_process_window(InProcessChild &child, int64_t start_ns, int64_t end_ns) {
  const int64_t times[2] = {start_ns, end_ns};
  if (::write(child.window_fd, times, sizeof times) != static_cast<ssize_t>(sizeof times))
    std::exit(1);
  ::close(child.window_fd);
}

InProcess in_process_result(InProcessChild &child) {
  InProcess out;
  if (::read(child.result_fd, &out, sizeof out) != static_cast<ssize_t>(sizeof out)) {
    std::fprintf(stderr, "the in-process engine failed\n");
    std::exit(1);
  }
  ::close(child.result_fd);
  int status = 0;
  ::waitpid(child.pid, &status, 0);
  return out;
}

struct Window {
  double cpu_s = 0;
  double clients_cpu_s = 0;  // the client threads' CPU over the window, summed
  uint64_t frames = 0;       // both sides, as produced by the device (client 0's count)
  std::vector<ClientResult> clients;
  InProcess engine;  // measured over the same window, at the same time
  // The service's ring writer over its run: records it woke a reader after, and not (-1: not
  // logged).
  long long ring_woke = -1, ring_skipped = -1;
};

// @p ring: the clients ask for the shared ring (docs/service-protocol.md "The ring"), else every
// frame reaches each over its socket (clients of minor 0, or ring=0).
Window serve(const std::string &glovekitd, int n_clients, double seconds, double stall_s,
             bool ring) {
  Window w;
  InProcessChild engine = in_process_start();  // before any thread of ours: fork
  std::vector<std::string> args = {"--device", "sim://", "--log-level", "info"};
  if (g_always_wake) args.push_back("--ring-always-wake");
  ServiceProcess service(glovekitd, args);
  if (!service.ready()) {
    std::fprintf(stderr, "glovekitd did not start:\n%s\n", service.log().c_str());
    std::exit(1);
  }
  std::vector<std::unique_ptr<TestClient>> clients;
  for (int i = 0; i < n_clients; ++i) {
    auto c = TestClient::connect_unix(service.socket_path());
    if (!c || !c->hello(GK_SVC_WANT_FRAMES, GK_SVC_SIDES_ALL, nullptr, "bench",
                        ring ? GK_SVC_CAP_RING : 0u)) {
      std::fprintf(stderr, "client %d refused: %s\n", i, c ? c->refused.text : "no connection");
      std::exit(1);
    }
    if (ring && !c->has_ring()) {
      std::fprintf(stderr, "client %d: no ring (%s)\n", i, c->ring_error.field);
      std::exit(1);
    }
    if (ring) {
      c->ring().pass_wakes = g_pass_wakes;
      c->ring().pace_lag_ns = g_pace_lag_ns;
      if (g_fixed_lag) c->ring().pace_lag_min_ns = g_pace_lag_ns;
    }
    clients.push_back(std::move(c));
  }
  w.clients.resize(clients.size());
  int64_t start = gk_now_ns() + 1'000'000'000;  // warm-up: queues and caches settle
  int64_t end = start + static_cast<int64_t>(seconds * 1e9);
  in_process_window(engine, start, end);
  int64_t stall_from = stall_s > 0 ? start + 1'000'000'000 : 0;
  int64_t stall_to = stall_s > 0 ? stall_from + static_cast<int64_t>(stall_s * 1e9) : 0;
  std::vector<std::thread> threads;
  for (size_t i = 0; i < clients.size(); ++i) {
    bool stalls = stall_s > 0 && i == clients.size() - 1;
    threads.emplace_back(run_client, std::ref(*clients[i]), start, end, stalls ? stall_from : 0,
                         stalls ? stall_to : 0, &w.clients[i]);
  }
  sleep_until_ns(start);
  double cpu0 = cpu_s_of(service.pid());
  sleep_until_ns(end);
  double cpu1 = cpu_s_of(service.pid());
  for (auto &t : threads) t.join();
  w.engine = in_process_result(engine);
  w.cpu_s = cpu1 - cpu0;
  clients.clear();
  service.stop();
  const std::string log = service.log();
  const size_t at = log.find("the ring: a wake after ");
  if (at != std::string::npos &&
      std::sscanf(log.c_str() + at, "the ring: a wake after %lld records, none after %lld",
                  &w.ring_woke, &w.ring_skipped) != 2) {
    w.ring_woke = w.ring_skipped = -1;
  }
  w.frames = w.clients[0].frames;
  for (const ClientResult &c : w.clients) w.clients_cpu_s += c.cpu_s;
  return w;
}

}  // namespace

int main(int argc, char **argv) {
  std::string glovekitd = GK_GLOVEKITD_PATH;
  double seconds = 10.0;
  bool ring_only = false, no_stall = false;
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--ring-only") == 0) {
      ring_only = true;
    } else if (std::strcmp(argv[i], "--no-stall") == 0) {
      no_stall = true;
    } else if (std::strcmp(argv[i], "--always-wake") == 0) {
      g_always_wake = true;
    } else if (std::strcmp(argv[i], "--fixed-lag") == 0) {
      g_fixed_lag = true;
    } else if (i + 1 < argc && std::strcmp(argv[i], "--glovekitd") == 0) {
      glovekitd = argv[++i];
    } else if (i + 1 < argc && std::strcmp(argv[i], "--seconds") == 0) {
      seconds = std::atof(argv[++i]);
    } else if (i + 1 < argc && std::strcmp(argv[i], "--pass") == 0) {
      g_pass_wakes = static_cast<uint32_t>(std::atoi(argv[++i]));
    } else if (i + 1 < argc && std::strcmp(argv[i], "--lag") == 0) {
      g_pace_lag_ns = std::atoll(argv[++i]);
    } else {
      std::fprintf(stderr,
                   "usage: %s [--glovekitd PATH] [--seconds S] [--pass N] [--lag NS] "
                   "[--fixed-lag] [--ring-only] [--no-stall] [--always-wake]\n",
                   argv[0]);
      return 2;
    }
  }
  std::printf(
      "glovekitd bench: sim:// (raw, 2 sides x 100 Hz, sensor errors), %.0f s windows, ring "
      "readers pass the wake to %u, pace %s (lag %s %lld us), the writer wakes %s\n",
      seconds, g_pass_wakes, g_pace_lag_ns < 0 ? "off" : "on",
      g_fixed_lag ? "fixed at" : "learnt, at most", static_cast<long long>(g_pace_lag_ns / 1000),
      g_always_wake ? "after every record (--always-wake)" : "when a reader announced a wait");
  for (bool ring : {false, true}) {
    if (ring_only && !ring) continue;
    const char *how = ring ? "ring" : "socket";
    double one_client_us = 0;
    for (int n : {1, 10}) {
      Window w = serve(glovekitd, n, seconds, 0, ring);
      std::vector<int64_t> all;
      uint64_t lost = 0, told = 0;
      for (auto &c : w.clients) {
        all.insert(all.end(), c.latency_ns.begin(), c.latency_ns.end());
        lost += c.lost_untold;
        told += c.gap_dropped;
      }
      const InProcess &engine = w.engine;
      double engine_us =
          engine.cpu_s * 1e6 / static_cast<double>(std::max<uint64_t>(engine.frames, 1));
      double service_us = w.cpu_s * 1e6 / static_cast<double>(std::max<uint64_t>(w.frames, 1));
      double p50 = percentile(all, 0.5), p99 = percentile(all, 0.99);
      std::printf(
          "%-6s %2d clients: in-process engine at the same time: %llu frames, CPU %.1f us/frame, "
          "callback latency p50 %.0f us p99 %.0f us\n",
          how, n, static_cast<unsigned long long>(engine.frames), engine_us, engine.p50_ns / 1e3,
          engine.p99_ns / 1e3);
      std::printf(
          "%-6s %2d clients: %llu frames each (client 0), lost %llu (+%llu told by GAP); "
          "receive latency p50 %.0f us p99 %.0f us, added over the engine's p50 %.0f us "
          "p99 %.0f us; service CPU %.1f us/frame = %.2fx the engine's\n",
          how, n, static_cast<unsigned long long>(w.frames), static_cast<unsigned long long>(lost),
          static_cast<unsigned long long>(told), p50 / 1e3, p99 / 1e3, (p50 - engine.p50_ns) / 1e3,
          (p99 - engine.p99_ns) / 1e3, service_us, service_us / engine_us);
      double clients_us =
          w.clients_cpu_s * 1e6 / static_cast<double>(std::max<uint64_t>(w.frames, 1));
      std::printf(
          "%-6s %2d clients: the clients' CPU %.1f us/frame (all %d); service + clients %.1f "
          "us/frame = %.2fx the engine's\n",
          how, n, clients_us, n, service_us + clients_us, (service_us + clients_us) / engine_us);
      if (ring) {
        uint64_t paced = 0, paced_late = 0, futex_woken = 0;
        std::vector<uint64_t> futex_frames;
        for (const ClientResult &c : w.clients) {
          paced += c.paced;
          paced_late += c.paced_late;
          futex_woken += c.futex_woken;
          futex_frames.insert(futex_frames.end(), c.futex_frames.begin(), c.futex_frames.end());
        }
        std::sort(futex_frames.begin(), futex_frames.end());
        futex_frames.erase(std::unique(futex_frames.begin(), futex_frames.end()),
                           futex_frames.end());
        std::printf(
            "%-6s %2d clients: readers' waits: %llu paced (own timer), %llu paced but late, "
            "%llu futex wakes; frames that found a reader on the futex (the writer's wake "
            "needed): %llu = %.1f%%\n",
            how, n, static_cast<unsigned long long>(paced),
            static_cast<unsigned long long>(paced_late),
            static_cast<unsigned long long>(futex_woken),
            static_cast<unsigned long long>(futex_frames.size()),
            100.0 * static_cast<double>(futex_frames.size()) /
                static_cast<double>(std::max<uint64_t>(w.frames, 1)));
        std::printf("%-6s %2d clients: client 0's lag at the end: left %.0f us, right %.0f us\n",
                    how, n, static_cast<double>(w.clients[0].lag_ns[0]) / 1e3,
                    static_cast<double>(w.clients[0].lag_ns[1]) / 1e3);
        if (w.ring_woke >= 0) {
          std::printf(
              "%-6s %2d clients: the service's writer woke a reader after %lld of %lld records "
              "(%.1f%%; its whole run)\n",
              how, n, w.ring_woke, w.ring_woke + w.ring_skipped,
              100.0 * static_cast<double>(w.ring_woke) /
                  static_cast<double>(std::max(w.ring_woke + w.ring_skipped, 1LL)));
        }
      }
      if (n == 1)
        one_client_us = service_us;
      else
        std::printf("%-6s     each client past the first costs the service %.1f us per frame\n",
                    how, (service_us - one_client_us) / (n - 1));
    }

    if (no_stall) continue;
    Window stalled = serve(glovekitd, 10, std::max(seconds, 8.0), 5.0, ring);
    uint64_t others_lost = 0, others_told = 0;
    for (size_t i = 0; i + 1 < stalled.clients.size(); ++i) {
      others_lost += stalled.clients[i].lost_untold;
      others_told += stalled.clients[i].gap_dropped;
    }
    const ClientResult &s = stalled.clients.back();
    std::printf(
        "%-6s client stalled 5 s (of 10): the 9 others lost %llu (+%llu told by GAP); the "
        "stalled one was told of %llu dropped frames by GAP, lost %llu untold, and "
        "received %llu frames after it resumed\n",
        how, static_cast<unsigned long long>(others_lost),
        static_cast<unsigned long long>(others_told),
        static_cast<unsigned long long>(s.gap_dropped),
        static_cast<unsigned long long>(s.lost_untold),
        static_cast<unsigned long long>(s.after_stall));
  }
  return 0;
}
