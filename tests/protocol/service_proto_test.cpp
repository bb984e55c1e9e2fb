// SPDX-License-Identifier: Apache-2.0
// The service protocol codec (docs/service-protocol.md, sdk/src/protocol/gk_service_proto.h):
// bit-exact round trips of the public structs, every message type, the worked example of the
// document, and each refusal reason of the decoder with the field it names.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "protocol/gk_protocol.h"
#include "protocol/gk_service_proto.h"
#include "protocol/service_test_util.hpp"

namespace {

using gk::service_test::bits_of;
using gk::service_test::Bytes;
using gk::service_test::float_of_bits;
using gk::service_test::frame_reference;
using gk::service_test::packet_of;
using gk::service_test::tricky_frame;
using gk::service_test::tricky_pose;

std::unique_ptr<gk_svc_message> new_message(gk_svc_type type) {
  auto m = std::make_unique<gk_svc_message>();
  std::memset(m.get(), 0, sizeof *m);
  m->type = type;
  return m;
}

Bytes encode(const gk_svc_message &m) {
  Bytes out(GK_SVC_MAX_FRAME_BYTES);
  std::size_t n = 0;
  EXPECT_EQ(gk_svc_encode(out.data(), out.size(), &n, &m), GK_SVC_OK);
  out.resize(n);
  return out;
}

struct Decoded {
  std::vector<gk_svc_message> messages;
  std::vector<gk_svc_error> errors;
};

Decoded decode_all(gk_svc_decoder &d, const Bytes &bytes, std::size_t chunk = 0) {
  Decoded out;
  auto m = std::make_unique<gk_svc_message>();
  std::size_t at = 0;
  while (at < bytes.size()) {
    std::size_t n = chunk == 0 ? bytes.size() - at : std::min(chunk, bytes.size() - at);
    const std::uint8_t *p = bytes.data() + at;
    at += n;
    for (;;) {
      gk_svc_error e;
      const gk_svc_next r = gk_svc_decoder_next(&d, &p, &n, m.get(), &e);
      if (r == GK_SVC_NEXT_NONE) break;
      if (r == GK_SVC_NEXT_MESSAGE) out.messages.push_back(*m);
      if (r == GK_SVC_NEXT_REFUSED) out.errors.push_back(e);
    }
  }
  return out;
}

std::unique_ptr<gk_svc_decoder> new_decoder(gk_svc_role role) {
  auto d = std::make_unique<gk_svc_decoder>();
  gk_svc_decoder_init(d.get(), role);
  return d;
}

// Parses packet bytes (no framing) as @p role; the error of a refusal in @p error.
gk_svc_result parse(const Bytes &packet, gk_svc_error *error = nullptr,
                    gk_svc_role role = GK_SVC_ROLE_ANY, gk_svc_message *out = nullptr) {
  auto m = std::make_unique<gk_svc_message>();
  gk_svc_error e;
  const gk_svc_result r =
      gk_svc_parse(out != nullptr ? out : m.get(), &e, packet.data(), packet.size(), role);
  if (error != nullptr) *error = e;
  return r;
}

// ---- round trips ------------------------------------------------------------------------------

TEST(ServiceProtoRoundTrip, FramesArriveBitForBitWithNanPayloadsAndNegativeZero) {
  std::mt19937_64 rng(1);
  auto d = new_decoder(GK_SVC_ROLE_CLIENT);
  for (int i = 0; i < 200; ++i) {
    const gk_frame f = tricky_frame(rng);
    Bytes wire(GK_SVC_MAX_FRAME_BYTES);
    std::size_t n = 0;
    ASSERT_EQ(gk_svc_encode_frame(wire.data(), wire.size(), &n, &f), GK_SVC_OK);
    wire.resize(n);
    // The message path writes the same bytes as the direct one.
    auto m = new_message(GK_SVC_MSG_FRAME);
    m->body.frame = f;
    ASSERT_EQ(encode(*m), wire);
    const Decoded got = decode_all(*d, wire, 1 + static_cast<std::size_t>(rng() % 700));
    ASSERT_EQ(got.errors.size(), 0u);
    ASSERT_EQ(got.messages.size(), 1u);
    ASSERT_EQ(got.messages[0].type, GK_SVC_MSG_FRAME);
    const gk_frame &g = got.messages[0].body.frame;
    ASSERT_EQ(std::memcmp(&g, &f, sizeof f), 0) << "frame " << i;
  }
  // The special values of the test, field by field.
  gk_frame f = tricky_frame(rng);
  f.units[0].accel_m_s2[0] = float_of_bits(0x7FC12345u);  // quiet NaN with a payload
  f.units[0].accel_m_s2[1] = float_of_bits(0x7F800001u);  // signalling NaN
  f.units[17].q_world_from_imu[3] = -0.0f;
  auto m = new_message(GK_SVC_MSG_FRAME);
  m->body.frame = f;
  const Decoded got = decode_all(*d, encode(*m));
  ASSERT_EQ(got.messages.size(), 1u);
  EXPECT_EQ(bits_of(got.messages[0].body.frame.units[0].accel_m_s2[0]), 0x7FC12345u);
  EXPECT_EQ(bits_of(got.messages[0].body.frame.units[0].accel_m_s2[1]), 0x7F800001u);
  EXPECT_EQ(bits_of(got.messages[0].body.frame.units[17].q_world_from_imu[3]), 0x80000000u);
  EXPECT_EQ(got.messages[0].body.frame.struct_size, sizeof(gk_frame));
}

TEST(ServiceProtoRoundTrip, PosesArriveBitForBit) {
  std::mt19937_64 rng(2);
  auto d = new_decoder(GK_SVC_ROLE_CLIENT);
  for (int i = 0; i < 200; ++i) {
    gk_hand_pose p = tricky_pose(rng);
    if (i == 0) {
      p.joints[27].orientation[0] = -0.0f;
      p.joint_angles_rad[26] = float_of_bits(0xFFC0BEEFu);
    }
    Bytes wire(GK_SVC_MAX_FRAME_BYTES);
    std::size_t n = 0;
    ASSERT_EQ(gk_svc_encode_pose(wire.data(), wire.size(), &n, &p), GK_SVC_OK);
    wire.resize(n);
    auto m = new_message(GK_SVC_MSG_POSE);
    m->body.pose = p;
    ASSERT_EQ(encode(*m), wire);
    const Decoded got = decode_all(*d, wire, 1 + static_cast<std::size_t>(rng() % 900));
    ASSERT_EQ(got.messages.size(), 1u);
    const gk_hand_pose &g = got.messages[0].body.pose;
    ASSERT_EQ(std::memcmp(&g, &p, sizeof p), 0) << "pose " << i;
    if (i == 0) {
      EXPECT_EQ(bits_of(g.joints[27].orientation[0]), 0x80000000u);
      EXPECT_EQ(bits_of(g.joint_angles_rad[26]), 0xFFC0BEEFu);
    }
  }
}

TEST(ServiceProtoRoundTrip, FrameAndPosePacketsHaveTheDocumentedSizes) {
  std::mt19937_64 rng(3);
  auto m = new_message(GK_SVC_MSG_FRAME);
  m->body.frame = tricky_frame(rng);
  EXPECT_EQ(packet_of(*m).size(), 3u + 1046u);
  m = new_message(GK_SVC_MSG_POSE);
  m->body.pose = tricky_pose(rng);
  EXPECT_EQ(packet_of(*m).size(), 3u + 1161u + 8u + 28u * 12u);  // minor 2 appended the motion
}

// Minor 2 appended POSE's motion (the service engine's joint rates and its history's restarts):
// every bit back; a 1.1 POSE without it parses with a zero motion; a 1.1 POSE with it has
// trailing bytes; flags or joint bits this version does not have are refused, and a newer
// minor's unknown flags are ignored.
TEST(ServiceProtoVersion, PoseMotionOfMinorTwoTravelsAndOlderPosesHaveNone) {
  std::mt19937_64 rng(5);
  auto m = new_message(GK_SVC_MSG_POSE);
  m->body.pose = tricky_pose(rng);
  m->pose_motion.flags = GK_SVC_MOTION_RATES | GK_SVC_MOTION_RESTART;
  m->pose_motion.rates_known = 0x0AAAAAAAu;
  for (int j = 0; j < GK_JOINT_COUNT; ++j) {
    for (int i = 0; i < 3; ++i)
      m->pose_motion.omega_body_rad_s[j][i] =
          0.25f * static_cast<float>(j) - 0.5f * static_cast<float>(i);
  }
  m->pose_motion.omega_body_rad_s[3][1] = -0.0f;
  Bytes p = packet_of(*m);
  auto back = std::make_unique<gk_svc_message>();
  ASSERT_EQ(parse(p, nullptr, GK_SVC_ROLE_CLIENT, back.get()), GK_SVC_OK);
  EXPECT_EQ(std::memcmp(&back->pose_motion, &m->pose_motion, sizeof m->pose_motion), 0);
  // gk_svc_encode_pose_motion writes the same frame as gk_svc_encode of the message.
  Bytes wire(GK_SVC_MAX_FRAME_BYTES);
  size_t n = 0;
  ASSERT_EQ(gk_svc_encode_pose_motion(wire.data(), wire.size(), &n, &m->body.pose, &m->pose_motion),
            GK_SVC_OK);
  wire.resize(n);
  EXPECT_EQ(wire, encode(*m));
  // As a 1.1 service writes it: minor 1, the pose only.
  Bytes old = p;
  old[1] = 1;
  old.resize(3u + 1161u);
  ASSERT_EQ(parse(old, nullptr, GK_SVC_ROLE_CLIENT, back.get()), GK_SVC_OK);
  EXPECT_EQ(back->pose_motion.flags, 0u);
  EXPECT_EQ(back->pose_motion.rates_known, 0u);
  EXPECT_EQ(back->body.pose.t_ns, m->body.pose.t_ns);
  old = p;
  old[1] = 1;
  EXPECT_EQ(parse(old), GK_SVC_ERR_LENGTH);
  // Refused bits, at their field's offset.
  const std::size_t flags_at = 3u + 1161u;
  Bytes bad = p;
  bad[flags_at] = 0x04;
  gk_svc_error error{};
  EXPECT_EQ(parse(bad, &error, GK_SVC_ROLE_CLIENT, back.get()), GK_SVC_ERR_FIELD);
  EXPECT_STREQ(error.field, "POSE.motion.flags");
  EXPECT_EQ(error.offset, flags_at);
  bad = p;
  bad[flags_at + 7] = 0x10;  // bit 28: no such joint
  EXPECT_EQ(parse(bad, &error, GK_SVC_ROLE_CLIENT, back.get()), GK_SVC_ERR_FIELD);
  EXPECT_STREQ(error.field, "POSE.motion.rates_known");
  // A newer minor's flag: ignored.
  Bytes newer = p;
  newer[1] = GK_SVC_VERSION_MINOR + 1;
  newer[flags_at] = 0x07;
  ASSERT_EQ(parse(newer, nullptr, GK_SVC_ROLE_CLIENT, back.get()), GK_SVC_OK);
  EXPECT_EQ(back->pose_motion.flags, GK_SVC_MOTION_ALL);
  // The encoder refuses what the decoder refuses.
  m->pose_motion.flags = 0x04;
  Bytes out(GK_SVC_MAX_PACKET_BYTES);
  size_t len = 0;
  EXPECT_EQ(gk_svc_serialize(out.data(), out.size(), &len, m.get()), GK_SVC_ERR_FIELD);
}

void fill_text(char *s, std::size_t capacity, char c) {
  std::memset(s, c, capacity - 1);
  s[capacity - 1] = '\0';
}

// Every type and every REQUEST/REPLY operation, with each string at its longest: serialize,
// parse, serialize again gives the same bytes, and the fields read back.
TEST(ServiceProtoRoundTrip, EveryMessageAndOperationRoundTripsAtItsLongest) {
  std::mt19937_64 rng(4);
  std::vector<std::unique_ptr<gk_svc_message>> all;
  {
    auto m = new_message(GK_SVC_MSG_HELLO);
    m->body.hello.wants = GK_SVC_WANT_ALL;
    m->body.hello.sides = GK_SVC_SIDES_ALL;
    m->body.hello.has_token = 1;
    for (int i = 0; i < GK_SVC_TOKEN_BYTES; ++i) m->body.hello.token[i] = static_cast<uint8_t>(i);
    fill_text(m->body.hello.client_name, sizeof m->body.hello.client_name, 'c');
    all.push_back(std::move(m));
  }
  {
    auto m = new_message(GK_SVC_MSG_WELCOME);
    gk_svc_welcome &w = m->body.welcome;
    w.client_id = 7;
    w.library_version = GK_MAKE_VERSION(0, 11, 0);
    w.wants = GK_SVC_WANT_FRAMES;
    w.sides = 2;
    fill_text(w.service_name, sizeof w.service_name, 's');
    fill_text(w.device_uri, sizeof w.device_uri, 'u');
    w.side[1].present = 1;
    w.side[1].link_state = GK_LINK_STATE_STREAMING;
    w.side[1].glove_info.struct_size = sizeof(gk_glove_info);
    w.side[1].glove_info.side = GK_SIDE_RIGHT;
    std::strcpy(w.side[1].glove_info.serial, "GK-R-0001");
    w.side[1].glove_info.unit_count = 18;
    w.side[1].glove_info.rate_hz = 100.0f;
    w.side[0].glove_info.struct_size = sizeof(gk_glove_info);
    all.push_back(std::move(m));
  }
  {
    auto m = new_message(GK_SVC_MSG_REFUSED);
    m->body.refused.reason = GK_SVC_REFUSED_TOKEN;
    fill_text(m->body.refused.text, sizeof m->body.refused.text, 'r');
    all.push_back(std::move(m));
  }
  {
    auto m = new_message(GK_SVC_MSG_LINK_STATE);
    m->body.link_state.side = 1;
    m->body.link_state.state = GK_LINK_STATE_WRONG_GLOVE;
    std::strcpy(m->body.link_state.text, "gloves swapped: GK-L-1 \xE2\x86\x92 GK-L-2");
    all.push_back(std::move(m));
  }
  {
    auto m = new_message(GK_SVC_MSG_GAP);
    m->body.gap = {1, GK_SVC_STREAM_POSES, 12, 3456};
    all.push_back(std::move(m));
  }
  {
    auto m = new_message(GK_SVC_MSG_EVENT);
    m->body.event.kind = GK_SVC_EVENT_CALIBRATION_FINISHED;
    m->body.event.client_id = 3;
    m->body.event.result = GK_ERROR_CALIBRATION_FAILED;
    fill_text(m->body.event.text, sizeof m->body.event.text, 'e');
    all.push_back(std::move(m));
  }
  for (gk_svc_type t : {GK_SVC_MSG_PING, GK_SVC_MSG_PONG}) {
    auto m = new_message(t);
    m->body.ping = {0xFEDCBA9876543210ull, -5};
    all.push_back(std::move(m));
  }
  {
    auto m = new_message(GK_SVC_MSG_BYE);
    m->body.bye.reason = GK_SVC_BYE_SHUTDOWN;
    std::strcpy(m->body.bye.text, "glovekitd stops");
    all.push_back(std::move(m));
  }
  for (std::uint16_t op = 1; op <= GK_SVC_OP_LAST; ++op) {
    auto q = new_message(GK_SVC_MSG_REQUEST);
    q->body.request.request_id = 1000u + op;
    q->body.request.op = op;
    gk_svc_request_args &a = q->body.request.args;
    a.side = 1;
    a.segment = 17;
    a.kind = GK_CALIBRATION_POSE;
    a.convention = 1;
    a.limit_mode = 1;
    a.flags = GK_CALIBRATION_FLAG_AUTO_FINISH;
    a.dof = 26;
    a.lower_rad = -1.5f;
    a.upper_rad = 2.5f;
    a.timeout_ns = 3000000000;
    fill_text(a.text, sizeof a.text, 'p');
    a.measurements = GK_BODY_MEASUREMENTS_INIT;
    a.geometry.struct_size = sizeof a.geometry;
    a.geometry.joint_radius_m[25] = 0.01f;
    a.geometry.thumb_cmc_m[2] = -0.02f;
    all.push_back(std::move(q));

    auto r = new_message(GK_SVC_MSG_REPLY);
    gk_svc_reply &v = r->body.reply;
    v.request_id = 1000u + op;
    v.op = op;
    v.result = op % 2 == 0 ? GK_OK : GK_ERROR_BAD_STATE;
    fill_text(v.message, sizeof v.message, 'm');
    v.has_payload = 1;
    switch (op) {
      case GK_SVC_OP_GET_GLOVE_INFO:
        v.payload.glove_info.struct_size = sizeof(gk_glove_info);
        fill_text(v.payload.glove_info.serial, GK_SERIAL_CAPACITY, 'g');
        break;
      case GK_SVC_OP_GET_STATS:
        v.payload.stats.rate_hz = 99.5;
        v.payload.stats.unit_flags[17] = 0xFFFFFFFFu;
        break;
      case GK_SVC_OP_GET_LINK_STATE:
        v.payload.value = GK_LINK_STATE_ENDED;
        break;
      case GK_SVC_OP_GET_LATEST_FRAME:
        v.payload.frame = tricky_frame(rng);
        break;
      case GK_SVC_OP_GET_LATEST_POSE:
        v.payload.pose = tricky_pose(rng);
        break;
      case GK_SVC_OP_CALIB_STATUS:
        v.payload.calibration_status.kind = GK_CALIBRATION_SENSORS;
        fill_text(v.payload.calibration_status.reason, 128, 'w');
        break;
      case GK_SVC_OP_CALIB_FINISH:
      case GK_SVC_OP_CALIB_REPORT: {
        gk_calibration_report &rep = v.payload.calibration_report;
        rep.kind = GK_CALIBRATION_POSE;
        fill_text(rep.message, sizeof rep.message, 'x');
        for (auto &side : rep.units)
          for (auto &u : side) fill_text(u.reason, sizeof u.reason, 'y');
        break;
      }
      case GK_SVC_OP_CALIB_UNIT_DETAIL:
        v.payload.unit_detail.segment = GK_SEGMENT_LITTLE_DISTAL;
        v.payload.unit_detail.result_kind = GK_CALIBRATION_GYRO_BIAS;
        fill_text(v.payload.unit_detail.reason, 96, 'z');
        break;
      case GK_SVC_OP_CALIB_INFO: {
        gk_calibration_info &ci = v.payload.calibration_info;
        ci.source = GK_CALIBRATION_SOURCE_DEVICE_FACTORY;
        ci.pose_source = GK_CALIBRATION_SOURCE_SESSION;
        fill_text(ci.created_utc, sizeof ci.created_utc, '1');
        fill_text(ci.path, sizeof ci.path, '/');
        fill_text(ci.message, sizeof ci.message, 'q');
        break;
      }
      case GK_SVC_OP_GET_BODY_MEASUREMENTS:
        v.payload.measurements = GK_BODY_MEASUREMENTS_INIT;
        break;
      case GK_SVC_OP_GET_HAND_GEOMETRY:
        v.payload.geometry.finger_mcp_m[3][2] = -0.07f;
        break;
      case GK_SVC_OP_GET_ANGLE_CONVENTION:
        v.payload.value = GK_ANGLE_CONVENTION_ANATOMICAL;
        break;
      case GK_SVC_OP_GET_LIMIT_MODE:
        v.payload.value = GK_LIMIT_MODE_MEASURE;
        break;
      case GK_SVC_OP_GET_JOINT_LIMIT:
        v.payload.limit = {-0.5f, 1.25f};
        break;
      case GK_SVC_OP_RECENTER:
        v.payload.heading_change_rad = -0.0f;
        break;
      default:
        v.has_payload = 0;
        break;
    }
    all.push_back(std::move(r));
  }
  for (const auto &m : all) {
    const Bytes packet = packet_of(*m);
    ASSERT_FALSE(packet.empty()) << gk_svc_type_string(m->type);
    ASSERT_LE(packet.size(), static_cast<std::size_t>(GK_SVC_MAX_PACKET_BYTES));
    auto back = std::make_unique<gk_svc_message>();
    gk_svc_error e;
    ASSERT_EQ(parse(packet, &e, GK_SVC_ROLE_ANY, back.get()), GK_SVC_OK)
        << gk_svc_type_string(m->type) << " " << gk_svc_result_string(e.result) << " " << e.field;
    EXPECT_EQ(back->type, m->type);
    EXPECT_EQ(back->major, GK_SVC_VERSION_MAJOR);
    EXPECT_EQ(back->minor, GK_SVC_VERSION_MINOR);
    EXPECT_EQ(packet_of(*back), packet) << gk_svc_type_string(m->type);
  }
  // A few fields read back, beyond the byte equality.
  auto back = std::make_unique<gk_svc_message>();
  ASSERT_EQ(parse(packet_of(*all[1]), nullptr, GK_SVC_ROLE_CLIENT, back.get()), GK_SVC_OK);
  EXPECT_STREQ(back->body.welcome.side[1].glove_info.serial, "GK-R-0001");
  EXPECT_EQ(back->body.welcome.side[1].glove_info.struct_size, sizeof(gk_glove_info));
  EXPECT_EQ(std::strlen(back->body.welcome.device_uri), GK_URI_CAPACITY - 1u);
  ASSERT_EQ(parse(packet_of(*all[3]), nullptr, GK_SVC_ROLE_CLIENT, back.get()), GK_SVC_OK);
  EXPECT_STREQ(back->body.link_state.text, "gloves swapped: GK-L-1 \xE2\x86\x92 GK-L-2");
}

TEST(ServiceProtoRoundTrip, LargestMessagesFitThePacketLimit) {
  // The REPLY of CALIB_FINISH with every text at its longest is the largest message.
  auto r = new_message(GK_SVC_MSG_REPLY);
  r->body.reply.op = GK_SVC_OP_CALIB_FINISH;
  r->body.reply.has_payload = 1;
  fill_text(r->body.reply.message, GK_SVC_MESSAGE_CAPACITY, 'm');
  gk_calibration_report &rep = r->body.reply.payload.calibration_report;
  fill_text(rep.message, sizeof rep.message, 'x');
  for (auto &side : rep.units)
    for (auto &u : side) fill_text(u.reason, sizeof u.reason, 'y');
  const Bytes packet = packet_of(*r);
  EXPECT_EQ(packet.size(), 4875u);  // docs/service-protocol.md "Layers"
  EXPECT_EQ(packet.size(), 3u + 4 + 2 + 4 + 514 + 1 + (1 + 4 + 4 + 514 + 8 + 36 * (8 + 98)));
  EXPECT_LT(packet.size(), static_cast<std::size_t>(GK_SVC_MAX_PACKET_BYTES));
  EXPECT_LE(encode(*r).size(), static_cast<std::size_t>(GK_SVC_MAX_FRAME_BYTES));
}

// ---- the worked example of docs/service-protocol.md ----------------------------------------

TEST(ServiceProtoGolden, PingOfTheDocumentEncodesToItsBytes) {
  auto m = new_message(GK_SVC_MSG_PING);
  m->body.ping.nonce = 0x0102030405060708ull;
  m->body.ping.t_ns = 1000000000;
  const Bytes packet{0x01, 0x03, 0x03, 0x08, 0x07, 0x06, 0x05, 0x04, 0x03, 0x02,
                     0x01, 0x00, 0xCA, 0x9A, 0x3B, 0x00, 0x00, 0x00, 0x00};
  EXPECT_EQ(packet_of(*m), packet);
  EXPECT_EQ(gk::service_test::crc32c_reference(packet.data(), packet.size()), 0x389F2F7Au);
  // COBS: each zero of packet || CRC becomes the code byte of the block that it ends.
  const Bytes wire{0x00, 0x0C, 0x01, 0x03, 0x03, 0x08, 0x07, 0x06, 0x05, 0x04, 0x03, 0x02, 0x01,
                   0x04, 0xCA, 0x9A, 0x3B, 0x01, 0x01, 0x01, 0x05, 0x7A, 0x2F, 0x9F, 0x38, 0x00};
  EXPECT_EQ(encode(*m), frame_reference(packet));
  EXPECT_EQ(encode(*m), wire);
  // The same PING from a 1.2, a 1.1 and a 1.0 sender (the document's note): their minor, their
  // CRC, and 1.2's frame.
  Bytes old_packet = packet;
  old_packet[1] = 0x02;
  EXPECT_EQ(gk::service_test::crc32c_reference(old_packet.data(), old_packet.size()), 0x37F62D51u);
  EXPECT_EQ(frame_reference(old_packet),
            (Bytes{0x00, 0x0C, 0x01, 0x02, 0x03, 0x08, 0x07, 0x06, 0x05, 0x04, 0x03, 0x02, 0x01,
                   0x04, 0xCA, 0x9A, 0x3B, 0x01, 0x01, 0x01, 0x05, 0x51, 0x2D, 0xF6, 0x37, 0x00}));
  old_packet[1] = 0x01;
  EXPECT_EQ(gk::service_test::crc32c_reference(old_packet.data(), old_packet.size()), 0x264D2B2Cu);
  old_packet[1] = 0x00;
  EXPECT_EQ(gk::service_test::crc32c_reference(old_packet.data(), old_packet.size()), 0x29242907u);
}

TEST(ServiceProtoGolden, HelloWithoutTokenIsLaidOutAsDocumented) {
  auto m = new_message(GK_SVC_MSG_HELLO);
  m->body.hello.wants = GK_SVC_WANT_FRAMES | GK_SVC_WANT_EVENTS;
  m->body.hello.sides = GK_SVC_SIDES_ALL;
  m->body.hello.caps = GK_SVC_CAP_RING;
  std::strcpy(m->body.hello.client_name, "cli");
  Bytes expect{0x01, 0x03, 0x01, 0x47, 0x4B, 0x53, 0x56, 0x05, 0x00, 0x00, 0x00, 0x03, 0x00};
  expect.insert(expect.end(), 32, 0x00);
  expect.insert(expect.end(), {0x04, 0x00, 0x63, 0x6C, 0x69, 0x00, 0x01, 0x00, 0x00, 0x00});
  EXPECT_EQ(packet_of(*m), expect);
}

// Minor 1 appended HELLO's and WELCOME's caps: a 1.0 packet without them still parses (caps 0),
// and a newer minor's caps bits that 1.1 does not know are dropped, not refused.
TEST(ServiceProtoVersion, CapsOfMinorOneAreReadOnlyFromMinorOneOrNewer) {
  auto m = new_message(GK_SVC_MSG_HELLO);
  m->body.hello.wants = GK_SVC_WANT_FRAMES;
  m->body.hello.sides = GK_SVC_SIDES_ALL;
  m->body.hello.caps = GK_SVC_CAP_RING;
  std::strcpy(m->body.hello.client_name, "old");
  Bytes p = packet_of(*m);
  auto back = std::make_unique<gk_svc_message>();
  ASSERT_EQ(parse(p, nullptr, GK_SVC_ROLE_SERVICE, back.get()), GK_SVC_OK);
  EXPECT_EQ(back->body.hello.caps, GK_SVC_CAP_RING);
  // As a 1.0 client writes it: minor 0, no caps.
  Bytes old = p;
  old[1] = 0;
  old.resize(old.size() - 4);
  ASSERT_EQ(parse(old, nullptr, GK_SVC_ROLE_SERVICE, back.get()), GK_SVC_OK);
  EXPECT_EQ(back->body.hello.caps, 0u);
  EXPECT_STREQ(back->body.hello.client_name, "old");
  // A 1.0 packet that carries the caps anyway has trailing bytes.
  old = p;
  old[1] = 0;
  EXPECT_EQ(parse(old), GK_SVC_ERR_LENGTH);
  // A newer minor: unknown caps bits are ignored.
  Bytes newer = p;
  newer[1] = GK_SVC_VERSION_MINOR + 1;
  newer[newer.size() - 4] = 0xFF;
  ASSERT_EQ(parse(newer, nullptr, GK_SVC_ROLE_SERVICE, back.get()), GK_SVC_OK);
  EXPECT_EQ(back->body.hello.caps, GK_SVC_CAP_ALL);
  // The encoder refuses caps this version does not have.
  m->body.hello.caps = 0x80;
  Bytes out(GK_SVC_MAX_PACKET_BYTES);
  size_t len = 0;
  EXPECT_EQ(gk_svc_serialize(out.data(), out.size(), &len, m.get()), GK_SVC_ERR_FIELD);
}

// ---- refusals: framing --------------------------------------------------------------------

Bytes ping_packet() {
  auto m = new_message(GK_SVC_MSG_PING);
  m->body.ping = {42, 43};
  return packet_of(*m);
}

gk_svc_error decode_one_refusal(const Bytes &wire, gk_svc_role role = GK_SVC_ROLE_ANY) {
  auto d = new_decoder(role);
  Decoded got = decode_all(*d, wire);
  EXPECT_EQ(got.messages.size(), 0u);
  EXPECT_EQ(got.errors.size(), 1u);
  EXPECT_EQ(d->stats.refused, 1u);
  return got.errors.empty() ? gk_svc_error{} : got.errors[0];
}

TEST(ServiceProtoRefusal, BadCrcIsRefusedAndTheNextFrameStillArrives) {
  Bytes wire = frame_reference(ping_packet(), /*corrupt_crc=*/true);
  const Bytes good = frame_reference(ping_packet());
  wire.insert(wire.end(), good.begin() + 1, good.end());  // shares the delimiter
  auto d = new_decoder(GK_SVC_ROLE_SERVICE);
  const Decoded got = decode_all(*d, wire);
  ASSERT_EQ(got.errors.size(), 1u);
  EXPECT_EQ(got.errors[0].result, GK_SVC_ERR_CRC);
  ASSERT_EQ(got.messages.size(), 1u);
  EXPECT_EQ(got.messages[0].body.ping.nonce, 42u);
  EXPECT_EQ(d->stats.crc_errors, 1u);
  EXPECT_EQ(d->stats.messages, 1u);
}

TEST(ServiceProtoRefusal, BadCobsIsRefused) {
  // A code byte that runs past the end of the frame.
  const Bytes wire{0x00, 0x20, 0x01, 0x02, 0x03, 0x00};
  EXPECT_EQ(decode_one_refusal(wire).result, GK_SVC_ERR_COBS);
  // A frame too short for header and CRC.
  EXPECT_EQ(decode_one_refusal({0x00, 0x03, 0x01, 0x01, 0x00}).result, GK_SVC_ERR_COBS);
}

TEST(ServiceProtoRefusal, TooLongIsRefusedWithoutBufferingItAndTheNextArrives) {
  Bytes big(GK_SVC_MAX_PACKET_BYTES + 1, 0x11);
  big[0] = 1;
  big[1] = 0;
  big[2] = GK_SVC_MSG_PING;
  Bytes wire = frame_reference(big);
  const Bytes good = frame_reference(ping_packet());
  wire.insert(wire.end(), good.begin() + 1, good.end());
  for (std::size_t chunk : {std::size_t{0}, std::size_t{1}, std::size_t{333}}) {
    auto d = new_decoder(GK_SVC_ROLE_SERVICE);
    const Decoded got = decode_all(*d, wire, chunk);
    ASSERT_EQ(got.errors.size(), 1u) << chunk;
    EXPECT_EQ(got.errors[0].result, GK_SVC_ERR_TOO_LONG);
    ASSERT_EQ(got.messages.size(), 1u) << chunk;
    EXPECT_EQ(d->stats.too_long, 1u);
  }
  // A packet at the limit is framed; one byte more is refused by the parser too.
  gk_svc_error e;
  EXPECT_EQ(parse(big, &e), GK_SVC_ERR_TOO_LONG);
  // An endless frame (no delimiter ever) is refused once, then skipped.
  auto d = new_decoder(GK_SVC_ROLE_SERVICE);
  Bytes endless(3 * GK_SVC_MAX_FRAME_BYTES, 0x42);
  endless[0] = 0;
  const Decoded got = decode_all(*d, endless, 1000);
  EXPECT_EQ(got.errors.size(), 1u);
  EXPECT_EQ(d->stats.too_long, 1u);
}

TEST(ServiceProtoRefusal, PartialFrameAtTheEndIsReportedByFinish) {
  auto d = new_decoder(GK_SVC_ROLE_SERVICE);
  Bytes wire = frame_reference(ping_packet());
  wire.pop_back();
  const Decoded got = decode_all(*d, wire);
  EXPECT_TRUE(got.messages.empty());
  EXPECT_EQ(gk_svc_decoder_finish(d.get()), 1);
  EXPECT_EQ(gk_svc_decoder_finish(d.get()), 0);
}

// ---- refusals: content --------------------------------------------------------------------

TEST(ServiceProtoRefusal, UnknownTypeIsRefused) {
  Bytes p = ping_packet();
  p[2] = 0x3E;
  gk_svc_error e;
  EXPECT_EQ(parse(p, &e), GK_SVC_ERR_UNKNOWN_TYPE);
  EXPECT_EQ(e.type, 0x3E);
  EXPECT_EQ(decode_one_refusal(frame_reference(p)).result, GK_SVC_ERR_UNKNOWN_TYPE);
}

TEST(ServiceProtoRefusal, WrongLengthIsRefusedShortOrLong) {
  Bytes p = ping_packet();
  p.pop_back();
  gk_svc_error e;
  EXPECT_EQ(parse(p, &e), GK_SVC_ERR_LENGTH);
  EXPECT_STREQ(e.field, "PING.t_ns");
  p = ping_packet();
  p.push_back(0);  // trailing byte from a peer of the same minor
  EXPECT_EQ(parse(p, &e), GK_SVC_ERR_LENGTH);
  EXPECT_STREQ(e.field, "trailing bytes");
  EXPECT_EQ(e.offset, p.size() - 1);
  EXPECT_EQ(parse({0x01, 0x00}, &e), GK_SVC_ERR_LENGTH);
}

TEST(ServiceProtoRefusal, NewerMinorIsAcceptedAndItsAppendedFieldsIgnored) {
  Bytes p = ping_packet();
  p[1] = GK_SVC_VERSION_MINOR + 1;
  p.insert(p.end(), {0xAA, 0xBB, 0xCC});
  auto m = std::make_unique<gk_svc_message>();
  ASSERT_EQ(parse(p, nullptr, GK_SVC_ROLE_SERVICE, m.get()), GK_SVC_OK);
  EXPECT_EQ(m->minor, GK_SVC_VERSION_MINOR + 1);
  EXPECT_EQ(m->body.ping.nonce, 42u);
  EXPECT_EQ(m->body.ping.t_ns, 43);
  // Its fields must still all be there.
  p.resize(p.size() - 4);
  EXPECT_EQ(parse(p), GK_SVC_ERR_LENGTH);
}

TEST(ServiceProtoRefusal, MajorFromTheFutureIsRefusedNamingIt) {
  auto hello = new_message(GK_SVC_MSG_HELLO);
  std::strcpy(hello->body.hello.client_name, "future");
  Bytes p = packet_of(*hello);
  p[0] = GK_SVC_VERSION_MAJOR + 1;
  p[1] = 7;
  gk_svc_error e;
  auto m = std::make_unique<gk_svc_message>();
  EXPECT_EQ(parse(p, &e, GK_SVC_ROLE_SERVICE, m.get()), GK_SVC_ERR_VERSION);
  EXPECT_EQ(e.major, GK_SVC_VERSION_MAJOR + 1);
  EXPECT_EQ(e.minor, 7);
  EXPECT_EQ(e.type, GK_SVC_MSG_HELLO);
  EXPECT_EQ(m->major, GK_SVC_VERSION_MAJOR + 1);  // for the REFUSED VERSION reply
  EXPECT_EQ(m->type, GK_SVC_MSG_NONE);
  auto d = new_decoder(GK_SVC_ROLE_SERVICE);
  decode_all(*d, frame_reference(p));
  EXPECT_EQ(d->stats.version_errors, 1u);
}

TEST(ServiceProtoRefusal, RefusedOfAnotherMajorIsStillRead) {
  // REFUSED's layout is frozen: a client learns why a newer service refused it, whatever the
  // reason value and whatever that major appends.
  Bytes p{0x05, 0x02, GK_SVC_MSG_REFUSED, 0x09, 0x04, 0x00, 'o', 'l', 'd', 0x00, 0xEE};
  auto m = std::make_unique<gk_svc_message>();
  ASSERT_EQ(parse(p, nullptr, GK_SVC_ROLE_CLIENT, m.get()), GK_SVC_OK);
  EXPECT_EQ(m->major, 5);
  EXPECT_EQ(m->body.refused.reason, 9);
  EXPECT_STREQ(m->body.refused.text, "old");
}

TEST(ServiceProtoRefusal, BadEnumValuesAreRefusedNamingTheField) {
  std::mt19937_64 rng(5);
  auto m = new_message(GK_SVC_MSG_FRAME);
  m->body.frame = tricky_frame(rng);
  Bytes p = packet_of(*m);
  p[3] = 2;  // side
  gk_svc_error e;
  EXPECT_EQ(parse(p, &e), GK_SVC_ERR_ENUM);
  EXPECT_STREQ(e.field, "FRAME.side");
  EXPECT_EQ(e.offset, 3u);

  auto l = new_message(GK_SVC_MSG_LINK_STATE);
  Bytes lp = packet_of(*l);
  lp[4] = GK_LINK_STATE_WRONG_GLOVE + 1;
  EXPECT_EQ(parse(lp, &e), GK_SVC_ERR_ENUM);
  EXPECT_STREQ(e.field, "LINK_STATE.state");

  auto r = new_message(GK_SVC_MSG_REFUSED);
  r->body.refused.reason = GK_SVC_REFUSED_FULL;
  Bytes rp = packet_of(*r);
  rp[3] = 0;
  EXPECT_EQ(parse(rp, &e), GK_SVC_ERR_ENUM);
  rp[3] = GK_SVC_REFUSED_PERMISSION + 1;
  EXPECT_EQ(parse(rp, &e), GK_SVC_ERR_ENUM);
  EXPECT_STREQ(e.field, "REFUSED.reason");

  auto ev = new_message(GK_SVC_MSG_EVENT);
  ev->body.event.kind = GK_SVC_EVENT_RECORDING_STARTED;
  Bytes evp = packet_of(*ev);
  evp[8] = 0x01;  // result 1: no gk_result is positive
  EXPECT_EQ(parse(evp, &e), GK_SVC_ERR_ENUM);
  EXPECT_STREQ(e.field, "EVENT.result");

  auto q = new_message(GK_SVC_MSG_REQUEST);
  q->body.request.op = GK_SVC_OP_CALIB_UNIT_DETAIL;
  Bytes qp = packet_of(*q);
  qp[10] = 18;  // segment
  EXPECT_EQ(parse(qp, &e), GK_SVC_ERR_ENUM);
  EXPECT_STREQ(e.field, "REQUEST.segment");
  EXPECT_EQ(e.op, GK_SVC_OP_CALIB_UNIT_DETAIL);
}

TEST(ServiceProtoRefusal, UnknownOperationAndStrayPayloadAreRefused) {
  auto q = new_message(GK_SVC_MSG_REQUEST);
  q->body.request.op = GK_SVC_OP_CALIB_CANCEL;
  Bytes p = packet_of(*q);
  p[7] = GK_SVC_OP_LAST + 1;
  gk_svc_error e;
  EXPECT_EQ(parse(p, &e), GK_SVC_ERR_UNKNOWN_OP);
  EXPECT_EQ(e.op, GK_SVC_OP_LAST + 1);
  p[7] = 0;
  EXPECT_EQ(parse(p, &e), GK_SVC_ERR_UNKNOWN_OP);

  auto r = new_message(GK_SVC_MSG_REPLY);
  r->body.reply.op = GK_SVC_OP_CALIB_CANCEL;
  Bytes rp = packet_of(*r);
  rp.back() = 1;  // has_payload on an operation without one
  EXPECT_EQ(parse(rp, &e), GK_SVC_ERR_FIELD);
  EXPECT_STREQ(e.field, "REPLY.has_payload");
  rp.back() = 2;
  EXPECT_EQ(parse(rp, &e), GK_SVC_ERR_FIELD);
}

TEST(ServiceProtoRefusal, HelloWithBadMagicWantsOrSidesIsRefused) {
  auto h = new_message(GK_SVC_MSG_HELLO);
  const Bytes good = packet_of(*h);
  gk_svc_error e;
  Bytes p = good;
  p[3] = 'X';
  EXPECT_EQ(parse(p, &e), GK_SVC_ERR_FIELD);
  EXPECT_STREQ(e.field, "HELLO.magic");
  p = good;
  p[7] = 0x08;
  EXPECT_EQ(parse(p, &e), GK_SVC_ERR_FIELD);
  EXPECT_STREQ(e.field, "HELLO.wants");
  p = good;
  p[11] = 0x04;
  EXPECT_EQ(parse(p, &e), GK_SVC_ERR_FIELD);
  EXPECT_STREQ(e.field, "HELLO.sides");
  p = good;
  p[12] = 2;
  EXPECT_EQ(parse(p, &e), GK_SVC_ERR_FIELD);
  EXPECT_STREQ(e.field, "HELLO.has_token");
}

TEST(ServiceProtoRefusal, FrameWithMoreThan18UnitsIsRefused) {
  std::mt19937_64 rng(6);
  auto m = new_message(GK_SVC_MSG_FRAME);
  m->body.frame = tricky_frame(rng);
  Bytes p = packet_of(*m);
  p[16] = 19;
  gk_svc_error e;
  EXPECT_EQ(parse(p, &e), GK_SVC_ERR_FIELD);
  EXPECT_STREQ(e.field, "FRAME.unit_count");
  m->body.frame.unit_count = 19;
  EXPECT_TRUE(packet_of(*m).empty());  // the encoder refuses it too
}

// LINK_STATE with its text replaced by @p raw (u16 length and bytes as given), then the
// ring_head of minor 2 (0).
Bytes link_state_with_text(const Bytes &raw) {
  Bytes p{GK_SVC_VERSION_MAJOR, GK_SVC_VERSION_MINOR, GK_SVC_MSG_LINK_STATE, 0, 2};
  p.insert(p.end(), raw.begin(), raw.end());
  p.insert(p.end(), 8, 0);
  return p;
}

TEST(ServiceProtoRoundTrip, LinkStateAndEventCarryTheRingHeadFromMinorTwo) {
  auto back = std::make_unique<gk_svc_message>();
  // Minors 0 and 1 (0.12.0) end with the text: no ring position (0).
  for (uint8_t minor : {uint8_t{0}, uint8_t{1}}) {
    Bytes old{GK_SVC_VERSION_MAJOR, minor, GK_SVC_MSG_LINK_STATE, 0, 2, 0x01, 0x00, 0x00};
    ASSERT_EQ(parse(old, nullptr, GK_SVC_ROLE_CLIENT, back.get()), GK_SVC_OK) << int{minor};
    EXPECT_EQ(back->body.link_state.ring_head, 0u);
    old.insert(old.end(), 8, 0);  // a ring_head in a minor that has none: trailing bytes
    EXPECT_EQ(parse(old), GK_SVC_ERR_LENGTH) << int{minor};
  }
  // Minor 2 without it: short.
  Bytes short2{GK_SVC_VERSION_MAJOR, 2, GK_SVC_MSG_LINK_STATE, 0, 2, 0x01, 0x00, 0x00};
  gk_svc_error e{};
  EXPECT_EQ(parse(short2, &e), GK_SVC_ERR_LENGTH);
  EXPECT_STREQ(e.field, "LINK_STATE.ring_head");
  auto l = new_message(GK_SVC_MSG_LINK_STATE);
  l->body.link_state.state = GK_LINK_STATE_ENDED;
  l->body.link_state.ring_head = 0x0102030405060708ull;
  ASSERT_EQ(parse(packet_of(*l), nullptr, GK_SVC_ROLE_CLIENT, back.get()), GK_SVC_OK);
  EXPECT_EQ(back->body.link_state.ring_head, 0x0102030405060708ull);
  auto ev = new_message(GK_SVC_MSG_EVENT);
  ev->body.event.kind = GK_SVC_EVENT_CALIBRATION_FINISHED;
  ev->body.event.ring_head = 77;
  ASSERT_EQ(parse(packet_of(*ev), nullptr, GK_SVC_ROLE_CLIENT, back.get()), GK_SVC_OK);
  EXPECT_EQ(back->body.event.ring_head, 77u);
}

TEST(ServiceProtoRoundTrip, EncodeAsAnOlderMinorLeavesOutItsLaterFields) {
  // What the service sends a client of an older minor: that minor in the header, the fields
  // appended later left out, byte for byte the older packet (1.1: LINK_STATE without ring_head).
  auto l = new_message(GK_SVC_MSG_LINK_STATE);
  l->body.link_state.state = GK_LINK_STATE_ENDED;
  std::strcpy(l->body.link_state.text, "ok");
  l->body.link_state.ring_head = 99;
  std::vector<uint8_t> wire(GK_SVC_MAX_FRAME_BYTES);
  size_t len = 0;
  ASSERT_EQ(gk_svc_encode_as(wire.data(), wire.size(), &len, l.get(), 1), GK_SVC_OK);
  auto back = std::make_unique<gk_svc_message>();
  auto decoder = std::make_unique<gk_svc_decoder>();
  gk_svc_decoder_init(decoder.get(), GK_SVC_ROLE_CLIENT);
  const uint8_t *cursor = wire.data();
  size_t left = len;
  gk_svc_error e{};
  ASSERT_EQ(gk_svc_decoder_next(decoder.get(), &cursor, &left, back.get(), &e), GK_SVC_NEXT_MESSAGE)
      << gk_svc_result_string(e.result) << " " << e.field;
  EXPECT_EQ(back->minor, 1);
  EXPECT_EQ(back->body.link_state.ring_head, 0u);
  EXPECT_STREQ(back->body.link_state.text, "ok");
  // The same in ours: 8 bytes more (ring_head), one frame of COBS overhead apart at most.
  size_t ours = 0;
  ASSERT_EQ(gk_svc_encode(wire.data(), wire.size(), &ours, l.get()), GK_SVC_OK);
  EXPECT_GE(ours, len + 8);
  // HELLO of minor 0: no caps.
  auto h = new_message(GK_SVC_MSG_HELLO);
  h->body.hello.caps = GK_SVC_CAP_RING;
  std::vector<uint8_t> packet(GK_SVC_MAX_PACKET_BYTES);
  ASSERT_EQ(gk_svc_serialize(packet.data(), packet.size(), &ours, h.get()), GK_SVC_OK);
  ASSERT_EQ(gk_svc_encode_as(wire.data(), wire.size(), &len, h.get(), 0), GK_SVC_OK);
  gk_svc_decoder_init(decoder.get(), GK_SVC_ROLE_SERVICE);
  cursor = wire.data();
  left = len;
  ASSERT_EQ(gk_svc_decoder_next(decoder.get(), &cursor, &left, back.get(), &e),
            GK_SVC_NEXT_MESSAGE);
  EXPECT_EQ(back->minor, 0);
  EXPECT_EQ(back->body.hello.caps, 0u);
  // A minor newer than ours cannot be written.
  EXPECT_EQ(gk_svc_encode_as(wire.data(), wire.size(), &len, h.get(), GK_SVC_VERSION_MINOR + 1),
            GK_SVC_ERR_INVALID_ARGUMENT);
}

TEST(ServiceProtoRefusal, BadStringsAreRefused) {
  gk_svc_error e;
  ASSERT_EQ(parse(link_state_with_text({0x03, 0x00, 'o', 'k', 0x00})), GK_SVC_OK);
  ASSERT_EQ(parse(link_state_with_text({0x01, 0x00, 0x00})), GK_SVC_OK);  // ""
  const std::vector<Bytes> bad = {
      {0x02, 0x00, 'n', 'o'},                      // not NUL-terminated
      {0x00, 0x00},                                // no byte at all, no NUL
      {0x04, 0x00, 'a', 0x00, 'b', 0x00},          // a NUL inside
      {0x03, 0x00, 0xC0, 0xAF, 0x00},              // overlong '/'
      {0x04, 0x00, 0xED, 0xA0, 0x80, 0x00},        // a UTF-16 surrogate
      {0x03, 0x00, 0xE2, 0x86, 0x00},              // a character cut short
      {0x02, 0x00, 0xFF, 0x00},                    // not UTF-8 at all
      {0x05, 0x00, 0xF4, 0x90, 0x80, 0x80, 0x00},  // above U+10FFFF
  };
  for (const Bytes &raw : bad) {
    EXPECT_EQ(parse(link_state_with_text(raw), &e), GK_SVC_ERR_STRING) << raw.size();
    EXPECT_STREQ(e.field, "LINK_STATE.text");
    EXPECT_EQ(e.offset, 5u);
  }
  // Longer than the field (257 bytes with the NUL for a 256-byte text).
  Bytes longer{0x01, 0x01};
  longer.insert(longer.end(), 256, 'a');
  longer.push_back(0);
  EXPECT_EQ(parse(link_state_with_text(longer), &e), GK_SVC_ERR_STRING);
  // The length runs past the packet.
  EXPECT_EQ(parse(link_state_with_text({0x20, 0x00, 'a', 0x00}), &e), GK_SVC_ERR_LENGTH);
}

TEST(ServiceProtoRefusal, MessagesTravellingTheWrongWayAreRefused) {
  std::mt19937_64 rng(7);
  auto f = new_message(GK_SVC_MSG_FRAME);
  f->body.frame = tricky_frame(rng);
  EXPECT_EQ(decode_one_refusal(encode(*f), GK_SVC_ROLE_SERVICE).result, GK_SVC_ERR_DIRECTION);
  auto h = new_message(GK_SVC_MSG_HELLO);
  EXPECT_EQ(decode_one_refusal(encode(*h), GK_SVC_ROLE_CLIENT).result, GK_SVC_ERR_DIRECTION);
}

TEST(ServiceProtoRefusal, ARefusedFrameDisturbsNothingAround) {
  // good, garbage, bad enum, good: two messages, two refusals, in every chunking.
  std::mt19937_64 rng(8);
  auto f = new_message(GK_SVC_MSG_FRAME);
  f->body.frame = tricky_frame(rng);
  Bytes bad = packet_of(*f);
  bad[3] = 7;
  Bytes wire = encode(*f);
  wire.insert(wire.end(), {0x13, 0x37, 0x00});
  const Bytes b2 = frame_reference(bad);
  wire.insert(wire.end(), b2.begin() + 1, b2.end());
  const Bytes g2 = encode(*f);
  wire.insert(wire.end(), g2.begin(), g2.end());
  for (std::size_t chunk : {std::size_t{0}, std::size_t{1}, std::size_t{7}, std::size_t{1000}}) {
    auto d = new_decoder(GK_SVC_ROLE_CLIENT);
    const Decoded got = decode_all(*d, wire, chunk);
    ASSERT_EQ(got.messages.size(), 2u) << chunk;
    ASSERT_EQ(got.errors.size(), 2u) << chunk;
    EXPECT_EQ(got.errors[0].result, GK_SVC_ERR_COBS);  // 13 37: not a frame
    EXPECT_EQ(got.errors[1].result, GK_SVC_ERR_ENUM);
    EXPECT_EQ(std::memcmp(&got.messages[1].body.frame, &f->body.frame, sizeof(gk_frame)), 0);
    EXPECT_EQ(d->stats.bytes_in, wire.size());
    EXPECT_EQ(d->stats.refused, 2u);
  }
}

// ---- encoder checks -----------------------------------------------------------------------

TEST(ServiceProtoEncoder, RefusesWhatTheDecoderWouldRefuse) {
  auto r = new_message(GK_SVC_MSG_REPLY);
  r->body.reply.op = GK_SVC_OP_CALIB_SAVE;
  r->body.reply.result = GK_ERROR_IO;
  std::strcpy(r->body.reply.message, "cannot write \xFF");
  Bytes out(GK_SVC_MAX_FRAME_BYTES);
  std::size_t n = 0;
  EXPECT_EQ(gk_svc_encode(out.data(), out.size(), &n, r.get()), GK_SVC_ERR_STRING);
  EXPECT_EQ(n, 0u);
  fill_text(r->body.reply.message, sizeof r->body.reply.message, 'a');
  r->body.reply.message[sizeof r->body.reply.message - 1] = 'a';  // no NUL in the field
  EXPECT_EQ(gk_svc_encode(out.data(), out.size(), &n, r.get()), GK_SVC_ERR_STRING);
  r->body.reply.message[0] = '\0';
  r->body.reply.result = 3;
  EXPECT_EQ(gk_svc_encode(out.data(), out.size(), &n, r.get()), GK_SVC_ERR_ENUM);
  r->body.reply.result = GK_OK;
  r->body.reply.has_payload = 1;  // CALIB_SAVE has none
  EXPECT_EQ(gk_svc_encode(out.data(), out.size(), &n, r.get()), GK_SVC_ERR_FIELD);
  r->body.reply.has_payload = 0;
  EXPECT_EQ(gk_svc_encode(out.data(), 5, &n, r.get()), GK_SVC_ERR_BUFFER_TOO_SMALL);
  EXPECT_EQ(gk_svc_encode(out.data(), out.size(), &n, r.get()), GK_SVC_OK);
  r->type = static_cast<gk_svc_type>(0x30);
  EXPECT_EQ(gk_svc_encode(out.data(), out.size(), &n, r.get()), GK_SVC_ERR_UNKNOWN_TYPE);
  EXPECT_EQ(gk_svc_encode(nullptr, 1, &n, r.get()), GK_SVC_ERR_INVALID_ARGUMENT);
  gk_frame f = GK_FRAME_INIT;
  f.side = static_cast<gk_side>(2);
  EXPECT_EQ(gk_svc_encode_frame(out.data(), out.size(), &n, &f), GK_SVC_ERR_ENUM);
}

TEST(ServiceProtoText, SanitizeMakesAnyTextEncodable) {
  char text[16];
  std::memcpy(text, "ab\xFF\xC3", 4);
  std::memcpy(text + 4, "\xA9z\xE2\x86", 4);  // "é" whole, then a character cut by the end
  std::memset(text + 8, 'x', 8);              // no NUL within the array
  gk_svc_text_sanitize(text, 12);
  EXPECT_STREQ(text, "ab?\xC3\xA9z??xxx");
  auto l = new_message(GK_SVC_MSG_LINK_STATE);
  std::strcpy(l->body.link_state.text, text);
  EXPECT_FALSE(packet_of(*l).empty());
  // A character cut by the capacity is replaced, not left half.
  char cut[5] = {'a', 'b', '\xE2', '\x86', '\x92'};
  gk_svc_text_sanitize(cut, sizeof cut);
  EXPECT_STREQ(cut, "ab??");
}

TEST(ServiceProtoToken, ConstantTimeCompareSaysEqualOnlyForTheSameBytes) {
  std::uint8_t a[GK_SVC_TOKEN_BYTES], b[GK_SVC_TOKEN_BYTES];
  for (int i = 0; i < GK_SVC_TOKEN_BYTES; ++i) a[i] = b[i] = static_cast<std::uint8_t>(i * 7);
  EXPECT_EQ(gk_svc_token_equal(a, b), 1);
  b[0] ^= 1;
  EXPECT_EQ(gk_svc_token_equal(a, b), 0);
  b[0] ^= 1;
  b[GK_SVC_TOKEN_BYTES - 1] ^= 0x80;
  EXPECT_EQ(gk_svc_token_equal(a, b), 0);
  EXPECT_EQ(gk_svc_token_equal(a, nullptr), 0);
}

TEST(ServiceProtoNames, EveryValueHasItsName) {
  for (int r = 0; r >= GK_SVC_ERR_UNKNOWN_OP; --r) {
    EXPECT_STRNE(gk_svc_result_string(static_cast<gk_svc_result>(r)), "GK_SVC_ERR_UNRECOGNIZED");
  }
  EXPECT_STREQ(gk_svc_result_string(static_cast<gk_svc_result>(-99)), "GK_SVC_ERR_UNRECOGNIZED");
  for (std::uint32_t op = 1; op <= GK_SVC_OP_LAST; ++op) {
    EXPECT_STRNE(gk_svc_op_string(op), "UNKNOWN") << op;
  }
  EXPECT_STREQ(gk_svc_op_string(GK_SVC_OP_CALIB_START), "CALIB_START");
  EXPECT_STREQ(gk_svc_op_string(GK_SVC_OP_LAST + 1), "UNKNOWN");
  EXPECT_STREQ(gk_svc_type_string(GK_SVC_MSG_GAP), "GAP");
  EXPECT_STREQ(gk_svc_refusal_string(GK_SVC_REFUSED_TOKEN), "TOKEN");
  EXPECT_STREQ(gk_svc_event_kind_string(GK_SVC_EVENT_RECENTERED), "RECENTERED");
  EXPECT_STREQ(gk_svc_event_kind_string(0), "UNKNOWN");
}

}  // namespace
