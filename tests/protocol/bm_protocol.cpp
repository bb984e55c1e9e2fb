// SPDX-License-Identifier: Apache-2.0
// Wire protocol throughput (docs/protocol.md "Performance"). Figures come from
//   gk_bench --benchmark_format=json --benchmark_filter="BM_(Decode|Encode|Crc32c)"
#include <benchmark/benchmark.h>

#include <cstdint>
#include <vector>

#include "protocol/gk_protocol.h"
#include "protocol/proto_test_util.hpp"

namespace {

using gk::protocol_test::append;
using gk::protocol_test::PacketGen;
using Bytes = std::vector<std::uint8_t>;

// 1000 raw frames of 18 units with sensor-like values, as one wire stream.
Bytes raw_stream(std::size_t frames) {
  PacketGen gen(99);
  Bytes wire;
  for (std::size_t i = 0; i < frames; ++i) {
    gk_proto_packet p = gk::protocol_test::zero_packet(GK_PROTO_PKT_RAW_SAMPLES);
    p.body.raw = gen.random_raw(GK_PROTO_MAX_UNITS);
    p.body.raw.seq = static_cast<std::uint32_t>(i);
    append(wire, gk::protocol_test::encode(p));
  }
  return wire;
}

void BM_DecodeRawFrames(benchmark::State &state) {
  const Bytes wire = raw_stream(1000);
  const auto chunk = static_cast<std::size_t>(state.range(0));
  gk_proto_decoder decoder;
  gk_proto_decoder_init(&decoder);
  gk_proto_packet packet;
  std::uint64_t packets = 0;
  for (auto _ : state) {
    for (std::size_t at = 0; at < wire.size(); at += chunk) {
      const std::uint8_t *p = wire.data() + at;
      std::size_t n = std::min(chunk, wire.size() - at);
      while (gk_proto_decoder_next(&decoder, &p, &n, &packet)) {
        benchmark::DoNotOptimize(packet.body.raw.units[17].mag_lsb[2]);
        ++packets;
      }
    }
  }
  if (decoder.stats.crc_errors + decoder.stats.framing_errors != 0) state.SkipWithError("errors");
  state.SetBytesProcessed(static_cast<std::int64_t>(state.iterations() * wire.size()));
  state.counters["frames_per_s"] =
      benchmark::Counter(static_cast<double>(packets), benchmark::Counter::kIsRate);
}
// Chunk sizes: 64 (a USB HID report), 4096 (a serial read), whole stream.
BENCHMARK(BM_DecodeRawFrames)->Arg(64)->Arg(4096)->Arg(1 << 20);

void BM_DecodeWithGarbage(benchmark::State &state) {
  // Bytes of every fifth frame flipped with 1% probability (almost all those frames fail their
  // CRC), and a 50-byte garbage run inserted at the end of every seventh frame.
  Bytes wire;
  {
    PacketGen gen(98);
    const Bytes clean = raw_stream(1000);
    std::size_t frame = 0;
    for (std::size_t i = 0; i < clean.size(); ++i) {
      std::uint8_t b = clean[i];
      if (b == 0 && i + 1 < clean.size() && clean[i + 1] == 0) {
        ++frame;
        if (frame % 7 == 0) {
          for (int g = 0; g < 50; ++g) wire.push_back(gen.u8());
        }
      }
      if (frame % 5 == 2 && b != 0 && gen.uniform<int>(0, 99) == 0) b ^= 0x20;
      wire.push_back(b);
    }
  }
  gk_proto_decoder decoder;
  gk_proto_decoder_init(&decoder);
  gk_proto_packet packet;
  for (auto _ : state) {
    const std::uint8_t *p = wire.data();
    std::size_t n = wire.size();
    while (gk_proto_decoder_next(&decoder, &p, &n, &packet)) {
      benchmark::DoNotOptimize(packet.body.raw.seq);
    }
  }
  state.SetBytesProcessed(static_cast<std::int64_t>(state.iterations() * wire.size()));
  state.counters["crc_errors"] = static_cast<double>(decoder.stats.crc_errors);
}
BENCHMARK(BM_DecodeWithGarbage);

void BM_EncodeRawFrame(benchmark::State &state) {
  PacketGen gen(97);
  gk_proto_raw_samples s = gen.random_raw(GK_PROTO_MAX_UNITS);
  std::uint8_t out[GK_PROTO_MAX_FRAME_BYTES];
  std::size_t n = 0, total = 0;
  for (auto _ : state) {
    ++s.seq;
    gk_proto_encode_raw_samples(out, sizeof out, &n, &s);
    benchmark::DoNotOptimize(out[n - 2]);
    total += n;
  }
  state.SetBytesProcessed(static_cast<std::int64_t>(total));
}
BENCHMARK(BM_EncodeRawFrame);

void BM_Crc32c(benchmark::State &state) {
  Bytes data(static_cast<std::size_t>(state.range(0)), 0x5A);
  for (auto _ : state) benchmark::DoNotOptimize(gk_proto_crc32c(0, data.data(), data.size()));
  state.SetBytesProcessed(static_cast<std::int64_t>(state.iterations() * data.size()));
}
BENCHMARK(BM_Crc32c)->Arg(362);

}  // namespace
