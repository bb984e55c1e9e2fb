// SPDX-License-Identifier: Apache-2.0
#include "transport/replay_stream.hpp"

#include <algorithm>
#include <cstdint>
#include <cstring>

#include "util/clock.hpp"

namespace gk::transport {
namespace {

// The recorded host times are the file's, not trusted: their differences are taken without
// overflow (in unsigned arithmetic, where the difference of two int64 values always fits when
// the second is the larger), a time that goes back counts as no pause, and a pause is capped.
std::int64_t replay_gap_ns(std::int64_t from_ns, std::int64_t to_ns) {
  if (to_ns <= from_ns) return 0;
  const std::uint64_t gap = static_cast<std::uint64_t>(to_ns) - static_cast<std::uint64_t>(from_ns);
  return gap > static_cast<std::uint64_t>(kMaxReplayPauseNs) ? kMaxReplayPauseNs
                                                             : static_cast<std::int64_t>(gap);
}

std::int64_t saturating_add(std::int64_t a, std::int64_t b) {
  std::int64_t sum = 0;
  if (__builtin_add_overflow(a, b, &sum)) return b > 0 ? INT64_MAX : INT64_MIN;
  return sum;
}

}  // namespace

ReplayTurns::ReplayTurns(std::vector<std::uint8_t> link_of_record)
    : link_of_record_(std::move(link_of_record)) {
  std::uint8_t links = 0;
  for (const std::uint8_t link : link_of_record_) links = std::max<std::uint8_t>(links, link);
  closed_.assign(static_cast<std::size_t>(links) + 1, false);
}

bool ReplayTurns::due_locked(std::uint8_t link, std::uint64_t index) {
  if (holder_ != -1) return false;
  // Records of closed links will never be asked for: step over them.
  while (next_ < index && next_ < link_of_record_.size() && link_of_record_[next_] != link &&
         link_of_record_[next_] < closed_.size() && closed_[link_of_record_[next_]]) {
    ++next_;
  }
  return next_ == index;
}

bool ReplayTurns::acquire(std::uint8_t link, std::uint64_t index,
                          std::chrono::nanoseconds timeout) {
  std::unique_lock lock(mutex_);
  if (link >= closed_.size()) return false;
  const auto ready = [&] { return closed_[link] || due_locked(link, index); };
  if (!changed_.wait_for(lock, timeout, ready) || closed_[link]) return false;
  holder_ = link;
  next_ = index + 1;
  return true;
}

void ReplayTurns::release(std::uint8_t link) {
  {
    std::lock_guard lock(mutex_);
    if (holder_ != link) return;
    holder_ = -1;
  }
  changed_.notify_all();
}

void ReplayTurns::close(std::uint8_t link) {
  {
    std::lock_guard lock(mutex_);
    if (link >= closed_.size()) return;
    closed_[link] = true;
    if (holder_ == link) holder_ = -1;
  }
  changed_.notify_all();
}

std::vector<std::unique_ptr<ReplayStream>> ReplayStream::open_all(const std::string &path,
                                                                  bool realtime,
                                                                  std::int64_t anchor_host_ns,
                                                                  GkrecError &error) {
  std::vector<std::unique_ptr<ReplayStream>> streams;
  auto first = open(path, 0, realtime, anchor_host_ns, error);
  if (!first) return {};
  const std::size_t links = first->header().links.size();
  streams.push_back(std::move(first));
  for (std::size_t i = 1; i < links; ++i) {
    auto s = open(path, static_cast<std::uint8_t>(i), realtime, anchor_host_ns, error);
    if (!s) return {};
    streams.push_back(std::move(s));
  }
  if (realtime) return streams;
  // A link without a recorded hello finds its DEVICE_INFO in the records during gk_device_open,
  // before any reader thread runs: taking turns then would stall the open. Such (old) files
  // replay without turns.
  for (const auto &s : streams) {
    if (s->header().links[s->link_].hello.empty()) return streams;
  }
  std::vector<std::uint8_t> order;
  order.reserve(static_cast<std::size_t>(streams.front()->reader_.record_count()));
  GkrecReader::Record record;
  GkrecReader &reader = streams.front()->reader_;
  // Only wire records are handed out: the calibration records are the engine's, read apart
  // (device/recorded_calibration.hpp) and applied at the frame each names.
  while (reader.next(record)) {
    if (record.kind == GkrecKind::Wire) order.push_back(record.link);
  }
  reader.rewind();
  auto turns = std::make_shared<ReplayTurns>(std::move(order));
  for (auto &s : streams) s->turns_ = turns;
  return streams;
}

std::unique_ptr<ReplayStream> ReplayStream::open(const std::string &path, std::uint8_t link,
                                                 bool realtime, std::int64_t anchor_host_ns,
                                                 GkrecError &error) {
  std::unique_ptr<ReplayStream> stream(new ReplayStream());
  if (!stream->reader_.open(path, error)) return nullptr;
  if (link >= stream->reader_.header().links.size()) {
    error = {path + ": recording has no link " + std::to_string(link), 0};
    return nullptr;
  }
  stream->path_ = path;
  stream->link_ = link;
  stream->realtime_ = realtime;
  stream->anchor_host_ns_ = anchor_host_ns;
  // The pacing origin is the first record of any link, so that links stay aligned.
  GkrecReader::Record record;
  bool have_first = false;
  while (!have_first && stream->reader_.next(record)) have_first = record.kind == GkrecKind::Wire;
  stream->first_record_host_ns_ =
      have_first ? record.host_ns : stream->reader_.header().start_host_ns;
  stream->reader_.rewind();
  const auto &hello = stream->reader_.header().links[link].hello;
  stream->pending_.assign(hello.begin(), hello.end());
  stream->pending_due_ns_ = 0;
  stream->timeline_host_ns_ = stream->first_record_host_ns_;
  stream->hello_sent_ = hello.empty();
  return stream;
}

bool ReplayStream::load_next() {
  GkrecReader::Record record;
  while (reader_.next(record)) {
    if (record.kind != GkrecKind::Wire) continue;  // not part of the byte stream (see open_all)
    const std::uint64_t index = record_index_++;
    // Every record of the file, of any link, moves the timeline on: each link's reader walks the
    // whole file, so the links of one recording keep one timeline (and their relative timing).
    timeline_ns_ = saturating_add(timeline_ns_, replay_gap_ns(timeline_host_ns_, record.host_ns));
    timeline_host_ns_ = record.host_ns;
    if (record.link != link_) continue;
    pending_.assign(record.data.begin(), record.data.end());
    pending_pos_ = 0;
    // Non-decreasing and bounded: a hostile time cannot overflow the engine's clock mapping.
    pending_host_ns_ =
        std::clamp(record.host_ns, have_arrival_ ? pending_host_ns_ : 0, kMaxReplayHostNs);
    have_arrival_ = true;
    pending_due_ns_ = timeline_ns_;
    pending_index_ = index;
    awaiting_turn_ = turns_ != nullptr;
    return true;
  }
  return false;
}

IoResult ReplayStream::read(std::span<std::uint8_t> buffer, std::chrono::nanoseconds timeout) {
  std::unique_lock lock(mutex_);
  if (closed_) return {IoStatus::Closed, 0};
  if (pending_pos_ >= pending_.size() && !awaiting_turn_) {
    // Back for more: what we handed out before has been processed.
    if (holding_turn_) {
      turns_->release(link_);
      holding_turn_ = false;
    }
    hello_sent_ = true;
    if (ended_ || !load_next()) {
      ended_ = true;
      if (!reader_.error().message.empty()) return {IoStatus::Error, 0};
      return {IoStatus::EndOfStream, 0};
    }
  }
  if (awaiting_turn_) {
    // Not under our lock: close() must be able to end the wait.
    lock.unlock();
    const bool granted = turns_->acquire(link_, pending_index_, timeout);
    lock.lock();
    if (closed_) {
      if (granted) turns_->release(link_);
      return {IoStatus::Closed, 0};
    }
    if (!granted) return {IoStatus::Timeout, 0};
    awaiting_turn_ = false;
    holding_turn_ = true;
  }
  if (realtime_) {
    const std::int64_t due = saturating_add(anchor_host_ns_, pending_due_ns_);
    const std::int64_t now = util::now_ns();
    if (due > now) {
      const auto wait = std::min<std::int64_t>(due - now, timeout.count());
      wake_.wait_for(lock, std::chrono::nanoseconds(wait), [&] { return closed_; });
      if (closed_) return {IoStatus::Closed, 0};
      if (util::now_ns() < due) return {IoStatus::Timeout, 0};
    }
  }
  const std::size_t n = std::min(buffer.size(), pending_.size() - pending_pos_);
  std::memcpy(buffer.data(), pending_.data() + pending_pos_, n);
  pending_pos_ += n;
  return {IoStatus::Ok, n};
}

IoResult ReplayStream::write(std::span<const std::uint8_t> bytes) {
  std::lock_guard lock(mutex_);
  if (closed_) return {IoStatus::Closed, 0};
  return {IoStatus::Ok, bytes.size()};
}

void ReplayStream::close() {
  {
    std::lock_guard lock(mutex_);
    closed_ = true;
  }
  wake_.notify_all();
  if (turns_) turns_->close(link_);
}

std::optional<std::int64_t> ReplayStream::arrival_host_ns() const {
  std::lock_guard lock(mutex_);
  if (realtime_ || !have_arrival_) return std::nullopt;
  return pending_host_ns_;
}

std::string ReplayStream::describe() const {
  return "replay://" + path_ + " (link " + std::to_string(link_) + ": " +
         reader_.header().links[link_].name + ")";
}

std::string ReplayStream::error_message() const {
  std::lock_guard lock(mutex_);
  return reader_.error().message;
}

}  // namespace gk::transport
