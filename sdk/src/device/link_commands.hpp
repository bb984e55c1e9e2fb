// SPDX-License-Identifier: Apache-2.0
// Host commands that wait for their reply (Link::command, used by the calibration transfer of
// device_copy.hpp). The reply is matched by token (docs/protocol.md "Commands and replies": the
// host matches by token, never by order) and arrives on whichever thread reads the link: the
// caller's own before Link::start (it reads the stream itself, as Link::handshake does), the
// stream thread while streaming, which drops it into this one-slot mailbox from Link::handle.
#pragma once

#include <condition_variable>
#include <cstdint>
#include <mutex>

#include "protocol/gk_protocol.h"

namespace gk::device {

/// How a command ended.
enum class CommandOutcome : std::uint8_t {
  Replied,  ///< the reply with the command's token arrived (an ACK, a NACK or a data reply)
  Timeout,  ///< no reply within the timeout (the link still works)
  Failed,   ///< not sent, or the link ended or failed while waiting (the message says which)
};

/// The token of a host command (every command payload starts with it), for any command type.
void set_command_token(gk_proto_packet &command, std::uint16_t token);
/// The token a device-to-host reply carries (ACK, NACK, CALIB_DATA, TIME_SYNC_REPLY), or 0 for
/// a packet that is no reply (samples, the unsolicited hello, unknown packets).
std::uint16_t reply_token(const gk_proto_packet &packet);

/// The link's command slot and its one awaited reply. Link::command takes the slot (busy) for
/// its whole exchange, sets the token before sending; the link's reader offers every packet, the
/// waiter takes the reply and frees the slot for the next command, which waits on `arrived`
/// meanwhile. All members under mutex; it is never held while another lock is taken.
struct ReplyMailbox {
  std::mutex mutex;
  std::condition_variable arrived;  ///< a reply arrived, or the slot became free
  bool busy = false;                ///< a Link::command holds the slot
  std::uint16_t awaited_token = 0;  ///< 0: nobody waits
  bool filled = false;
  gk_proto_packet reply{};

  /// True (and the reply kept, the waiter woken) if @p packet is the reply awaited. Cheap for
  /// sample frames: no lock is taken for a packet that carries no reply token.
  bool offer(const gk_proto_packet &packet);
};

}  // namespace gk::device
