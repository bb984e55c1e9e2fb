// SPDX-License-Identifier: Apache-2.0
// Writes the decoder's seed corpus (tests/protocol/fuzz_corpus/): one frame of every packet type,
// a mixed stream, and the damaged streams the decoder must survive. Run from the source tree:
//   build/<dir>/tests/protocol/gk_protocol_make_corpus tests/protocol/fuzz_corpus
// The output is committed; the fuzz ctest reads it and writes new inputs to the build tree.
#include <cstdio>
#include <fstream>
#include <string>
#include <vector>

#include "protocol/gk_protocol.h"
#include "protocol/proto_test_util.hpp"

namespace {

using gk::protocol_test::append;
using gk::protocol_test::encode;
using gk::protocol_test::kAllTypes;
using gk::protocol_test::PacketGen;
using Bytes = std::vector<std::uint8_t>;

void write(const std::string &dir, const std::string &name, const Bytes &b) {
  std::ofstream out(dir + "/" + name, std::ios::binary);
  out.write(reinterpret_cast<const char *>(b.data()), static_cast<std::streamsize>(b.size()));
}

}  // namespace

int main(int argc, char **argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: %s OUTPUT_DIR\n", argv[0]);
    return 2;
  }
  const std::string dir = argv[1];
  PacketGen gen(1234);
  Bytes mixed;
  for (gk_proto_packet_type type : kAllTypes) {
    const Bytes f = encode(gen.random(type));
    write(dir, std::string("type_") + gk_proto_packet_type_string(type), f);
    append(mixed, f);
  }
  write(dir, "mixed_stream", mixed);
  Bytes raw_run;
  for (std::uint32_t s = 0xFFFFFFFCu; s != 3u; ++s) {
    gk_proto_packet p = gen.random(GK_PROTO_PKT_RAW_SAMPLES);
    p.body.raw.seq = (s == 1u) ? 2u : s;
    append(raw_run, encode(p));
  }
  write(dir, "raw_wrap_and_gap", raw_run);
  Bytes garbage = {0x13, 0x37, 0xFF, 0x42};
  append(garbage, mixed);
  write(dir, "garbage_prefix", garbage);
  Bytes cut = encode(gen.random(GK_PROTO_PKT_RAW_SAMPLES));
  cut.resize(cut.size() / 2);
  append(cut, encode(gen.random(GK_PROTO_PKT_COMPACT_SAMPLES)));
  write(dir, "truncated_then_good", cut);
  Bytes bad = encode(gen.random(GK_PROTO_PKT_CALIB_DATA));
  bad[bad.size() / 2] ^= 0x10;
  write(dir, "crc_error", bad);
  write(dir, "empty_frames", Bytes{0, 0, 0, 0});
  write(dir, "oversize", Bytes(700, 0x41));
  write(dir, "future_version", gk::protocol_test::frame_bytes({2, 0x02, 1, 2, 3}));
  write(dir, "future_command", gk::protocol_test::frame_bytes({1, 0xC1, 0x34, 0x12}));
  return 0;
}
