// SPDX-License-Identifier: Apache-2.0
// Link's commands that wait for a reply (link_commands.hpp). Kept apart from device.cpp, which
// holds the stream thread and the pipeline: this file is the request/reply half of the link.
#include "device/link_commands.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <chrono>

#include "device/device.hpp"
#include "util/clock.hpp"

namespace gk::device {

namespace {

// How long one read or wait lasts before the deadline and the link's end are checked again.
constexpr std::int64_t kPollNs = 20'000'000;

}  // namespace

void set_command_token(gk_proto_packet &c, std::uint16_t token) {
  switch (c.type) {
    case GK_PROTO_PKT_CMD_SET_RATE:
      c.body.set_rate.token = token;
      break;
    case GK_PROTO_PKT_CMD_SET_MODE:
      c.body.set_mode.token = token;
      break;
    case GK_PROTO_PKT_CMD_TIME_SYNC:
      c.body.time_sync.token = token;
      break;
    case GK_PROTO_PKT_CMD_READ_CALIB:
      c.body.read_calib.token = token;
      break;
    case GK_PROTO_PKT_CMD_WRITE_CALIB:
      c.body.write_calib.token = token;
      break;
    case GK_PROTO_PKT_CMD_REBOOT_BOOTLOADER:
      c.body.reboot.token = token;
      break;
    default:  // GET_INFO, START, STOP
      c.body.cmd.token = token;
      break;
  }
}

std::uint16_t reply_token(const gk_proto_packet &p) {
  switch (p.type) {
    case GK_PROTO_PKT_ACK:
      return p.body.ack.token;
    case GK_PROTO_PKT_NACK:
      return p.body.nack.token;
    case GK_PROTO_PKT_CALIB_DATA:
      return p.body.calib_data.token;
    case GK_PROTO_PKT_TIME_SYNC_REPLY:
      return p.body.time_sync_reply.token;
    default:
      return 0;
  }
}

bool ReplyMailbox::offer(const gk_proto_packet &packet) {
  const std::uint16_t token = reply_token(packet);
  if (token == 0) return false;
  {
    std::lock_guard lock(mutex);
    if (awaited_token == 0 || token != awaited_token || filled) return false;
    reply = packet;
    filled = true;
  }
  arrived.notify_all();
  return true;
}

bool Link::answers_commands() const { return answers_commands_; }

std::uint16_t Link::take_token() {
  std::uint16_t token = 0;
  while (token == 0) token = next_token_.fetch_add(1, std::memory_order_relaxed);  // 0: no token
  return token;
}

bool Link::calibration_blob_stored() const {
  const std::int8_t known = blob_stored_.load(std::memory_order_acquire);
  if (known >= 0) return known == 1;
  return (info().flags & GK_PROTO_INFO_CALIB_STORED) != 0;
}

void Link::note_calibration_blob_written(bool stored) {
  blob_stored_.store(stored ? 1 : 0, std::memory_order_release);
}

CommandOutcome Link::command(gk_proto_packet &command, std::int64_t timeout_ns,
                             gk_proto_packet &reply, std::string &why) {
  const char *name = gk_proto_packet_type_string(command.type);
  if (!answers_commands()) {
    why =
        fmt::format("{}: {} not sent: nothing at the other end answers commands", describe(), name);
    return CommandOutcome::Failed;
  }
  {
    // One command at a time: another thread's exchange ends before this one starts.
    std::unique_lock lock(replies_.mutex);
    replies_.arrived.wait(lock, [this] { return !replies_.busy; });
    replies_.busy = true;
  }
  struct FreeSlot {
    ReplyMailbox &slot;
    ~FreeSlot() {
      {
        std::lock_guard lock(slot.mutex);
        slot.busy = false;
      }
      slot.arrived.notify_all();
    }
  } free_slot{replies_};
  const std::uint16_t token = take_token();
  set_command_token(command, token);
  std::uint8_t frame[GK_PROTO_MAX_FRAME_BYTES];
  std::size_t len = 0;
  if (const gk_proto_result r = gk_proto_encode(frame, sizeof frame, &len, &command);
      r != GK_PROTO_OK) {
    why = fmt::format("{}: cannot encode {}: {}", describe(), name, gk_proto_result_string(r));
    return CommandOutcome::Failed;
  }
  {
    // Armed before the bytes leave: on a fast link the reply may come back before write returns.
    std::lock_guard lock(replies_.mutex);
    replies_.awaited_token = token;
    replies_.filled = false;
  }
  const auto disarm = [this] {
    std::lock_guard lock(replies_.mutex);
    replies_.awaited_token = 0;
  };
  {
    std::lock_guard lock(write_mutex_);
    if (stream_->write({frame, len}).status != transport::IoStatus::Ok) {
      disarm();
      why = fmt::format("{}: cannot send {}: {}", describe(), name, stream_->error_message());
      return CommandOutcome::Failed;
    }
  }
  const std::int64_t deadline = util::now_ns() + timeout_ns;
  const bool streaming = thread_.joinable();
  std::uint8_t buffer[4096];
  while (true) {
    {
      std::unique_lock lock(replies_.mutex);
      if (streaming && !replies_.filled) {
        // The stream thread reads; Link::handle offers the reply to the mailbox.
        const std::int64_t left = std::max<std::int64_t>(0, deadline - util::now_ns());
        replies_.arrived.wait_for(lock, std::chrono::nanoseconds(std::min(left, kPollNs)),
                                  [this] { return replies_.filled; });
      }
      if (replies_.filled) {
        reply = replies_.reply;
        replies_.awaited_token = 0;
        replies_.filled = false;
        return CommandOutcome::Replied;
      }
    }
    const std::int64_t left = deadline - util::now_ns();
    if (left <= 0) {
      disarm();
      why =
          fmt::format("{}: no reply to {} within {} ms", describe(), name, timeout_ns / 1'000'000);
      return CommandOutcome::Timeout;
    }
    if (streaming) {
      std::lock_guard lock(mutex_);
      if (ended_) {
        disarm();
        why =
            fmt::format("{}: the stream ended while waiting for the reply to {}", describe(), name);
        return CommandOutcome::Failed;
      }
      continue;
    }
    // Not started: nobody else reads the stream, so this thread does, as handshake() does.
    // Whatever else arrives (samples, a hello) goes through the pipeline as usual.
    const transport::IoResult r =
        stream_->read(buffer, std::chrono::nanoseconds(std::min(left, kPollNs)));
    if (r.status == transport::IoStatus::Ok) {
      process({buffer, r.bytes}, util::now_ns());
      if (foreign_hello_seen_) {
        // Another glove is on the port now: it is not the one the command was meant for (the
        // stream thread reports WRONG_GLOVE once started).
        disarm();
        why = fmt::format("{} (waiting for the reply to {})", foreign_why_, name);
        return CommandOutcome::Failed;
      }
    } else if (r.status != transport::IoStatus::Timeout) {
      disarm();
      why = fmt::format("{}: waiting for the reply to {}: {}", describe(), name,
                        r.status == transport::IoStatus::EndOfStream ? "the stream ended"
                        : r.status == transport::IoStatus::Closed    ? "the stream was closed"
                                                                     : stream_->error_message());
      return CommandOutcome::Failed;
    }
  }
}

}  // namespace gk::device
