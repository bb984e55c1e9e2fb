// SPDX-License-Identifier: Apache-2.0
#include "service/out_queue.hpp"

#include <algorithm>
#include <cassert>
#include <cstring>

namespace gk::service {

OutQueue::OutQueue(size_t bytes, size_t max_messages) : ring_(bytes), records_(max_messages) {}

bool OutQueue::fits(size_t len, size_t *offset) const {
  if (count_ == records_.size() || len == 0 || len > ring_.size()) return false;
  if (count_ == 0) {
    *offset = 0;
    return true;
  }
  size_t read_pos = records_[head_].offset;
  if (write_pos_ > read_pos) {
    // Not wrapped: after the newest message, else from the ring's start up to the oldest.
    if (ring_.size() - write_pos_ >= len) {
      *offset = write_pos_;
      return true;
    }
    if (len < read_pos) {
      *offset = 0;
      return true;
    }
    return false;
  }
  // Wrapped: the gap between the newest and the oldest (strictly less: equal means empty).
  if (write_pos_ + len < read_pos) {
    *offset = write_pos_;
    return true;
  }
  return false;
}

bool OutQueue::admit_stream(size_t len, size_t extra) {
  size_t budget = ring_.size() * 3 / 4;
  if (dropping_) budget /= 2;
  size_t offset = 0;
  bool ok = stream_used_ + len <= budget && fits(len + extra, &offset);
  dropping_ = !ok;
  return ok;
}

bool OutQueue::push(const uint8_t *bytes, size_t len, Kind kind) {
  size_t offset = 0;
  if (!fits(len, &offset)) return false;
  std::memcpy(&ring_[offset], bytes, len);
  records_[(head_ + count_) % records_.size()] = {static_cast<uint32_t>(offset),
                                                  static_cast<uint32_t>(len), kind};
  ++count_;
  write_pos_ = offset + len;
  used_ += len;
  if (kind == Kind::stream) stream_used_ += len;
  return true;
}

size_t OutQueue::gather(iovec *iov, size_t max_iov) const {
  size_t filled = 0;
  for (size_t i = 0; i < count_ && filled < max_iov; ++i) {
    const Record &r = records_[(head_ + i) % records_.size()];
    size_t skip = i == 0 ? head_sent_ : 0;
    // iovec's base is not const in POSIX; writev() only reads it.
    iov[filled].iov_base = const_cast<uint8_t *>(&ring_[r.offset + skip]);
    iov[filled].iov_len = r.len - skip;
    ++filled;
  }
  return filled;
}

void OutQueue::consume(size_t n) {
  while (n > 0) {
    assert(count_ > 0);
    const Record &r = records_[head_];
    size_t take = std::min(n, r.len - head_sent_);
    head_sent_ += take;
    n -= take;
    if (head_sent_ < r.len) return;
    used_ -= r.len;
    if (r.kind == Kind::stream) stream_used_ -= r.len;
    head_sent_ = 0;
    head_ = (head_ + 1) % records_.size();
    if (--count_ == 0) write_pos_ = 0;
  }
}

}  // namespace gk::service
