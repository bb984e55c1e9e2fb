// SPDX-License-Identifier: Apache-2.0
// The streaming decoder: resynchronisation, error counters, sequence gaps (docs/protocol.md
// "Decoder behaviour").
#include <gtest/gtest.h>

#include <cstdint>
#include <cstring>
#include <vector>

#include "protocol/gk_protocol.h"
#include "protocol/proto_test_util.hpp"

namespace {

using gk::protocol_test::append;
using gk::protocol_test::Collector;
using gk::protocol_test::encode;
using gk::protocol_test::frame_bytes;
using gk::protocol_test::kAllTypes;
using gk::protocol_test::PacketGen;
using gk::protocol_test::same_packet;
using gk::protocol_test::zero_packet;
using Bytes = std::vector<std::uint8_t>;

gk_proto_packet raw_with_seq(PacketGen &gen, std::uint32_t seq, int units = 18) {
  gk_proto_packet p = zero_packet(GK_PROTO_PKT_RAW_SAMPLES);
  p.body.raw = gen.random_raw(units);
  p.body.raw.seq = seq;
  return p;
}

TEST(ProtocolDecoder, RandomStreamsOfEveryTypeDecodeInAnyChunking) {
  PacketGen gen(77);
  std::vector<gk_proto_packet> sent;
  Bytes wire;
  for (int i = 0; i < 3000; ++i) {
    const auto type = kAllTypes[gen.uniform<std::size_t>(0, std::size(kAllTypes) - 1)];
    gk_proto_packet p = gen.random(type);
    if (type == GK_PROTO_PKT_DEVICE_INFO) p.body.device_info.token = 1;  // not a boot hello
    sent.push_back(p);
    append(wire, encode(p));
  }
  for (int chunking = 0; chunking < 4; ++chunking) {
    Collector c;
    std::size_t at = 0;
    while (at < wire.size()) {
      std::size_t n = chunking == 0   ? wire.size()
                      : chunking == 1 ? 1
                                      : gen.uniform<std::size_t>(1, chunking == 2 ? 17 : 1500);
      n = std::min(n, wire.size() - at);
      c.feed(wire.data() + at, n);
      at += n;
    }
    ASSERT_EQ(c.packets.size(), sent.size()) << "chunking " << chunking;
    for (std::size_t i = 0; i < sent.size(); ++i) {
      ASSERT_TRUE(same_packet(sent[i], c.packets[i])) << "packet " << i << " chunking " << chunking;
    }
    const auto &s = c.stats();
    EXPECT_EQ(s.frames_ok, sent.size());
    EXPECT_EQ(s.packets_delivered, sent.size());
    EXPECT_EQ(s.bytes_in, wire.size());
    EXPECT_EQ(s.crc_errors + s.framing_errors + s.oversize_frames + s.malformed + s.unknown_types +
                  s.version_mismatches + s.bytes_skipped,
              0u);
    EXPECT_EQ(s.empty_frames, sent.size() - 1);  // the 00 00 between consecutive frames
  }
}

TEST(ProtocolDecoder, PushDeliversThroughTheCallback) {
  PacketGen gen(1);
  Bytes wire;
  for (std::uint32_t i = 0; i < 10; ++i) append(wire, encode(raw_with_seq(gen, i)));
  gk_proto_decoder d;
  gk_proto_decoder_init(&d);
  std::vector<std::uint32_t> seqs;
  auto cb = [](const gk_proto_packet *p, void *payload) {
    static_cast<std::vector<std::uint32_t> *>(payload)->push_back(p->body.raw.seq);
  };
  EXPECT_EQ(gk_proto_decoder_push(&d, wire.data(), wire.size(), cb, &seqs), 10u);
  EXPECT_EQ(seqs, (std::vector<std::uint32_t>{0, 1, 2, 3, 4, 5, 6, 7, 8, 9}));
}

TEST(ProtocolDecoder, GarbagePrefixIsSkippedNotCountedAsAnError) {
  PacketGen gen(2);
  Bytes wire;
  for (int i = 0; i < 100; ++i) wire.push_back(static_cast<std::uint8_t>(1 + gen.u8() % 255));
  const gk_proto_packet p = raw_with_seq(gen, 5);
  append(wire, encode(p));
  Collector c;
  c.feed(wire);
  ASSERT_EQ(c.packets.size(), 1u);
  EXPECT_TRUE(same_packet(p, c.packets[0]));
  EXPECT_EQ(c.stats().bytes_skipped, 100u);
  EXPECT_EQ(c.stats().crc_errors + c.stats().framing_errors, 0u);
}

TEST(ProtocolDecoder, GarbageBetweenFramesCostsNoGoodFrame) {
  PacketGen gen(3);
  for (int trial = 0; trial < 300; ++trial) {
    Bytes wire;
    const gk_proto_packet a = raw_with_seq(gen, 1), b = raw_with_seq(gen, 2);
    append(wire, encode(a));
    Bytes garbage(gen.uniform<std::size_t>(1, 700));
    for (auto &g : garbage) g = gen.u8();  // any bytes, zeros included
    append(wire, garbage);
    append(wire, encode(b));
    Collector c;
    c.feed(wire);
    ASSERT_EQ(c.packets.size(), 2u) << "trial " << trial;
    EXPECT_TRUE(same_packet(a, c.packets[0]));
    EXPECT_TRUE(same_packet(b, c.packets[1]));
    EXPECT_EQ(c.stats().frames_ok, 2u);
    // Every garbage byte that is not a delimiter is accounted for as skipped.
    std::size_t nonzero = 0;
    for (auto g : garbage) nonzero += g != 0;
    EXPECT_EQ(c.stats().bytes_skipped, nonzero);
  }
}

TEST(ProtocolDecoder, TruncatedFrameThenGoodFrame) {
  PacketGen gen(4);
  for (std::size_t cut = 1; cut < 360; cut += 5) {
    const gk_proto_packet a = raw_with_seq(gen, 10), b = raw_with_seq(gen, 11);
    Bytes first = encode(a);
    // Keep fewer bytes than the whole body: a body missing only its trailing delimiter would be
    // a complete frame, ended by the next frame's leading delimiter.
    ASSERT_LT(cut, first.size() - 1);
    first.resize(cut);
    Bytes wire = first;
    append(wire, encode(b));
    Collector c;
    c.feed(wire);
    ASSERT_EQ(c.packets.size(), 1u) << "cut " << cut;
    EXPECT_TRUE(same_packet(b, c.packets[0]));
    EXPECT_EQ(c.stats().crc_errors + c.stats().framing_errors, first.size() > 1 ? 1u : 0u)
        << "cut " << cut;
  }
}

TEST(ProtocolDecoder, FlippedBitsAreCrcErrorsAndTheNextFrameDecodes) {
  PacketGen gen(5);
  int crc = 0, framing = 0;
  for (int trial = 0; trial < 500; ++trial) {
    const gk_proto_packet a = raw_with_seq(gen, 1), b = raw_with_seq(gen, 2);
    Bytes bad = encode(a);
    // Flip one bit of a non-delimiter byte without making it a delimiter.
    std::size_t at;
    std::uint8_t flipped;
    do {
      at = gen.uniform<std::size_t>(1, bad.size() - 2);
      flipped = static_cast<std::uint8_t>(bad[at] ^ (1u << gen.uniform<int>(0, 7)));
    } while (flipped == 0);
    bad[at] = flipped;
    Bytes wire = bad;
    append(wire, encode(b));
    Collector c;
    c.feed(wire);
    ASSERT_EQ(c.packets.size(), 1u);
    EXPECT_TRUE(same_packet(b, c.packets[0]));
    ASSERT_EQ(c.stats().crc_errors + c.stats().framing_errors, 1u);
    crc += static_cast<int>(c.stats().crc_errors);
    framing += static_cast<int>(c.stats().framing_errors);
    EXPECT_EQ(c.stats().bytes_skipped, bad.size() - 2);
  }
  // A flipped data byte is a CRC error; a flipped COBS code byte usually breaks the framing.
  EXPECT_GT(crc, 300);
  EXPECT_GT(framing, 0);
}

// A frame whose CRC trailer is off by one bit but whose COBS is valid.
Bytes frame_with_bad_crc(const gk_proto_packet &p) {
  Bytes body(GK_PROTO_MAX_PACKET_BYTES + GK_PROTO_CRC_BYTES);
  std::size_t n = 0;
  EXPECT_EQ(gk_proto_serialize(body.data(), body.size(), &n, &p), GK_PROTO_OK);
  const std::uint32_t crc = gk_proto_crc32c(0, body.data(), n) ^ 0x00010000u;
  for (int i = 0; i < 4; ++i)
    body[n + static_cast<std::size_t>(i)] = static_cast<std::uint8_t>(crc >> (8 * i));
  body.resize(n + 4);
  Bytes out(GK_PROTO_COBS_MAX_ENCODED(body.size()) + 2);
  std::size_t m = 0;
  EXPECT_EQ(gk_proto_cobs_encode(out.data() + 1, out.size() - 2, &m, body.data(), body.size()),
            GK_PROTO_OK);
  out[0] = 0;
  out[m + 1] = 0;
  out.resize(m + 2);
  return out;
}

TEST(ProtocolDecoder, CrcErrorCountingIsExact) {
  PacketGen gen(6);
  Bytes wire;
  std::size_t corrupted = 0;
  // 201 frames: the last one (i = 200) is good, so every lost frame is followed by a good one.
  for (std::uint32_t i = 0; i < 201; ++i) {
    const gk_proto_packet p = raw_with_seq(gen, i);
    if (i % 7 == 3) {
      append(wire, frame_with_bad_crc(p));
      ++corrupted;
    } else {
      append(wire, encode(p));
    }
  }
  Collector c;
  c.feed(wire);
  EXPECT_EQ(c.stats().crc_errors, corrupted);
  EXPECT_EQ(c.stats().framing_errors, 0u);
  EXPECT_EQ(c.packets.size(), 201u - corrupted);
  // The lost frames show up as sequence gaps of one frame each.
  EXPECT_EQ(c.stats().seq_missing, corrupted);
}

TEST(ProtocolDecoder, SequenceGapsAreCountedAcrossWrapAround) {
  PacketGen gen(7);
  const std::uint32_t seqs[] = {0xFFFFFFFDu, 0xFFFFFFFEu, 0xFFFFFFFFu, 0u, 1u,  // wrap: no gap
                                4u,                                             // 2 missing
                                5u,          0xFFFFFFF0u};  // backwards: a restart
  Bytes wire;
  for (std::uint32_t s : seqs) append(wire, encode(raw_with_seq(gen, s, 1)));
  Collector c;
  c.feed(wire);
  EXPECT_EQ(c.packets.size(), std::size(seqs));
  EXPECT_EQ(c.stats().seq_gaps, 1u);
  EXPECT_EQ(c.stats().seq_missing, 2u);
  EXPECT_EQ(c.stats().seq_restarts, 1u);

  // A gap that spans the wrap: 0xFFFFFFFE then 2 loses 0xFFFFFFFF, 0, 1.
  Collector w;
  Bytes wire2;
  append(wire2, encode(raw_with_seq(gen, 0xFFFFFFFEu, 1)));
  append(wire2, encode(raw_with_seq(gen, 2u, 1)));
  w.feed(wire2);
  EXPECT_EQ(w.stats().seq_gaps, 1u);
  EXPECT_EQ(w.stats().seq_missing, 3u);
  EXPECT_EQ(w.stats().seq_restarts, 0u);
}

TEST(ProtocolDecoder, RawAndCompactShareOneSequenceAndABootHelloRestartsIt) {
  PacketGen gen(8);
  Bytes wire;
  append(wire, encode(raw_with_seq(gen, 100, 2)));
  gk_proto_packet compact = gen.random(GK_PROTO_PKT_COMPACT_SAMPLES);
  compact.body.compact.seq = 101;
  append(wire, encode(compact));
  gk_proto_packet hello = gen.random(GK_PROTO_PKT_DEVICE_INFO);
  hello.body.device_info.token = 0;  // unsolicited: the device booted
  append(wire, encode(hello));
  append(wire, encode(raw_with_seq(gen, 0, 2)));
  append(wire, encode(raw_with_seq(gen, 1, 2)));
  Collector c;
  c.feed(wire);
  EXPECT_EQ(c.packets.size(), 5u);
  EXPECT_EQ(c.stats().seq_gaps + c.stats().seq_restarts, 0u);

  // A solicited DEVICE_INFO (reply to GET_INFO) does not restart it.
  Collector d;
  Bytes wire2;
  append(wire2, encode(raw_with_seq(gen, 100, 2)));
  hello.body.device_info.token = 9;
  append(wire2, encode(hello));
  append(wire2, encode(raw_with_seq(gen, 0, 2)));
  d.feed(wire2);
  EXPECT_EQ(d.stats().seq_restarts, 1u);

  gk_proto_decoder_reset_sequence(&d.decoder);
  d.feed(encode(raw_with_seq(gen, 50, 2)));
  EXPECT_EQ(d.stats().seq_restarts + d.stats().seq_gaps, 1u);
}

TEST(ProtocolDecoder, OversizeFramesAreDiscardedWholeAndTheNextFrameDecodes) {
  PacketGen gen(9);
  for (std::size_t size :
       {GK_PROTO_MAX_FRAME_BYTES - 1u, GK_PROTO_MAX_FRAME_BYTES + 0u, 600u, 5000u, 100000u}) {
    for (int chunked = 0; chunked < 2; ++chunked) {
      Bytes wire = {0x00};
      for (std::size_t i = 0; i < size; ++i) wire.push_back(static_cast<std::uint8_t>(1 + i % 200));
      const gk_proto_packet good = raw_with_seq(gen, 3);
      append(wire, encode(good));
      Collector c;
      if (chunked) {
        for (std::size_t at = 0; at < wire.size(); at += 100) {
          c.feed(wire.data() + at, std::min<std::size_t>(100, wire.size() - at));
        }
      } else {
        c.feed(wire);
      }
      ASSERT_EQ(c.packets.size(), 1u) << size;
      EXPECT_TRUE(same_packet(good, c.packets[0]));
      EXPECT_EQ(c.stats().oversize_frames, 1u) << size;
      EXPECT_EQ(c.stats().bytes_skipped, size);
    }
  }
  // Valid COBS that decodes to more than the largest packet is oversize too.
  // 514 zero bytes encode to 515 bytes of 0x01 (within the body limit) and decode to 514 bytes,
  // more than the largest packet plus its CRC.
  Bytes big(514, 0x00);
  Bytes wire = {0x00};
  Bytes body(GK_PROTO_COBS_MAX_ENCODED(big.size()));
  std::size_t n = 0;
  ASSERT_EQ(gk_proto_cobs_encode(body.data(), body.size(), &n, big.data(), big.size()),
            GK_PROTO_OK);
  body.resize(n);
  ASSERT_LE(body.size(), 515u);
  append(wire, body);
  wire.push_back(0x00);
  Collector c;
  c.feed(wire);
  EXPECT_EQ(c.stats().oversize_frames, 1u);
  EXPECT_EQ(c.packets.size(), 0u);
}

TEST(ProtocolDecoder, ZeroLengthAndTinyFrames) {
  Collector c;
  c.feed(Bytes{0x00, 0x00, 0x00, 0x00});
  EXPECT_EQ(c.stats().empty_frames, 3u);
  EXPECT_EQ(c.stats().framing_errors + c.stats().crc_errors, 0u);
  // Bodies too short to hold header + CRC are framing errors.
  c.feed(Bytes{0x01, 0x00, 0x02, 0x05, 0x00, 0x07, 0x01, 0x02, 0x03, 0x04, 0x05, 0x06, 0x00});
  EXPECT_EQ(c.stats().framing_errors, 2u);
  // 6 decoded bytes with a wrong CRC: a CRC error.
  EXPECT_EQ(c.stats().crc_errors, 1u);
  EXPECT_EQ(c.packets.size(), 0u);
}

TEST(ProtocolDecoder, EveryByteValueInEveryPositionSurvives) {
  // Calibration chunks carry arbitrary bytes; all 256 values, runs of zeros and of 0xFF.
  Bytes wire;
  std::vector<gk_proto_packet> sent;
  for (int shift = 0; shift < 256; shift += 1) {
    gk_proto_packet p = zero_packet(GK_PROTO_PKT_CALIB_DATA);
    p.body.calib_data.token = static_cast<std::uint16_t>(shift);
    p.body.calib_data.offset = static_cast<std::uint32_t>(shift) * 256u;
    p.body.calib_data.total_length = 65536;
    p.body.calib_data.length = 256;
    for (int i = 0; i < 256; ++i) p.body.calib_data.data[i] = static_cast<std::uint8_t>(i + shift);
    sent.push_back(p);
    append(wire, encode(p));
  }
  for (std::uint8_t fill : {std::uint8_t{0x00}, std::uint8_t{0xFF}, std::uint8_t{0x01}}) {
    gk_proto_packet p = zero_packet(GK_PROTO_PKT_CMD_WRITE_CALIB);
    p.body.write_calib.length = 256;
    std::memset(p.body.write_calib.data, fill, 256);
    sent.push_back(p);
    append(wire, encode(p));
  }
  Collector c;
  c.feed(wire);
  ASSERT_EQ(c.packets.size(), sent.size());
  for (std::size_t i = 0; i < sent.size(); ++i) EXPECT_TRUE(same_packet(sent[i], c.packets[i]));
}

TEST(ProtocolDecoder, UnknownTypesAndVersionMismatchesAreDeliveredAndCounted) {
  Collector c;
  c.feed(frame_bytes({GK_PROTO_VERSION_MAJOR, 0x9A, 0x21, 0x43, 0x00}));  // future command
  c.feed(frame_bytes({GK_PROTO_VERSION_MAJOR, 0x33}));                    // future report
  c.feed(frame_bytes({7, GK_PROTO_PKT_DEVICE_INFO, 1, 2, 3}));            // protocol v7
  ASSERT_EQ(c.packets.size(), 3u);
  EXPECT_EQ(c.stats().unknown_types, 2u);
  EXPECT_EQ(c.stats().version_mismatches, 1u);
  EXPECT_EQ(c.stats().frames_ok, 3u);
  EXPECT_EQ(c.packets[0].type, GK_PROTO_PKT_UNKNOWN);
  EXPECT_EQ(c.packets[0].body.unknown.token, 0x4321);
  EXPECT_EQ(c.packets[0].body.unknown.has_token, 1);
  EXPECT_EQ(c.packets[1].body.unknown.type, 0x33);
  EXPECT_EQ(c.packets[2].body.unknown.version, 7);
  EXPECT_EQ(c.packets[2].body.unknown.type, GK_PROTO_PKT_DEVICE_INFO);
}

TEST(ProtocolDecoder, MalformedPayloadsAreCountedNotDelivered) {
  Collector c;
  c.feed(frame_bytes({GK_PROTO_VERSION_MAJOR, GK_PROTO_PKT_ACK, 0x01}));             // too short
  c.feed(frame_bytes({GK_PROTO_VERSION_MAJOR, GK_PROTO_PKT_RAW_SAMPLES, 1, 2, 3}));  // too short
  EXPECT_EQ(c.packets.size(), 0u);
  EXPECT_EQ(c.stats().malformed, 2u);
  EXPECT_EQ(c.stats().frames_ok, 2u);
  // The last refusal is kept, so a host can say why a glove's hello was not read.
  EXPECT_EQ(c.decoder.last_malformed_type, GK_PROTO_PKT_RAW_SAMPLES);
  EXPECT_EQ(c.decoder.last_malformed_result, GK_PROTO_ERR_TRUNCATED);
}

TEST(ProtocolDecoder, AMalformedHelloIsRememberedWithItsReason) {
  Collector c;
  EXPECT_EQ(c.decoder.last_malformed_type, 0);
  EXPECT_EQ(c.decoder.last_malformed_result, 0);
  // A DEVICE_INFO of 1.0 with 66 bytes and side 2 (docs/protocol.md: 0 left, 1 right).
  std::vector<std::uint8_t> info(2 + GK_PROTO_DEVICE_INFO_FIXED_BYTES, 0);
  info[0] = GK_PROTO_VERSION_MAJOR;
  info[1] = GK_PROTO_PKT_DEVICE_INFO;
  info[2 + 12] = 'X';  // serial "X"
  info[2 + 36] = 2;
  c.feed(frame_bytes(info));
  EXPECT_EQ(c.packets.size(), 0u);
  EXPECT_EQ(c.decoder.last_malformed_type, GK_PROTO_PKT_DEVICE_INFO);
  EXPECT_EQ(c.decoder.last_malformed_result, GK_PROTO_ERR_INVALID_PACKET);
  gk_proto_decoder_init(&c.decoder);
  EXPECT_EQ(c.decoder.last_malformed_type, 0);
}

TEST(ProtocolDecoder, FinishDropsAPartialFrame) {
  PacketGen gen(10);
  Bytes f = encode(raw_with_seq(gen, 1));
  Collector c;
  c.feed(f.data(), f.size() - 10);
  gk_proto_decoder_finish(&c.decoder);
  EXPECT_EQ(c.stats().framing_errors, 1u);
  EXPECT_EQ(c.stats().bytes_skipped, f.size() - 11);
  // After finish the decoder hunts again: the rest of the old frame is skipped, then all is well.
  c.feed(f.data() + f.size() - 10, 10);
  c.feed(f);
  EXPECT_EQ(c.packets.size(), 1u);
  EXPECT_EQ(c.stats().framing_errors, 1u);
}

TEST(ProtocolDecoder, NullArgumentsAreHarmless) {
  gk_proto_decoder d;
  gk_proto_decoder_init(&d);
  gk_proto_packet p;
  const std::uint8_t *bytes = nullptr;
  std::size_t len = 5;
  EXPECT_EQ(gk_proto_decoder_next(&d, &bytes, &len, &p), 0);
  EXPECT_EQ(len, 0u);
  EXPECT_EQ(gk_proto_decoder_next(nullptr, &bytes, &len, &p), 0);
  EXPECT_EQ(gk_proto_decoder_push(&d, nullptr, 0, nullptr, nullptr), 0u);
  gk_proto_decoder_init(nullptr);
  gk_proto_decoder_finish(nullptr);
  gk_proto_decoder_reset_sequence(nullptr);
  EXPECT_EQ(d.stats.bytes_in, 0u);
}

}  // namespace
