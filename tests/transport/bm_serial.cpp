// SPDX-License-Identifier: Apache-2.0
// serial:// through a real pty and the C API, with the simulated glove on the master.
//
// BM_SerialPtyRate/BAUD: the peer sends raw frames back to back at the pace a UART of BAUD
// carries them (10 bits per byte, 8N1; a pty itself ignores the baud rate); BAUD 0 means
// unpaced, as fast as the pty, the simulator and the engine go. Counters: frames_per_s received
// through the frame callback, limit_frames_per_s = BAUD / 10 / frame bytes (366 for 18 units),
// lost (gk_stats::frames_lost), p50_us/p99_us from the peer's write of a frame's last byte to
// the callback for that frame.
//
// BM_SerialPtyLatency/RATE: frames at the device's pace of RATE Hz; the same latency counters.
//
// BM_SerialPtyCompactRate/BAUD: as BM_SerialPtyRate in compact mode (`serial://...&mode=compact`:
// the engine sends CMD_SET_MODE after the hello and the glove sends COMPACT_SAMPLES, 185 wire
// bytes for 18 units), limit_frames_per_s = BAUD / 10 / 185.
#include <benchmark/benchmark.h>
#include <glovekit/glovekit.h>

#include <algorithm>
#include <atomic>
#include <thread>
#include <vector>

#include "transport/serial_peer.hpp"

namespace {

using gk::test::Pty;
using gk::test::SimGlovePeer;

constexpr std::size_t kMaxSeq = 1 << 17;

struct Capture {
  std::vector<std::int64_t> callback_ns_by_seq = std::vector<std::int64_t>(kMaxSeq, 0);
  std::atomic<std::uint64_t> frames{0};
};

void on_frame(gk_device *, const gk_frame *f, void *payload) {
  auto *c = static_cast<Capture *>(payload);
  const std::int64_t now = gk_now_ns();  // the same steady clock as the peer's stamps
  if (f->sequence < kMaxSeq) c->callback_ns_by_seq[f->sequence] = now;
  c->frames.fetch_add(1, std::memory_order_relaxed);
}

// Wire bytes of one 18-unit sample frame: packet, CRC, COBS overhead, two delimiters
// (docs/protocol.md "Bandwidth"): 366 raw, 185 compact.
constexpr double kRawFrameBytes =
    GK_PROTO_FRAME_MAX_BYTES_FOR_PACKET(GK_PROTO_RAW_PACKET_BYTES(GK_UNITS_PER_SIDE));
constexpr double kCompactFrameBytes =
    GK_PROTO_FRAME_MAX_BYTES_FOR_PACKET(GK_PROTO_COMPACT_PACKET_BYTES(GK_UNITS_PER_SIDE));

void run(benchmark::State &state, std::uint32_t wire_baud, std::uint16_t rate_hz, double seconds,
         bool compact = false) {
  gk_init(nullptr);
  Pty pty;
  gk::sim::SimConfig config;
  config.rate_hz = rate_hz;
  config.autostart = false;
  config.sides = gk::sim::SideSelection::Right;
  SimGlovePeer peer(pty.master(), config, wire_baud);
  peer.start();
  gk_device *d = nullptr;
  const std::string uri =
      "serial://" + pty.slave_path() + "?baud=921600" + (compact ? "&mode=compact" : "");
  if (gk_device_open(&d, uri.c_str()) != GK_OK) {
    state.SkipWithError(gk_last_error_message());
    gk_shutdown();
    return;
  }
  auto capture = std::make_unique<Capture>();
  gk_device_set_frame_callback(d, on_frame, capture.get());
  gk_stats stats{};
  stats.struct_size = sizeof stats;
  for (auto _ : state) {
    gk_device_start(d);
    std::this_thread::sleep_for(std::chrono::duration<double>(seconds));
    gk_device_stop(d);
  }
  gk_device_get_stats(d, GK_SIDE_RIGHT, &stats);
  gk_device_close(d);
  peer.stop();
  gk_shutdown();

  // Rate over the frames after the first 0.3 s (start-up: handshake, first frames).
  std::vector<std::int64_t> times;
  for (const std::int64_t t : capture->callback_ns_by_seq) {
    if (t != 0) times.push_back(t);
  }
  std::sort(times.begin(), times.end());
  if (times.size() < 10) {
    state.SkipWithError("too few frames arrived");
    return;
  }
  const std::int64_t from = times.front() + 300'000'000;
  const auto first = std::lower_bound(times.begin(), times.end(), from);
  const double span_s = static_cast<double>(times.back() - *first) * 1e-9;
  const auto counted = static_cast<double>(std::distance(first, times.end()) - 1);
  state.counters["frames_per_s"] = span_s > 0 ? counted / span_s : 0.0;
  if (wire_baud > 0 && wire_baud != SimGlovePeer::kUnpaced) {
    state.counters["limit_frames_per_s"] =
        wire_baud / 10.0 / (compact ? kCompactFrameBytes : kRawFrameBytes);
  }
  state.counters["lost"] = static_cast<double>(stats.frames_lost);
  state.counters["received"] = static_cast<double>(capture->frames.load());

  std::vector<double> latency_us;
  for (const auto &s : peer.sent()) {
    if (s.seq >= kMaxSeq) continue;
    const std::int64_t cb = capture->callback_ns_by_seq[s.seq];
    if (cb != 0) latency_us.push_back(static_cast<double>(cb - s.written_ns) * 1e-3);
  }
  if (latency_us.empty()) return;
  std::sort(latency_us.begin(), latency_us.end());
  const auto at = [&](double q) {
    return latency_us[static_cast<std::size_t>(q * static_cast<double>(latency_us.size() - 1))];
  };
  state.counters["p50_us"] = at(0.50);
  state.counters["p99_us"] = at(0.99);
  state.counters["max_us"] = latency_us.back();
}

void BM_SerialPtyRate(benchmark::State &state) {
  const auto baud = static_cast<std::uint32_t>(state.range(0));
  run(state, baud == 0 ? SimGlovePeer::kUnpaced : baud, 1000, 3.0);
}
BENCHMARK(BM_SerialPtyRate)
    ->Arg(115200)
    ->Arg(460800)
    ->Arg(921600)
    ->Arg(0)
    ->Iterations(1)
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond);

void BM_SerialPtyCompactRate(benchmark::State &state) {
  run(state, static_cast<std::uint32_t>(state.range(0)), 1000, 3.0, true);
}
BENCHMARK(BM_SerialPtyCompactRate)
    ->Arg(115200)
    ->Arg(460800)
    ->Arg(921600)
    ->Iterations(1)
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond);

void BM_SerialPtyLatency(benchmark::State &state) {
  run(state, 0, static_cast<std::uint16_t>(state.range(0)), 3.0);
}
BENCHMARK(BM_SerialPtyLatency)
    ->Arg(100)
    ->Arg(1000)
    ->Iterations(1)
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond);

}  // namespace
