// SPDX-License-Identifier: Apache-2.0
// Service protocol codec cost per message (docs/service-protocol.md): what the service pays per
// frame and per client, and a client per frame it reads. Figures come from
//   gk_bench --benchmark_filter="BM_Service"
#include <benchmark/benchmark.h>
#if defined(__linux__)
#include <sys/mman.h>
#include <unistd.h>
#endif

#include <algorithm>
#include <cstdint>
#include <memory>
#include <random>
#include <vector>

#include "protocol/gk_service_proto.h"
#include "protocol/gk_service_proto_ring.h"
#include "protocol/service_test_util.hpp"

namespace {

using gk::service_test::Bytes;

void BM_ServiceEncodeFrame(benchmark::State &state) {
  std::mt19937_64 rng(1);
  const gk_frame frame = gk::service_test::tricky_frame(rng);
  Bytes out(GK_SVC_MAX_FRAME_BYTES);
  std::size_t n = 0;
  for (auto _ : state) {
    if (gk_svc_encode_frame(out.data(), out.size(), &n, &frame) != GK_SVC_OK) {
      state.SkipWithError("encode");
    }
    benchmark::DoNotOptimize(out[n - 2]);
  }
  state.SetBytesProcessed(static_cast<std::int64_t>(state.iterations() * n));
}
BENCHMARK(BM_ServiceEncodeFrame);

void BM_ServiceEncodePose(benchmark::State &state) {
  std::mt19937_64 rng(2);
  const gk_hand_pose pose = gk::service_test::tricky_pose(rng);
  Bytes out(GK_SVC_MAX_FRAME_BYTES);
  std::size_t n = 0;
  for (auto _ : state) {
    if (gk_svc_encode_pose(out.data(), out.size(), &n, &pose) != GK_SVC_OK) {
      state.SkipWithError("encode");
    }
    benchmark::DoNotOptimize(out[n - 2]);
  }
  state.SetBytesProcessed(static_cast<std::int64_t>(state.iterations() * n));
}
BENCHMARK(BM_ServiceEncodePose);

// A client's read: 100 frames and 100 poses interleaved, in chunks of 4096 bytes (a socket read).
void BM_ServiceDecodeFramesAndPoses(benchmark::State &state) {
  std::mt19937_64 rng(3);
  Bytes wire;
  Bytes out(GK_SVC_MAX_FRAME_BYTES);
  for (int i = 0; i < 100; ++i) {
    std::size_t n = 0;
    const gk_frame f = gk::service_test::tricky_frame(rng);
    gk_svc_encode_frame(out.data(), out.size(), &n, &f);
    wire.insert(wire.end(), out.begin(), out.begin() + static_cast<long>(n));
    const gk_hand_pose p = gk::service_test::tricky_pose(rng);
    gk_svc_encode_pose(out.data(), out.size(), &n, &p);
    wire.insert(wire.end(), out.begin(), out.begin() + static_cast<long>(n));
  }
  auto decoder = std::make_unique<gk_svc_decoder>();
  gk_svc_decoder_init(decoder.get(), GK_SVC_ROLE_CLIENT);
  auto message = std::make_unique<gk_svc_message>();
  std::uint64_t messages = 0;
  for (auto _ : state) {
    for (std::size_t at = 0; at < wire.size(); at += 4096) {
      const std::uint8_t *p = wire.data() + at;
      std::size_t n = std::min<std::size_t>(4096, wire.size() - at);
      while (gk_svc_decoder_next(decoder.get(), &p, &n, message.get(), nullptr) !=
             GK_SVC_NEXT_NONE) {
        benchmark::DoNotOptimize(message->body.frame.units[17].q_world_from_imu[3]);
        ++messages;
      }
    }
  }
  if (decoder->stats.refused != 0) state.SkipWithError("refusals");
  state.SetBytesProcessed(static_cast<std::int64_t>(state.iterations() * wire.size()));
  state.counters["messages_per_s"] =
      benchmark::Counter(static_cast<double>(messages), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_ServiceDecodeFramesAndPoses);

#if defined(__linux__)
// The ring writer's cost per record (docs/service.md "Skipping the wake nobody needs"): one
// FRAME written into a shared memfd ring, then the wake as glovekitd makes it with nobody on the
// futex (the case of paced readers): argument 0, the wake after every record (before protocol
// 1.3, --ring-always-wake); 1, the gate of 1.3 over 10 clients' waiter pages that all say 0
// (no system call).
void BM_ServiceRingPublish(benchmark::State &state) {
  const bool gated = state.range(0) != 0;
  constexpr std::uint32_t kData = 1024u * 1024u;
  const std::size_t len = gk_svc_ring_size(kData);
  const int fd = ::memfd_create("bm-ring", MFD_CLOEXEC);
  void *mem = MAP_FAILED;
  if (fd < 0 || ::ftruncate(fd, static_cast<off_t>(len)) != 0 ||
      (mem = ::mmap(nullptr, len, PROT_READ | PROT_WRITE, MAP_SHARED | MAP_POPULATE, fd, 0)) ==
          MAP_FAILED) {
    state.SkipWithError("memfd");
    if (fd >= 0) ::close(fd);
    return;
  }
  gk_svc_ring_writer writer{};
  gk_svc_ring_init(&writer, mem, len, kData);
  std::vector<std::vector<std::uint8_t>> pages(10, std::vector<std::uint8_t>(4096));
  std::vector<const void *> page_ptrs;
  for (auto &p : pages) {
    gk_svc_ring_waiters_init(p.data(), p.size());
    page_ptrs.push_back(p.data());
  }
  std::mt19937_64 rng(4);
  const gk_frame frame = gk::service_test::tricky_frame(rng);
  Bytes wire(GK_SVC_MAX_FRAME_BYTES);
  std::size_t n = 0;
  gk_svc_encode_frame(wire.data(), wire.size(), &n, &frame);
  std::uint64_t seq = 0, wakes = 0;
  for (auto _ : state) {
    gk_svc_ring_write(&writer, 0, GK_SVC_STREAM_FRAMES, ++seq, wire.data(), n);
    bool wake = !gated;
    for (std::size_t i = 0; !wake && i < page_ptrs.size(); ++i)
      wake = gk_svc_ring_waiters_count(page_ptrs[i]) != 0;
    if (wake) {
      gk_svc_ring_wake(&writer);
      ++wakes;
    }
  }
  state.counters["wakes_per_record"] =
      static_cast<double>(wakes) / static_cast<double>(std::max<std::uint64_t>(seq, 1));
  ::munmap(mem, len);
  ::close(fd);
}
BENCHMARK(BM_ServiceRingPublish)->Arg(0)->Arg(1);
#endif

}  // namespace
