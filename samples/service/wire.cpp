// SPDX-License-Identifier: Apache-2.0
#include "service/wire.hpp"

#include <cstring>

#include <fmt/format.h>

#include "service/log.hpp"

namespace gk::service::wire {

size_t encode(const gk_svc_message &message, uint8_t *out, size_t capacity) {
  return encode_as(message, GK_SVC_VERSION_MINOR, out, capacity);
}

size_t encode_as(const gk_svc_message &message, uint8_t minor, uint8_t *out, size_t capacity) {
  size_t len = 0;
  gk_svc_result r = gk_svc_encode_as(out, capacity, &len, &message, minor);
  if (r != GK_SVC_OK) {
    logf(LogLevel::error, "cannot encode {}: {}", gk_svc_type_string(message.type),
         gk_svc_result_string(r));
    return 0;
  }
  return len;
}

void copy_text(char *field, size_t capacity, const std::string &text) {
  size_t n = text.size() < capacity - 1 ? text.size() : capacity - 1;
  std::memcpy(field, text.data(), n);
  field[n] = '\0';
  gk_svc_text_sanitize(field, capacity);
}

size_t encode_refused(uint32_t reason, const std::string &text, uint8_t *out, size_t capacity) {
  gk_svc_message m{};
  m.type = GK_SVC_MSG_REFUSED;
  m.body.refused.reason = static_cast<uint8_t>(reason);
  copy_text(m.body.refused.text, sizeof m.body.refused.text, text);
  return encode(m, out, capacity);
}

size_t encode_bye(uint32_t reason, const std::string &text, uint8_t *out, size_t capacity) {
  gk_svc_message m{};
  m.type = GK_SVC_MSG_BYE;
  m.body.bye.reason = static_cast<uint8_t>(reason);
  copy_text(m.body.bye.text, sizeof m.body.bye.text, text);
  return encode(m, out, capacity);
}

size_t encode_gap(gk_side side, gk_svc_stream stream, uint64_t dropped, uint64_t total,
                  uint8_t *out, size_t capacity) {
  gk_svc_message m{};
  m.type = GK_SVC_MSG_GAP;
  m.body.gap.side = static_cast<uint8_t>(side);
  m.body.gap.stream = static_cast<uint8_t>(stream);
  m.body.gap.dropped = dropped;
  m.body.gap.total_dropped = total;
  return encode(m, out, capacity);
}

size_t encode_event(uint32_t kind, uint32_t client_id, int32_t result, const std::string &text,
                    uint64_t ring_head, uint8_t minor, uint8_t *out, size_t capacity) {
  gk_svc_message m{};
  m.type = GK_SVC_MSG_EVENT;
  m.body.event.kind = static_cast<uint8_t>(kind);
  m.body.event.client_id = client_id;
  m.body.event.result = result;
  copy_text(m.body.event.text, sizeof m.body.event.text, text);
  m.body.event.ring_head = ring_head;
  return encode_as(m, minor, out, capacity);
}

size_t encode_link_state(gk_side side, gk_link_state state, const char *text, uint64_t ring_head,
                         uint8_t minor, uint8_t *out, size_t capacity) {
  gk_svc_message m{};
  m.type = GK_SVC_MSG_LINK_STATE;
  m.body.link_state.side = static_cast<uint8_t>(side);
  m.body.link_state.state = static_cast<uint8_t>(state);
  copy_text(m.body.link_state.text, sizeof m.body.link_state.text, text != nullptr ? text : "");
  m.body.link_state.ring_head = ring_head;
  return encode_as(m, minor, out, capacity);
}

std::string describe(const gk_svc_error &error) {
  return fmt::format("{}{}{} (major {}, minor {}, type 0x{:02x} {}, offset {})",
                     error.field != nullptr ? error.field : "",
                     error.field != nullptr && error.field[0] != '\0' ? ": " : "",
                     gk_svc_result_string(error.result), error.major, error.minor, error.type,
                     gk_svc_type_string(error.type), error.offset);
}

}  // namespace gk::service::wire
