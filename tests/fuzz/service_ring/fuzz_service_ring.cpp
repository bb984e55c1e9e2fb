// SPDX-License-Identifier: Apache-2.0
// Fuzz entry of the service protocol's shared-memory ring reader
// (sdk/src/protocol/gk_service_proto_ring.c, docs/service-protocol.md "The ring"): what the
// service:// client reads from memory a hostile or broken service controls.
// Input: bytes 0..7 where the ring's head starts (u64 LE, cut to 40 bits), byte 8 how far
// the writer went past the reader (x 256 bytes, within the data), byte 9 how far reserve
// is past head (x 8 bytes); the rest is the data, from the reader's position on (zeros after).
// Invariants:
//  1. every call ends in a record, empty or an error naming a "RING." field: nothing else;
//  2. a record is what the memory holds at the reader's position: its length within the buffer
//     and the data, side and stream in range, the bytes those of the data after its header;
//  3. the reader moves forward by the record's padded size and never past the head.
#include <cstring>
#include <memory>
#include <vector>

#include "fuzz/fuzz_entries.hpp"
#include "protocol/gk_service_proto.h"
#include "protocol/gk_service_proto_ring.h"

namespace gk::fuzz {

int service_ring(const std::uint8_t *data, std::size_t size) {
  constexpr std::uint32_t kData = GK_SVC_RING_MIN_DATA;
  if (size < 10) return 0;
  std::uint64_t start = 0;
  std::memcpy(&start, data, 8);
  start &= (1ull << 40) - 1;
  const std::uint64_t written = (std::uint64_t{data[8]} * 256u) % (kData + 1);
  const std::uint64_t in_flight = std::uint64_t{data[9]} * 8u;
  std::vector<std::uint8_t> mem(gk_svc_ring_size(kData));
  gk_svc_ring_writer writer{};
  if (gk_svc_ring_init(&writer, mem.data(), mem.size(), kData) != GK_SVC_OK) return 1;
  std::uint8_t *ring_data = mem.data() + GK_SVC_RING_HEADER_BYTES;
  auto poke64 = [&](std::size_t offset, std::uint64_t v) { std::memcpy(&mem[offset], &v, 8); };
  poke64(16, start);
  poke64(24, start);
  gk_svc_ring_reader reader{};
  if (gk_svc_ring_attach(&reader, mem.data(), mem.size(), nullptr) != GK_SVC_OK) return 1;
  for (std::size_t i = 10; i < size && i - 10 < kData; ++i)
    ring_data[(start + (i - 10)) % kData] = data[i];
  poke64(16, start + written);
  poke64(24, start + written + in_flight);
  std::vector<std::uint8_t> out(GK_SVC_MAX_FRAME_BYTES);
  for (int n = 0; n < 64; ++n) {
    const std::uint64_t tail = reader.tail;
    std::size_t len = 0;
    gk_svc_ring_record rec{};
    gk_svc_error e{};
    const int got = gk_svc_ring_next(&reader, out.data(), out.size(), &len, &rec, &e);
    if (got == GK_SVC_RING_EMPTY) return 0;
    if (got < 0) {
      if (e.field == nullptr || std::strncmp(e.field, "RING.", 5) != 0) return 1;
      return 0;
    }
    if (got != GK_SVC_RING_RECORD) return 1;
    // 2: the record the memory holds.
    if (reader.lapped != 0) return 0;  // the writer cannot lap here (written <= kData)
    std::uint32_t wire_len = 0;
    for (int k = 0; k < 4; ++k) wire_len |= std::uint32_t{ring_data[(tail + k) % kData]} << (8 * k);
    if (len == 0 || len > out.size() || len != wire_len || rec.side > 1 || rec.stream > 1) return 2;
    for (std::size_t k = 0; k < len; ++k)
      if (out[k] != ring_data[(tail + 16 + k) % kData]) return 2;
    // 3: forward by the padded record, within the head.
    if (reader.tail != tail + ((16 + len + 7) & ~std::size_t{7})) return 3;
    if (reader.tail > start + written) return 3;
  }
  return 0;
}

}  // namespace gk::fuzz

GK_FUZZ_DEFINE_MAIN(gk::fuzz::service_ring)
