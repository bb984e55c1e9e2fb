// SPDX-License-Identifier: Apache-2.0
// Client messages through the one service codec (protocol/gk_service_proto.h).
#include "service/client_wire.hpp"

#include <algorithm>
#include <cstring>

#include "protocol/gk_service_proto.h"
#include "util/error.hpp"
#include "util/log.hpp"

namespace gk::service::wire {
namespace {

std::vector<std::uint8_t> encode(const gk_svc_message &message) {
  std::vector<std::uint8_t> out(GK_SVC_MAX_FRAME_BYTES);
  std::size_t len = 0;
  const gk_svc_result r = gk_svc_encode(out.data(), out.size(), &len, &message);
  if (r != GK_SVC_OK) {
    // Only our own values reach here; a text from the caller was sanitised before.
    util::raise(util::Errc::invalid_argument, "cannot encode {}: {}",
                gk_svc_type_string(message.type), gk_svc_result_string(r));
  }
  out.resize(len);
  return out;
}

util::Errc refusal_code(std::uint32_t reason) {
  switch (reason) {
    case GK_SVC_REFUSED_VERSION:
      return util::Errc::version_mismatch;
    case GK_SVC_REFUSED_TOKEN:
    case GK_SVC_REFUSED_PERMISSION:
      return util::Errc::permission_denied;
    case GK_SVC_REFUSED_FULL:
    case GK_SVC_REFUSED_BUSY:
      return util::Errc::bad_state;
    case GK_SVC_REFUSED_MALFORMED:
      return util::Errc::protocol;
    default:
      return util::Errc::protocol;
  }
}

}  // namespace

std::vector<std::uint8_t> hello(const std::string &name,
                                const std::optional<util::ServiceToken> &token,
                                const std::string &glove, std::uint32_t caps) {
  auto message = std::make_unique<gk_svc_message>();
  std::memset(message.get(), 0, sizeof *message);
  message->type = GK_SVC_MSG_HELLO;
  gk_svc_hello &h = message->body.hello;
  h.wants = GK_SVC_WANT_ALL;
  h.caps = caps;
  h.sides = glove == "left"    ? GK_SVC_SIDE_BIT(GK_SIDE_LEFT)
            : glove == "right" ? GK_SVC_SIDE_BIT(GK_SIDE_RIGHT)
                               : GK_SVC_SIDES_ALL;
  if (token) {
    h.has_token = 1;
    std::copy(token->begin(), token->end(), h.token);
  }
  const std::size_t n = std::min(name.size(), sizeof h.client_name - 1);
  std::memcpy(h.client_name, name.data(), n);
  gk_svc_text_sanitize(h.client_name, sizeof h.client_name);
  auto bytes = encode(*message);
  std::memset(message.get(), 0, sizeof *message);  // the token leaves no copy behind
  return bytes;
}

std::vector<std::uint8_t> ping(std::uint64_t nonce, std::int64_t t_ns) {
  auto message = std::make_unique<gk_svc_message>();
  std::memset(message.get(), 0, sizeof *message);
  message->type = GK_SVC_MSG_PING;
  message->body.ping.nonce = nonce;
  message->body.ping.t_ns = t_ns;
  return encode(*message);
}

std::vector<std::uint8_t> request(std::uint32_t request_id, std::uint16_t operation,
                                  const gk_svc_request_args &args) {
  auto message = std::make_unique<gk_svc_message>();
  std::memset(message.get(), 0, sizeof *message);
  message->type = GK_SVC_MSG_REQUEST;
  message->body.request.request_id = request_id;
  message->body.request.op = operation;
  message->body.request.args = args;
  gk_svc_text_sanitize(message->body.request.args.text, sizeof args.text);
  return encode(*message);
}

struct Reader::State {
  gk_svc_decoder decoder;
  gk_svc_message message;
  gk_svc_error error;
  std::vector<std::uint8_t> kept;  // bytes after WELCOME, for the first dispatch()
  std::uint64_t refused_logged = 0;
};

Reader::Reader() : state_(std::make_unique<State>()) {
  gk_svc_decoder_init(&state_->decoder, GK_SVC_ROLE_CLIENT);
}

Reader::~Reader() = default;

Greeting Reader::greet(std::span<const std::uint8_t> bytes, Client::Welcome &welcome,
                       const std::string &peer) {
  State &s = *state_;
  const std::uint8_t *p = bytes.data();
  std::size_t len = bytes.size();
  for (;;) {
    const gk_svc_next next = gk_svc_decoder_next(&s.decoder, &p, &len, &s.message, &s.error);
    if (next == GK_SVC_NEXT_NONE) return Greeting::pending;
    if (next == GK_SVC_NEXT_REFUSED) {
      if (s.error.result == GK_SVC_ERR_VERSION) {
        util::raise(util::Errc::version_mismatch,
                    "{} speaks service protocol {}.{}, this library {}.{}: update one of them",
                    peer, s.error.major, s.error.minor, GK_SVC_VERSION_MAJOR, GK_SVC_VERSION_MINOR);
      }
      util::raise(util::Errc::protocol, "{} sent a malformed greeting ({} at {})", peer,
                  gk_svc_result_string(s.error.result), s.error.field);
    }
    const gk_svc_message &m = s.message;
    if (m.type == GK_SVC_MSG_REFUSED && m.body.refused.reason == GK_SVC_REFUSED_VERSION) {
      // Both versions, whatever the text of a service of another major says (docs/transports.md
      // "Errors from gk_device_open()"): REFUSED's header is the service's version.
      util::raise(util::Errc::version_mismatch,
                  "{} refused this client (VERSION): {} (the service speaks service protocol "
                  "{}.{}, this library {}.{}: update one of them)",
                  peer, m.body.refused.text, m.major, m.minor, GK_SVC_VERSION_MAJOR,
                  GK_SVC_VERSION_MINOR);
    }
    if (m.type == GK_SVC_MSG_REFUSED) {
      util::raise(refusal_code(m.body.refused.reason), "{} refused this client ({}): {}", peer,
                  gk_svc_refusal_string(m.body.refused.reason), m.body.refused.text);
    }
    if (m.type == GK_SVC_MSG_BYE) {
      util::raise(util::Errc::disconnected, "{} closed the connection: {}", peer, m.body.bye.text);
    }
    if (m.type != GK_SVC_MSG_WELCOME) continue;
    const gk_svc_welcome &w = m.body.welcome;
    welcome.client_id = w.client_id;
    welcome.caps = w.caps;
    welcome.minor = m.minor;
    for (int i = 0; i < 2; ++i) {
      const bool granted = (w.sides & GK_SVC_SIDE_BIT(i)) != 0;
      welcome.present[i] = granted && w.side[i].present != 0;
      welcome.info[i] = w.side[i].glove_info;
      welcome.info[i].struct_size = sizeof(gk_glove_info);
      welcome.state[i] = static_cast<gk_link_state>(w.side[i].link_state);
    }
    s.kept.assign(p, p + len);
    return Greeting::welcomed;
  }
}

void Reader::dispatch(std::span<const std::uint8_t> bytes, Client &client) {
  State &s = *state_;
  if (!s.kept.empty()) {
    std::vector<std::uint8_t> kept;
    kept.swap(s.kept);
    dispatch(kept, client);
  }
  const std::uint8_t *p = bytes.data();
  std::size_t len = bytes.size();
  for (;;) {
    const gk_svc_next next = gk_svc_decoder_next(&s.decoder, &p, &len, &s.message, &s.error);
    if (next == GK_SVC_NEXT_NONE) return;
    if (next == GK_SVC_NEXT_REFUSED) {
      // One bad frame loses only itself (the decoder is in step at the next delimiter); logged
      // at most every 100th so a broken peer cannot flood the log.
      if (s.refused_logged++ % 100 == 0) {
        util::log_warning("service: a message from the service was refused: {} ({} of type {})",
                          gk_svc_result_string(s.error.result), s.error.field,
                          gk_svc_type_string(s.error.type));
      }
      continue;
    }
    deliver(s.message, client);
  }
}

void Reader::deliver(const gk_svc_message &m, Client &client) {
  switch (m.type) {
    case GK_SVC_MSG_FRAME: {
      client.on_frame(m.body.frame);
      break;
    }
    case GK_SVC_MSG_POSE:
      client.on_pose(m.body.pose, m.minor >= 2 ? &m.pose_motion : nullptr);
      break;
    case GK_SVC_MSG_LINK_STATE: {
      const gk_svc_link_state &l = m.body.link_state;
      client.on_link_state(static_cast<gk_side>(l.side), static_cast<gk_link_state>(l.state),
                           l.text, l.ring_head);
      break;
    }
    case GK_SVC_MSG_GAP:
      if (m.body.gap.stream == GK_SVC_STREAM_FRAMES) {
        client.on_gap(static_cast<gk_side>(m.body.gap.side), m.body.gap.dropped);
      }
      break;
    case GK_SVC_MSG_EVENT: {
      const gk_svc_event &e = m.body.event;
      Event event;
      event.kind = e.kind;
      event.client_id = e.client_id;
      event.result = static_cast<gk_result>(e.result);
      event.text = e.text;
      client.on_event(event, e.ring_head);
      break;
    }
    case GK_SVC_MSG_REPLY: {
      const gk_svc_reply &r = m.body.reply;
      Reply reply;
      reply.result = static_cast<gk_result>(r.result);
      reply.message = r.message;
      reply.has_payload = r.has_payload != 0;
      reply.body = std::make_shared<gk_svc_reply>(r);
      client.on_reply(r.request_id, std::move(reply));
      break;
    }
    case GK_SVC_MSG_BYE:
      client.on_bye(m.body.bye.text);
      break;
    default:
      break;  // PONG (any message proves the service alive), WELCOME/REFUSED after the greeting
  }
}

}  // namespace gk::service::wire
