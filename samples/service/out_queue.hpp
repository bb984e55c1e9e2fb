// SPDX-License-Identifier: Apache-2.0
// One client's bounded queue of encoded messages (docs/service.md "Limits"). Not thread-safe: the
// client's mutex guards it. Its buffer is allocated once, when the client is accepted, so the
// glove's callback thread never allocates or waits on a client: a stream message (frame, pose)
// that does not fit is refused (the caller counts it and later tells the client with a GAP).
#pragma once

#include <sys/uio.h>

#include <cstddef>
#include <cstdint>
#include <vector>

namespace gk::service {

class OutQueue {
 public:
  enum class Kind : uint8_t { stream, control };

  /// A ring of @p bytes bytes holding at most @p max_messages messages. Stream messages may
  /// fill only 3/4 of it: the rest is kept for control messages (replies, events, link states,
  /// the GAP itself), which are refused only when the whole ring is full.
  OutQueue(size_t bytes, size_t max_messages);

  /// Whether a stream message of @p len bytes (plus @p extra bytes of control messages queued
  /// before it) may be queued now. After a refusal, none is taken until the backlog is under
  /// half the stream budget (hysteresis: one GAP per stall, not one per frame at the edge).
  bool admit_stream(size_t len, size_t extra);

  /// Queues a copy of @p bytes; false if it does not fit.
  bool push(const uint8_t *bytes, size_t len, Kind kind);

  bool empty() const { return count_ == 0; }
  size_t size() const { return count_; }
  size_t bytes_queued() const { return used_; }

  /// Points up to @p max_iov entries of @p iov at the unsent bytes, oldest first (the head's
  /// rest, then whole messages), for one writev()/sendmsg(): a client that fell behind gets its
  /// backlog in one system call instead of one per message. Returns the entries filled.
  size_t gather(iovec *iov, size_t max_iov) const;
  /// Marks @p n more bytes sent, oldest first (@p n may span several messages, as gather()
  /// handed them out); pops each message whose bytes are all sent.
  void consume(size_t n);

 private:
  struct Record {
    uint32_t offset;
    uint32_t len;
    Kind kind;
  };
  bool fits(size_t len, size_t *offset) const;

  std::vector<uint8_t> ring_;
  std::vector<Record> records_;
  size_t head_ = 0;       // oldest record
  size_t count_ = 0;      // records queued
  size_t write_pos_ = 0;  // where the next message starts (or 0 after a wrap)
  size_t used_ = 0;       // bytes of queued messages
  size_t stream_used_ = 0;
  size_t head_sent_ = 0;
  bool dropping_ = false;
};

}  // namespace gk::service
