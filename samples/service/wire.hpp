// SPDX-License-Identifier: Apache-2.0
// glovekitd's use of the service protocol codec (sdk/src/protocol/gk_service_proto.h): the
// messages the service builds, each encoded into a caller buffer of kMaxMessage bytes.
#pragma once

#include <glovekit/glovekit.h>

#include <cstddef>
#include <cstdint>
#include <string>

#include "protocol/gk_service_proto.h"

namespace gk::service::wire {

inline constexpr size_t kMaxMessage = GK_SVC_MAX_FRAME_BYTES;

/// Each returns the encoded length, 0 if the codec refused the values (logged).
size_t encode(const gk_svc_message &message, uint8_t *out, size_t capacity);
/// encode() as @p minor (at most ours): the fields a later minor appended left out.
size_t encode_as(const gk_svc_message &message, uint8_t minor, uint8_t *out, size_t capacity);
size_t encode_refused(uint32_t reason, const std::string &text, uint8_t *out, size_t capacity);
size_t encode_bye(uint32_t reason, const std::string &text, uint8_t *out, size_t capacity);
size_t encode_gap(gk_side side, gk_svc_stream stream, uint64_t dropped, uint64_t total,
                  uint8_t *out, size_t capacity);
/// @p ring_head: the shared ring's head as the message is made (0: no ring): ring clients read
/// the ring up to there before they take the message (docs/service-protocol.md "The ring").
/// @p minor: the client's negotiated minor (Client::minor); ring_head goes only to minor >= 2.
size_t encode_event(uint32_t kind, uint32_t client_id, int32_t result, const std::string &text,
                    uint64_t ring_head, uint8_t minor, uint8_t *out, size_t capacity);
size_t encode_link_state(gk_side side, gk_link_state state, const char *text, uint64_t ring_head,
                         uint8_t minor, uint8_t *out, size_t capacity);

/// Copies @p text into a codec string field, cut to fit at a character boundary, with anything
/// that is not valid UTF-8 replaced (OS messages, paths).
void copy_text(char *field, size_t capacity, const std::string &text);

/// "FRAME.side: GK_SVC_ERR_ENUM (major 1, minor 0, type 0x42, offset 4)", for logs and REFUSED.
std::string describe(const gk_svc_error &error);

}  // namespace gk::service::wire
