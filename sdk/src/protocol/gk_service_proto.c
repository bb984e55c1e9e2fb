/* SPDX-License-Identifier: Apache-2.0 */
/* The service protocol's messages and framing (docs/service-protocol.md).
 * The framing and the CRC are the glove protocol's own functions (gk_proto_cobs_encode, the
 * decoder's gk_proto_cobs_decode_unchecked, gk_proto_crc32c); only the packet limit differs.
 * The fields are in gk_service_proto_wire.c and _body.c, the decoder in _decoder.c. */
#include <string.h>

#include "protocol/gk_protocol.h"
#include "protocol/gk_service_proto.h"
#include "protocol/gk_service_proto_internal.h"

/* ---- names ------------------------------------------------------------------------------- */

const char *gk_svc_result_string(gk_svc_result result) {
  switch (result) {
    case GK_SVC_OK:
      return "GK_SVC_OK";
    case GK_SVC_ERR_INVALID_ARGUMENT:
      return "GK_SVC_ERR_INVALID_ARGUMENT";
    case GK_SVC_ERR_BUFFER_TOO_SMALL:
      return "GK_SVC_ERR_BUFFER_TOO_SMALL";
    case GK_SVC_ERR_CRC:
      return "GK_SVC_ERR_CRC";
    case GK_SVC_ERR_COBS:
      return "GK_SVC_ERR_COBS";
    case GK_SVC_ERR_TOO_LONG:
      return "GK_SVC_ERR_TOO_LONG";
    case GK_SVC_ERR_UNKNOWN_TYPE:
      return "GK_SVC_ERR_UNKNOWN_TYPE";
    case GK_SVC_ERR_LENGTH:
      return "GK_SVC_ERR_LENGTH";
    case GK_SVC_ERR_VERSION:
      return "GK_SVC_ERR_VERSION";
    case GK_SVC_ERR_ENUM:
      return "GK_SVC_ERR_ENUM";
    case GK_SVC_ERR_STRING:
      return "GK_SVC_ERR_STRING";
    case GK_SVC_ERR_DIRECTION:
      return "GK_SVC_ERR_DIRECTION";
    case GK_SVC_ERR_FIELD:
      return "GK_SVC_ERR_FIELD";
    case GK_SVC_ERR_UNKNOWN_OP:
      return "GK_SVC_ERR_UNKNOWN_OP";
    default:
      return "GK_SVC_ERR_UNRECOGNIZED";
  }
}

const char *gk_svc_type_string(uint32_t type) {
  switch (type) {
    case GK_SVC_MSG_HELLO:
      return "HELLO";
    case GK_SVC_MSG_REQUEST:
      return "REQUEST";
    case GK_SVC_MSG_PING:
      return "PING";
    case GK_SVC_MSG_WELCOME:
      return "WELCOME";
    case GK_SVC_MSG_REFUSED:
      return "REFUSED";
    case GK_SVC_MSG_FRAME:
      return "FRAME";
    case GK_SVC_MSG_POSE:
      return "POSE";
    case GK_SVC_MSG_LINK_STATE:
      return "LINK_STATE";
    case GK_SVC_MSG_GAP:
      return "GAP";
    case GK_SVC_MSG_EVENT:
      return "EVENT";
    case GK_SVC_MSG_REPLY:
      return "REPLY";
    case GK_SVC_MSG_PONG:
      return "PONG";
    case GK_SVC_MSG_BYE:
      return "BYE";
    default:
      return "UNKNOWN";
  }
}

const char *gk_svc_op_string(uint32_t op) {
  static const char *const names[GK_SVC_OP_LAST + 1] = {"UNKNOWN",
                                                        "GET_GLOVE_INFO",
                                                        "GET_STATS",
                                                        "GET_LINK_STATE",
                                                        "GET_LATEST_FRAME",
                                                        "GET_LATEST_POSE",
                                                        "CALIB_START",
                                                        "CALIB_STATUS",
                                                        "CALIB_FINISH",
                                                        "CALIB_CANCEL",
                                                        "CALIB_REPORT",
                                                        "CALIB_UNIT_DETAIL",
                                                        "CALIB_INFO",
                                                        "CALIB_SAVE",
                                                        "CALIB_LOAD",
                                                        "CALIB_RESET",
                                                        "RECORD_START",
                                                        "RECORD_STOP",
                                                        "SET_BODY_MEASUREMENTS",
                                                        "GET_BODY_MEASUREMENTS",
                                                        "SET_HAND_GEOMETRY",
                                                        "GET_HAND_GEOMETRY",
                                                        "SET_ANGLE_CONVENTION",
                                                        "GET_ANGLE_CONVENTION",
                                                        "SET_LIMIT_MODE",
                                                        "GET_LIMIT_MODE",
                                                        "SET_JOINT_LIMIT",
                                                        "GET_JOINT_LIMIT",
                                                        "RECENTER"};
  return op <= GK_SVC_OP_LAST ? names[op] : "UNKNOWN";
}

const char *gk_svc_refusal_string(uint32_t reason) {
  switch (reason) {
    case GK_SVC_REFUSED_VERSION:
      return "VERSION";
    case GK_SVC_REFUSED_TOKEN:
      return "TOKEN";
    case GK_SVC_REFUSED_FULL:
      return "FULL";
    case GK_SVC_REFUSED_BUSY:
      return "BUSY";
    case GK_SVC_REFUSED_MALFORMED:
      return "MALFORMED";
    case GK_SVC_REFUSED_PERMISSION:
      return "PERMISSION";
    default:
      return "UNKNOWN";
  }
}

const char *gk_svc_event_kind_string(uint32_t kind) {
  static const char *const names[] = {"UNKNOWN",
                                      "CLIENT_CONNECTED",
                                      "CLIENT_DISCONNECTED",
                                      "CALIBRATION_STARTED",
                                      "CALIBRATION_FINISHED",
                                      "CALIBRATION_CANCELLED",
                                      "CALIBRATION_SAVED",
                                      "CALIBRATION_LOADED",
                                      "CALIBRATION_RESET",
                                      "RECORDING_STARTED",
                                      "RECORDING_STOPPED",
                                      "SETTING_CHANGED",
                                      "RECENTERED"};
  return kind < sizeof names / sizeof names[0] ? names[kind] : "UNKNOWN";
}

/* ---- ranges of this version's own enums ---------------------------------------------------- */

#define SVC_REFUSAL_LAST GK_SVC_REFUSED_PERMISSION
#define SVC_STREAM_LAST GK_SVC_STREAM_POSES
#define SVC_EVENT_LAST GK_SVC_EVENT_RECENTERED
#define SVC_BYE_LAST GK_SVC_BYE_DEVICE_CLOSED

static int type_known(uint32_t type) {
  return (type >= GK_SVC_MSG_HELLO && type <= GK_SVC_MSG_PING) ||
         (type >= GK_SVC_MSG_WELCOME && type <= GK_SVC_MSG_BYE);
}

static int type_travels_to(uint32_t type, gk_svc_role receiver) {
  switch (receiver) {
    case GK_SVC_ROLE_SERVICE:
      return type < 0x40u;
    case GK_SVC_ROLE_CLIENT:
      return type >= 0x40u;
    default:
      return 1;
  }
}

/* An enum byte in min..max (the wire's enums of this protocol start at 1 or 0). */
static void w_range(gk_svc_writer *w, uint32_t v, uint32_t min, uint32_t max, const char *field) {
  if (v < min) {
    gk_svc_w_fail(w, GK_SVC_ERR_ENUM, field);
    return;
  }
  gk_svc_wenum(w, v, max, field);
}

static uint8_t r_range(gk_svc_reader *r, uint32_t min, uint32_t max, const char *field) {
  size_t at = r->pos;
  uint8_t v = gk_svc_renum(r, max, field);
  if (v < min && r->err == GK_SVC_OK) {
    r->pos = at;
    gk_svc_r_fail(r, GK_SVC_ERR_ENUM, field);
    r->pos = at + 1;
  }
  return v;
}

/* Bits outside @p allowed refused as ERR_FIELD. */
static uint32_t r_bits32(gk_svc_reader *r, uint32_t allowed, const char *field) {
  size_t at = r->pos;
  uint32_t v = gk_svc_r32(r, field);
  if ((v & ~allowed) != 0 && r->err == GK_SVC_OK) {
    r->pos = at;
    gk_svc_r_fail(r, GK_SVC_ERR_FIELD, field);
    r->pos = at + 4;
  }
  return v;
}

static uint32_t r_bits8(gk_svc_reader *r, uint32_t allowed, const char *field) {
  size_t at = r->pos;
  uint32_t v = gk_svc_r8(r, field);
  if ((v & ~allowed) != 0 && r->err == GK_SVC_OK) {
    r->pos = at;
    gk_svc_r_fail(r, GK_SVC_ERR_FIELD, field);
    r->pos = at + 1;
  }
  return v;
}

static void w_bits32(gk_svc_writer *w, uint32_t v, uint32_t allowed, const char *field) {
  if ((v & ~allowed) != 0) gk_svc_w_fail(w, GK_SVC_ERR_FIELD, field);
  gk_svc_w32(w, v);
}

static void w_bits8(gk_svc_writer *w, uint32_t v, uint32_t allowed, const char *field) {
  if ((v & ~allowed) != 0) gk_svc_w_fail(w, GK_SVC_ERR_FIELD, field);
  gk_svc_w8(w, v);
}

/* ---- messages: writing --------------------------------------------------------------------- */

/* POSE's motion (minor 2). */
static void write_pose_motion(gk_svc_writer *w, const gk_svc_pose_motion *v) {
  size_t j;
  w_bits32(w, v->flags, GK_SVC_MOTION_ALL, "POSE.motion.flags");
  w_bits32(w, v->rates_known, GK_SVC_JOINTS_ALL, "POSE.motion.rates_known");
  for (j = 0; j < GK_JOINT_COUNT; ++j) gk_svc_wf32s(w, v->omega_body_rad_s[j], 3);
}

static void write_side_state(gk_svc_writer *w, const gk_svc_side_state *s) {
  gk_svc_wbool(w, s->present, "WELCOME.side.present");
  gk_svc_wenum(w, s->link_state, SVC_MAX_LINK_STATE, "WELCOME.side.link_state");
  gk_svc_write_glove_info(w, &s->glove_info);
}

static void write_body(gk_svc_writer *w, const gk_svc_message *m) {
  switch (m->type) {
    case GK_SVC_MSG_HELLO: {
      const gk_svc_hello *h = &m->body.hello;
      gk_svc_w32(w, GK_SVC_MAGIC);
      w_bits32(w, h->wants, GK_SVC_WANT_ALL, "HELLO.wants");
      w_bits8(w, h->sides, GK_SVC_SIDES_ALL, "HELLO.sides");
      gk_svc_wbool(w, h->has_token, "HELLO.has_token");
      {
        size_t i;
        for (i = 0; i < GK_SVC_TOKEN_BYTES; ++i) gk_svc_w8(w, h->token[i]);
      }
      gk_svc_wstr(w, h->client_name, sizeof h->client_name, "HELLO.client_name");
      if (w->minor >= 1) w_bits32(w, h->caps, GK_SVC_CAP_ALL, "HELLO.caps");
      break;
    }
    case GK_SVC_MSG_REQUEST: {
      const gk_svc_request *q = &m->body.request;
      gk_svc_w32(w, q->request_id);
      gk_svc_w16(w, q->op);
      gk_svc_write_request_args(w, q->op, &q->args);
      break;
    }
    case GK_SVC_MSG_PING:
    case GK_SVC_MSG_PONG:
      gk_svc_w64(w, m->body.ping.nonce);
      gk_svc_wi64(w, m->body.ping.t_ns);
      break;
    case GK_SVC_MSG_WELCOME: {
      const gk_svc_welcome *v = &m->body.welcome;
      gk_svc_w32(w, GK_SVC_MAGIC);
      gk_svc_w32(w, v->client_id);
      gk_svc_w32(w, v->library_version);
      w_bits32(w, v->wants, GK_SVC_WANT_ALL, "WELCOME.wants");
      w_bits8(w, v->sides, GK_SVC_SIDES_ALL, "WELCOME.sides");
      gk_svc_wstr(w, v->service_name, sizeof v->service_name, "WELCOME.service_name");
      gk_svc_wstr(w, v->device_uri, sizeof v->device_uri, "WELCOME.device_uri");
      write_side_state(w, &v->side[0]);
      write_side_state(w, &v->side[1]);
      if (w->minor >= 1) w_bits32(w, v->caps, GK_SVC_CAP_ALL, "WELCOME.caps");
      break;
    }
    case GK_SVC_MSG_REFUSED:
      w_range(w, m->body.refused.reason, 1, SVC_REFUSAL_LAST, "REFUSED.reason");
      gk_svc_wstr(w, m->body.refused.text, sizeof m->body.refused.text, "REFUSED.text");
      break;
    case GK_SVC_MSG_FRAME:
      gk_svc_write_frame(w, &m->body.frame);
      break;
    case GK_SVC_MSG_POSE:
      gk_svc_write_pose(w, &m->body.pose);
      if (w->minor >= 2) write_pose_motion(w, &m->pose_motion);
      break;
    case GK_SVC_MSG_LINK_STATE:
      gk_svc_wenum(w, m->body.link_state.side, SVC_MAX_SIDE, "LINK_STATE.side");
      gk_svc_wenum(w, m->body.link_state.state, SVC_MAX_LINK_STATE, "LINK_STATE.state");
      gk_svc_wstr(w, m->body.link_state.text, sizeof m->body.link_state.text, "LINK_STATE.text");
      if (w->minor >= 2) gk_svc_w64(w, m->body.link_state.ring_head);
      break;
    case GK_SVC_MSG_GAP:
      gk_svc_wenum(w, m->body.gap.side, SVC_MAX_SIDE, "GAP.side");
      gk_svc_wenum(w, m->body.gap.stream, SVC_STREAM_LAST, "GAP.stream");
      gk_svc_w64(w, m->body.gap.dropped);
      gk_svc_w64(w, m->body.gap.total_dropped);
      break;
    case GK_SVC_MSG_EVENT:
      w_range(w, m->body.event.kind, 1, SVC_EVENT_LAST, "EVENT.kind");
      gk_svc_w32(w, m->body.event.client_id);
      gk_svc_wresult(w, m->body.event.result, "EVENT.result");
      gk_svc_wstr(w, m->body.event.text, sizeof m->body.event.text, "EVENT.text");
      if (w->minor >= 2) gk_svc_w64(w, m->body.event.ring_head);
      break;
    case GK_SVC_MSG_REPLY: {
      const gk_svc_reply *v = &m->body.reply;
      gk_svc_w32(w, v->request_id);
      if (v->op < 1 || v->op > GK_SVC_OP_LAST) gk_svc_w_fail(w, GK_SVC_ERR_UNKNOWN_OP, "REPLY.op");
      gk_svc_w16(w, v->op);
      gk_svc_wresult(w, v->result, "REPLY.result");
      gk_svc_wstr(w, v->message, sizeof v->message, "REPLY.message");
      gk_svc_wbool(w, v->has_payload, "REPLY.has_payload");
      if (v->has_payload) gk_svc_write_reply_payload(w, v->op, v);
      break;
    }
    case GK_SVC_MSG_BYE:
      w_range(w, m->body.bye.reason, 1, SVC_BYE_LAST, "BYE.reason");
      gk_svc_wstr(w, m->body.bye.text, sizeof m->body.bye.text, "BYE.text");
      break;
    default:
      gk_svc_w_fail(w, GK_SVC_ERR_UNKNOWN_TYPE, "type");
      break;
  }
}

static void write_header(gk_svc_writer *w, uint32_t type) {
  gk_svc_w8(w, GK_SVC_VERSION_MAJOR);
  gk_svc_w8(w, w->minor);
  gk_svc_w8(w, type);
}

/* gk_svc_serialize() as minor @p minor (at most ours). */
static gk_svc_result serialize_as(uint8_t *out, size_t capacity, size_t *out_len,
                                  const gk_svc_message *message, uint8_t minor) {
  gk_svc_writer w;
  if (out_len != NULL) *out_len = 0;
  if (out == NULL || out_len == NULL || message == NULL || minor > GK_SVC_VERSION_MINOR) {
    return GK_SVC_ERR_INVALID_ARGUMENT;
  }
  w.p = out;
  w.capacity = capacity;
  w.n = 0;
  w.err = GK_SVC_OK;
  w.field = "";
  w.minor = minor;
  write_header(&w, (uint32_t)message->type);
  write_body(&w, message);
  if (w.err == GK_SVC_OK && w.n > GK_SVC_MAX_PACKET_BYTES) w.err = GK_SVC_ERR_TOO_LONG;
  if (w.err != GK_SVC_OK) return w.err;
  *out_len = w.n;
  return GK_SVC_OK;
}

gk_svc_result gk_svc_serialize(uint8_t *out, size_t capacity, size_t *out_len,
                               const gk_svc_message *message) {
  return serialize_as(out, capacity, out_len, message, GK_SVC_VERSION_MINOR);
}

/* ---- framing ------------------------------------------------------------------------------- */

/* Frames packet[0..len) whose buffer has GK_SVC_CRC_BYTES of room after it for the CRC. */
static gk_svc_result frame_packet(uint8_t *out, size_t capacity, size_t *out_len, uint8_t *packet,
                                  size_t len) {
  size_t cobs_len = 0;
  uint32_t crc = gk_proto_crc32c(0, packet, len);
  int i;
  if (capacity < 2) return GK_SVC_ERR_BUFFER_TOO_SMALL;
  for (i = 0; i < 4; ++i) packet[len + (size_t)i] = (uint8_t)((crc >> (8 * i)) & 0xFFu);
  out[0] = 0;
  if (gk_proto_cobs_encode(out + 1, capacity - 2, &cobs_len, packet, len + GK_SVC_CRC_BYTES) !=
      GK_PROTO_OK) {
    return GK_SVC_ERR_BUFFER_TOO_SMALL;
  }
  out[1 + cobs_len] = 0;
  *out_len = cobs_len + 2;
  return GK_SVC_OK;
}

gk_svc_result gk_svc_encode(uint8_t *out, size_t capacity, size_t *out_len,
                            const gk_svc_message *message) {
  return gk_svc_encode_as(out, capacity, out_len, message, GK_SVC_VERSION_MINOR);
}

gk_svc_result gk_svc_encode_as(uint8_t *out, size_t capacity, size_t *out_len,
                               const gk_svc_message *message, uint8_t minor) {
  uint8_t packet[GK_SVC_MAX_PACKET_BYTES + GK_SVC_CRC_BYTES];
  size_t len = 0;
  gk_svc_result r;
  if (out_len != NULL) *out_len = 0;
  if (out == NULL || out_len == NULL || message == NULL) return GK_SVC_ERR_INVALID_ARGUMENT;
  r = serialize_as(packet, GK_SVC_MAX_PACKET_BYTES, &len, message, minor);
  if (r == GK_SVC_ERR_BUFFER_TOO_SMALL) return GK_SVC_ERR_TOO_LONG; /* over the packet limit */
  if (r != GK_SVC_OK) return r;
  return frame_packet(out, capacity, out_len, packet, len);
}

gk_svc_result gk_svc_encode_frame(uint8_t *out, size_t capacity, size_t *out_len,
                                  const gk_frame *frame) {
  uint8_t packet[GK_SVC_MAX_PACKET_BYTES + GK_SVC_CRC_BYTES];
  gk_svc_writer w;
  if (out_len != NULL) *out_len = 0;
  if (out == NULL || out_len == NULL || frame == NULL) return GK_SVC_ERR_INVALID_ARGUMENT;
  w.p = packet;
  w.capacity = GK_SVC_MAX_PACKET_BYTES;
  w.n = 0;
  w.err = GK_SVC_OK;
  w.field = "";
  w.minor = GK_SVC_VERSION_MINOR;
  write_header(&w, GK_SVC_MSG_FRAME);
  gk_svc_write_frame(&w, frame);
  if (w.err != GK_SVC_OK) return w.err;
  return frame_packet(out, capacity, out_len, packet, w.n);
}

gk_svc_result gk_svc_encode_pose(uint8_t *out, size_t capacity, size_t *out_len,
                                 const gk_hand_pose *pose) {
  return gk_svc_encode_pose_motion(out, capacity, out_len, pose, NULL);
}

gk_svc_result gk_svc_encode_pose_motion(uint8_t *out, size_t capacity, size_t *out_len,
                                        const gk_hand_pose *pose,
                                        const gk_svc_pose_motion *motion) {
  static const gk_svc_pose_motion none; /* zero: no rates, no restart */
  uint8_t packet[GK_SVC_MAX_PACKET_BYTES + GK_SVC_CRC_BYTES];
  gk_svc_writer w;
  if (out_len != NULL) *out_len = 0;
  if (out == NULL || out_len == NULL || pose == NULL) return GK_SVC_ERR_INVALID_ARGUMENT;
  w.p = packet;
  w.capacity = GK_SVC_MAX_PACKET_BYTES;
  w.n = 0;
  w.err = GK_SVC_OK;
  w.field = "";
  w.minor = GK_SVC_VERSION_MINOR;
  write_header(&w, GK_SVC_MSG_POSE);
  gk_svc_write_pose(&w, pose);
  write_pose_motion(&w, motion != NULL ? motion : &none);
  if (w.err != GK_SVC_OK) return w.err;
  return frame_packet(out, capacity, out_len, packet, w.n);
}

/* ---- messages: reading --------------------------------------------------------------------- */

static void read_side_state(gk_svc_reader *r, gk_svc_side_state *s) {
  s->present = gk_svc_rbool(r, "WELCOME.side.present");
  s->link_state = gk_svc_renum(r, SVC_MAX_LINK_STATE, "WELCOME.side.link_state");
  gk_svc_read_glove_info(r, &s->glove_info);
}

static void read_magic(gk_svc_reader *r, const char *field) {
  size_t at = r->pos;
  if (gk_svc_r32(r, field) != GK_SVC_MAGIC && r->err == GK_SVC_OK) {
    r->pos = at;
    gk_svc_r_fail(r, GK_SVC_ERR_FIELD, field);
  }
}

/* POSE's motion (minor 2): flags this version does not know are refused from a peer of this or
 * an older minor, ignored from a newer one (which may have added them). */
static void read_pose_motion(gk_svc_reader *r, gk_svc_pose_motion *v, uint8_t minor) {
  size_t j;
  v->flags = minor <= GK_SVC_VERSION_MINOR ? r_bits32(r, GK_SVC_MOTION_ALL, "POSE.motion.flags")
                                           : gk_svc_r32(r, "POSE.motion.flags") & GK_SVC_MOTION_ALL;
  v->rates_known = r_bits32(r, GK_SVC_JOINTS_ALL, "POSE.motion.rates_known");
  for (j = 0; j < GK_JOINT_COUNT; ++j) {
    gk_svc_rf32s(r, v->omega_body_rad_s[j], 3, "POSE.motion.omega_body_rad_s");
  }
}

static void read_body(gk_svc_reader *r, gk_svc_message *m) {
  switch (m->type) {
    case GK_SVC_MSG_HELLO: {
      gk_svc_hello *h = &m->body.hello;
      size_t i;
      read_magic(r, "HELLO.magic");
      h->wants = r_bits32(r, GK_SVC_WANT_ALL, "HELLO.wants");
      h->sides = r_bits8(r, GK_SVC_SIDES_ALL, "HELLO.sides");
      h->has_token = gk_svc_rbool(r, "HELLO.has_token");
      for (i = 0; i < GK_SVC_TOKEN_BYTES; ++i) h->token[i] = (uint8_t)gk_svc_r8(r, "HELLO.token");
      gk_svc_rstr(r, h->client_name, sizeof h->client_name, "HELLO.client_name");
      /* Minor 1 appended caps; a newer minor's bits we do not know are not ours to refuse. */
      if (m->minor >= 1) h->caps = gk_svc_r32(r, "HELLO.caps") & GK_SVC_CAP_ALL;
      break;
    }
    case GK_SVC_MSG_REQUEST: {
      gk_svc_request *q = &m->body.request;
      q->request_id = gk_svc_r32(r, "REQUEST.request_id");
      q->op = (uint16_t)gk_svc_r16(r, "REQUEST.op");
      if (r->err == GK_SVC_OK) gk_svc_read_request_args(r, q->op, &q->args);
      break;
    }
    case GK_SVC_MSG_PING:
    case GK_SVC_MSG_PONG:
      m->body.ping.nonce = gk_svc_r64(r, "PING.nonce");
      m->body.ping.t_ns = gk_svc_ri64(r, "PING.t_ns");
      break;
    case GK_SVC_MSG_WELCOME: {
      gk_svc_welcome *v = &m->body.welcome;
      read_magic(r, "WELCOME.magic");
      v->client_id = gk_svc_r32(r, "WELCOME.client_id");
      v->library_version = gk_svc_r32(r, "WELCOME.library_version");
      v->wants = r_bits32(r, GK_SVC_WANT_ALL, "WELCOME.wants");
      v->sides = r_bits8(r, GK_SVC_SIDES_ALL, "WELCOME.sides");
      gk_svc_rstr(r, v->service_name, sizeof v->service_name, "WELCOME.service_name");
      gk_svc_rstr(r, v->device_uri, sizeof v->device_uri, "WELCOME.device_uri");
      read_side_state(r, &v->side[0]);
      read_side_state(r, &v->side[1]);
      if (m->minor >= 1) v->caps = gk_svc_r32(r, "WELCOME.caps") & GK_SVC_CAP_ALL;
      break;
    }
    case GK_SVC_MSG_REFUSED:
      m->body.refused.reason = r_range(r, 1, SVC_REFUSAL_LAST, "REFUSED.reason");
      gk_svc_rstr(r, m->body.refused.text, sizeof m->body.refused.text, "REFUSED.text");
      break;
    case GK_SVC_MSG_FRAME:
      gk_svc_read_frame(r, &m->body.frame);
      break;
    case GK_SVC_MSG_POSE:
      gk_svc_read_pose(r, &m->body.pose);
      if (m->minor >= 2)
        read_pose_motion(r, &m->pose_motion, m->minor); /* else zero (parse's memset) */
      break;
    case GK_SVC_MSG_LINK_STATE:
      m->body.link_state.side = gk_svc_renum(r, SVC_MAX_SIDE, "LINK_STATE.side");
      m->body.link_state.state = gk_svc_renum(r, SVC_MAX_LINK_STATE, "LINK_STATE.state");
      gk_svc_rstr(r, m->body.link_state.text, sizeof m->body.link_state.text, "LINK_STATE.text");
      if (m->minor >= 2) m->body.link_state.ring_head = gk_svc_r64(r, "LINK_STATE.ring_head");
      break;
    case GK_SVC_MSG_GAP:
      m->body.gap.side = gk_svc_renum(r, SVC_MAX_SIDE, "GAP.side");
      m->body.gap.stream = gk_svc_renum(r, SVC_STREAM_LAST, "GAP.stream");
      m->body.gap.dropped = gk_svc_r64(r, "GAP.dropped");
      m->body.gap.total_dropped = gk_svc_r64(r, "GAP.total_dropped");
      break;
    case GK_SVC_MSG_EVENT:
      m->body.event.kind = r_range(r, 1, SVC_EVENT_LAST, "EVENT.kind");
      m->body.event.client_id = gk_svc_r32(r, "EVENT.client_id");
      m->body.event.result = gk_svc_rresult(r, "EVENT.result");
      gk_svc_rstr(r, m->body.event.text, sizeof m->body.event.text, "EVENT.text");
      if (m->minor >= 2) m->body.event.ring_head = gk_svc_r64(r, "EVENT.ring_head");
      break;
    case GK_SVC_MSG_REPLY: {
      gk_svc_reply *v = &m->body.reply;
      size_t at;
      v->request_id = gk_svc_r32(r, "REPLY.request_id");
      at = r->pos;
      v->op = (uint16_t)gk_svc_r16(r, "REPLY.op");
      if ((v->op < 1 || v->op > GK_SVC_OP_LAST) && r->err == GK_SVC_OK) {
        r->pos = at;
        gk_svc_r_fail(r, GK_SVC_ERR_UNKNOWN_OP, "REPLY.op");
      }
      v->result = gk_svc_rresult(r, "REPLY.result");
      gk_svc_rstr(r, v->message, sizeof v->message, "REPLY.message");
      at = r->pos;
      v->has_payload = gk_svc_rbool(r, "REPLY.has_payload");
      if (v->has_payload && r->err == GK_SVC_OK) {
        if (!gk_svc_op_has_payload(v->op)) {
          r->pos = at;
          gk_svc_r_fail(r, GK_SVC_ERR_FIELD, "REPLY.has_payload"); /* the operation has none */
        } else {
          gk_svc_read_reply_payload(r, v->op, v);
        }
      }
      break;
    }
    case GK_SVC_MSG_BYE:
      m->body.bye.reason = r_range(r, 1, SVC_BYE_LAST, "BYE.reason");
      gk_svc_rstr(r, m->body.bye.text, sizeof m->body.bye.text, "BYE.text");
      break;
    default:
      gk_svc_r_fail(r, GK_SVC_ERR_UNKNOWN_TYPE, "type");
      break;
  }
}

static gk_svc_result fail_parse(gk_svc_message *out, gk_svc_error *error, gk_svc_result result,
                                const char *field, size_t offset) {
  if (error != NULL) {
    error->result = result;
    error->field = field;
    error->offset = (uint32_t)offset;
  }
  out->type = GK_SVC_MSG_NONE;
  return result;
}

gk_svc_result gk_svc_parse(gk_svc_message *out, gk_svc_error *error, const uint8_t *bytes,
                           size_t len, gk_svc_role receiver) {
  gk_svc_reader r;
  uint32_t type;
  int foreign_major;
  if (error != NULL) {
    memset(error, 0, sizeof *error);
    error->field = "";
  }
  if (out == NULL || (bytes == NULL && len > 0)) {
    if (error != NULL) error->result = GK_SVC_ERR_INVALID_ARGUMENT;
    return GK_SVC_ERR_INVALID_ARGUMENT;
  }
  memset(out, 0, sizeof *out);
  if (len < GK_SVC_HEADER_BYTES) return fail_parse(out, error, GK_SVC_ERR_LENGTH, "header", 0);
  out->major = bytes[0];
  out->minor = bytes[1];
  type = bytes[2];
  if (error != NULL) {
    error->major = bytes[0];
    error->minor = bytes[1];
    error->type = bytes[2];
  }
  if (len > GK_SVC_MAX_PACKET_BYTES) return fail_parse(out, error, GK_SVC_ERR_TOO_LONG, "", 0);
  foreign_major = out->major != GK_SVC_VERSION_MAJOR;
  /* REFUSED's layout is frozen in every major: read it, so that a client learns why. */
  if (foreign_major && type != GK_SVC_MSG_REFUSED) {
    return fail_parse(out, error, GK_SVC_ERR_VERSION, "major", 0);
  }
  if (!type_known(type)) return fail_parse(out, error, GK_SVC_ERR_UNKNOWN_TYPE, "type", 2);
  if (!type_travels_to(type, receiver)) {
    return fail_parse(out, error, GK_SVC_ERR_DIRECTION, "type", 2);
  }
  out->type = (gk_svc_type)type;
  r.p = bytes;
  r.len = len;
  r.pos = GK_SVC_HEADER_BYTES;
  r.err = GK_SVC_OK;
  r.field = "";
  r.err_pos = 0;
  if (foreign_major) {
    out->body.refused.reason = (uint8_t)gk_svc_r8(&r, "REFUSED.reason"); /* any reason of it */
    gk_svc_rstr(&r, out->body.refused.text, sizeof out->body.refused.text, "REFUSED.text");
  } else {
    read_body(&r, out);
  }
  if (r.err == GK_SVC_OK && r.pos != len && !foreign_major && out->minor <= GK_SVC_VERSION_MINOR) {
    /* Bytes after the last field: only a newer minor may append fields (ignored here). */
    gk_svc_r_fail(&r, GK_SVC_ERR_LENGTH, "trailing bytes");
  }
  if (r.err != GK_SVC_OK) {
    if (error != NULL && out->type == GK_SVC_MSG_REQUEST) error->op = out->body.request.op;
    if (error != NULL && out->type == GK_SVC_MSG_REPLY) error->op = out->body.reply.op;
    return fail_parse(out, error, r.err, r.field, r.err_pos);
  }
  return GK_SVC_OK;
}

/* ---- text and token ------------------------------------------------------------------------ */

void gk_svc_text_sanitize(char *text, size_t capacity) {
  size_t n = 0;
  size_t i = 0;
  uint8_t *s = (uint8_t *)text;
  if (text == NULL || capacity == 0) return;
  while (n < capacity - 1 && text[n] != '\0') ++n;
  text[n] = '\0';
  while (i < n) {
    size_t len = s[i] < 0x80u ? 1 : s[i] >= 0xF0u ? 4 : s[i] >= 0xE0u ? 3 : 2;
    if (len <= n - i && gk_svc_utf8_valid(s + i, len)) {
      i += len;
    } else {
      s[i] = (uint8_t)'?'; /* not the start of a whole, valid character (cut, or not UTF-8) */
      ++i;
    }
  }
}

int gk_svc_token_equal(const uint8_t *a, const uint8_t *b) {
  /* Every byte is compared, whatever differs first: the time does not tell where. */
  volatile uint8_t diff = 0;
  size_t i;
  if (a == NULL || b == NULL) return 0;
  for (i = 0; i < GK_SVC_TOKEN_BYTES; ++i) diff = (uint8_t)(diff | (a[i] ^ b[i]));
  return diff == 0;
}
