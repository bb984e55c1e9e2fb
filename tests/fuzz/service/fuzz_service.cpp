// SPDX-License-Identifier: Apache-2.0
// Fuzz entry of the service protocol's decoder (sdk/src/protocol/gk_service_proto*.c,
// docs/service-protocol.md): what glovekitd reads from its clients and the service:// client
// reads from the service.
// Input: byte 0 chooses the receiver (bits 0..1: service, client, any) and the chunk size
// (bits 2..7); the rest is used twice: as a byte stream, and as one packet framed here with its
// CRC-32C fixed up, so that mutations reach every field of every message.
// Invariants:
//  1. every byte is counted (bytes_in), refusals add up by kind, and each delivered or refused
//     frame is one that a reference splitter (0x00 delimiters, COBS, CRC written here) finds;
//  2. fed in chunks the decoder gives the same messages, refusals and counters as fed at once;
//  3. a delivered message of this major and minor serializes back to exactly the packet that
//     arrived; one of an older minor to it in our minor with zeros appended (the fields that
//     minor lacks); one of a newer minor to the packet without its tail;
//  4. a refusal has a known reason, and a field inside the packet when it names one;
//  5. gk_svc_parse() of the framed packet and the decoder over its frame agree (the same
//     result, the same message), and the message re-encodes and decodes to itself.
#include <cstring>
#include <memory>
#include <vector>

#include "fuzz/fuzz_entries.hpp"
#include "protocol/gk_protocol.h"
#include "protocol/gk_service_proto.h"
#include "protocol/service_test_util.hpp"

namespace gk::fuzz {
namespace {

using service_test::Bytes;

struct Outcome {
  std::vector<Bytes> messages;  // serialized again
  std::vector<gk_svc_result> refusals;
  std::vector<std::uint8_t> minors;
  gk_svc_decoder_stats stats{};
};

bool known_refusal(gk_svc_result r) { return r <= GK_SVC_ERR_CRC && r >= GK_SVC_ERR_UNKNOWN_OP; }

// Decodes @p bytes in chunks of @p chunk (0: at once). Returns 0 or the broken invariant.
int run(gk_svc_decoder &d, gk_svc_message &m, gk_svc_role role, const std::uint8_t *bytes,
        std::size_t size, std::size_t chunk, Outcome &out) {
  gk_svc_decoder_init(&d, role);
  std::size_t at = 0;
  while (at < size) {
    std::size_t n = chunk == 0 ? size - at : std::min(chunk, size - at);
    const std::uint8_t *p = bytes + at;
    at += n;
    for (;;) {
      gk_svc_error e;
      const gk_svc_next r = gk_svc_decoder_next(&d, &p, &n, &m, &e);
      if (r == GK_SVC_NEXT_NONE) break;
      if (r == GK_SVC_NEXT_REFUSED) {
        if (!known_refusal(e.result)) return 4;
        if (e.field == nullptr) return 4;
        out.refusals.push_back(e.result);
        continue;
      }
      Bytes packet(GK_SVC_MAX_PACKET_BYTES);
      std::size_t len = 0;
      if (m.major != GK_SVC_VERSION_MAJOR) {
        if (m.type != GK_SVC_MSG_REFUSED) return 3;
        out.messages.push_back({m.major, m.body.refused.reason});
        out.minors.push_back(m.minor);
        continue;
      }
      if (gk_svc_serialize(packet.data(), packet.size(), &len, &m) != GK_SVC_OK) return 3;
      packet.resize(len);
      out.messages.push_back(packet);
      out.minors.push_back(m.minor);
    }
  }
  gk_svc_decoder_finish(&d);
  out.stats = d.stats;
  return 0;
}

// The frames between 0x00 delimiters after the first one, decoded by the reference: the
// packets whose COBS and CRC are good.
std::vector<Bytes> reference_packets(const std::uint8_t *p, std::size_t n, std::size_t *frames) {
  std::vector<Bytes> out;
  *frames = 0;
  const std::uint8_t *end = p + n;
  const std::uint8_t *z = static_cast<const std::uint8_t *>(std::memchr(p, 0, n));
  if (z == nullptr) return out;
  for (const std::uint8_t *start = z + 1; start < end;) {
    const std::uint8_t *next = static_cast<const std::uint8_t *>(
        std::memchr(start, 0, static_cast<std::size_t>(end - start)));
    if (next == nullptr) break;  // cut off at the end: not a frame
    const std::size_t body = static_cast<std::size_t>(next - start);
    if (body > 0) {
      ++*frames;
      Bytes dec;
      bool ok = true;
      for (std::size_t i = 0; i < body && ok;) {
        const std::size_t code = start[i];
        if (code == 0 || i + code > body) {
          ok = false;
          break;
        }
        dec.insert(dec.end(), start + i + 1, start + i + code);
        i += code;
        if (code < 0xFF && i < body) dec.push_back(0);
      }
      if (ok && dec.size() >= 7 && dec.size() - 4 <= GK_SVC_MAX_PACKET_BYTES) {
        const std::size_t len = dec.size() - 4;
        const std::uint32_t crc = static_cast<std::uint32_t>(dec[len]) |
                                  (static_cast<std::uint32_t>(dec[len + 1]) << 8) |
                                  (static_cast<std::uint32_t>(dec[len + 2]) << 16) |
                                  (static_cast<std::uint32_t>(dec[len + 3]) << 24);
        if (service_test::crc32c_reference(dec.data(), len) == crc) {
          dec.resize(len);
          out.push_back(std::move(dec));
        }
      }
    }
    start = next + 1;
  }
  return out;
}

}  // namespace

int service(const std::uint8_t *data, std::size_t size) {
  if (size == 0) return 0;
  static std::unique_ptr<gk_svc_decoder> d1 = std::make_unique<gk_svc_decoder>();
  static std::unique_ptr<gk_svc_decoder> d2 = std::make_unique<gk_svc_decoder>();
  static std::unique_ptr<gk_svc_message> m = std::make_unique<gk_svc_message>();
  static std::unique_ptr<gk_svc_message> m2 = std::make_unique<gk_svc_message>();
  const gk_svc_role role = static_cast<gk_svc_role>((data[0] & 3u) == 3u ? 2u : data[0] & 3u);
  const std::size_t chunk = 1 + (data[0] >> 2) * 37u;
  const std::uint8_t *bytes = data + 1;
  const std::size_t n = size - 1;

  // 1-3: the stream.
  Outcome whole, chunked;
  if (int b = run(*d1, *m, role, bytes, n, 0, whole)) return b;
  if (int b = run(*d2, *m, role, bytes, n, chunk, chunked)) return b;
  const gk_svc_decoder_stats &s = whole.stats;
  if (s.bytes_in != n) return 1;
  if (s.refused !=
      s.crc_errors + s.cobs_errors + s.too_long + s.unknown_types + s.version_errors + s.invalid) {
    return 1;
  }
  if (s.refused != whole.refusals.size() || s.messages != whole.messages.size()) return 1;
  std::size_t frames = 0;
  const std::vector<Bytes> ref = reference_packets(bytes, n, &frames);
  // Every frame the reference sees is delivered, refused or empty (an oversize one may be
  // refused before its end, so the decoder can see one more frame at the end of the input).
  if (s.messages + s.refused < frames || s.messages > ref.size()) return 1;
  if (whole.messages != chunked.messages || whole.refusals != chunked.refusals ||
      std::memcmp(&whole.stats, &chunked.stats, sizeof whole.stats) != 0) {
    return 2;
  }
  // 3: the delivered messages are, in order, reference packets that serialize back.
  std::size_t next_ref = 0;
  for (std::size_t i = 0; i < whole.messages.size(); ++i) {
    const Bytes &got = whole.messages[i];
    bool found = false;
    while (next_ref < ref.size() && !found) {
      const Bytes &want = ref[next_ref++];
      if (want.empty() || want[0] != GK_SVC_VERSION_MAJOR) {
        found = got.size() == 2 && !want.empty() && want[0] == got[0];  // a foreign REFUSED
      } else if (want[1] == GK_SVC_VERSION_MINOR) {
        found = got == want;
      } else if (want[1] < GK_SVC_VERSION_MINOR) {
        // An older minor: written back in ours, with the fields it lacks appended as zeros.
        found = got.size() >= want.size() && got[1] == GK_SVC_VERSION_MINOR &&
                std::memcmp(got.data() + 2, want.data() + 2, want.size() - 2) == 0;
        for (std::size_t k = want.size(); found && k < got.size(); ++k) found = got[k] == 0;
      } else {
        found = got.size() <= want.size() &&
                std::memcmp(got.data() + 2, want.data() + 2, got.size() - 2) == 0;
      }
    }
    if (!found) return 3;
  }

  // 5: the same bytes as one packet with a correct frame.
  const Bytes packet(bytes, bytes + n);
  gk_svc_error e;
  const gk_svc_result direct = gk_svc_parse(m.get(), &e, packet.data(), packet.size(), role);
  if (direct != GK_SVC_OK) {
    if (!known_refusal(direct) || e.result != direct) return 4;
    if (e.field[0] != '\0' && e.offset > packet.size()) return 4;
  }
  if (packet.size() >= GK_SVC_HEADER_BYTES && packet.size() <= GK_SVC_MAX_PACKET_BYTES) {
    const Bytes framed = service_test::frame_reference(packet);
    Outcome one;
    if (int b = run(*d1, *m2, role, framed.data(), framed.size(), 0, one)) return b;
    if (direct == GK_SVC_OK) {
      if (one.messages.size() != 1) return 5;
      if (m->major == GK_SVC_VERSION_MAJOR) {
        Bytes again(GK_SVC_MAX_FRAME_BYTES);
        std::size_t len = 0;
        if (gk_svc_encode(again.data(), again.size(), &len, m.get()) != GK_SVC_OK) return 5;
        again.resize(len);
        Outcome back;
        if (int b = run(*d2, *m2, GK_SVC_ROLE_ANY, again.data(), again.size(), 0, back)) return b;
        if (back.messages.size() != 1 || back.messages[0] != one.messages[0]) return 5;
      }
    } else if (one.refusals.size() != 1 || one.refusals[0] != direct) {
      return 5;
    }
  }
  return 0;
}

}  // namespace gk::fuzz

GK_FUZZ_DEFINE_MAIN(gk::fuzz::service)
