// replay://PATH: one link of a .gkrec recording as a byte stream, in real time (at the recorded
// pace) or as fast as the reader takes it.
#pragma once

#include <condition_variable>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>

#include "transport/byte_stream.hpp"
#include "transport/gkrec.hpp"

namespace gk::transport {

class ReplayStream final : public ByteStream {
 public:
  /// Opens link @p link of @p path; the whole file is checked first (GkrecReader::open).
  /// @p anchor_host_ns: host time at which the recording's first record is replayed; links of one
  /// recording share it so that their relative timing is kept. Ignored when !realtime.
  static std::unique_ptr<ReplayStream> open(const std::string &path, std::uint8_t link,
                                            bool realtime, std::int64_t anchor_host_ns,
                                            GkrecError &error);

  IoResult read(std::span<std::uint8_t> buffer, std::chrono::nanoseconds timeout) override;
  /// Host commands have no device to reach in a recording: accepted and dropped.
  IoResult write(std::span<const std::uint8_t> bytes) override;
  /// A recording replays what a device sent; it answers no command.
  bool answers_commands() const override { return false; }
  void close() override;
  std::string describe() const override;
  std::string error_message() const override;

  const GkrecHeader &header() const { return reader_.header(); }

  /// Host time of the first record in the file (the pacing origin).
  std::int64_t first_record_host_ns() const { return first_record_host_ns_; }

 private:
  ReplayStream() = default;
  bool load_next();  // fills pending_ from the next record of our link

  GkrecReader reader_;
  std::string path_;
  std::uint8_t link_ = 0;
  bool realtime_ = true;
  std::int64_t anchor_host_ns_ = 0;
  std::int64_t first_record_host_ns_ = 0;
  std::vector<std::uint8_t> pending_;
  std::size_t pending_pos_ = 0;
  std::int64_t pending_host_ns_ = 0;
  bool hello_sent_ = false;
  bool ended_ = false;

  mutable std::mutex mutex_;
  std::condition_variable wake_;
  bool closed_ = false;
};

}  // namespace gk::transport
