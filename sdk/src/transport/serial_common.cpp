// SPDX-License-Identifier: Apache-2.0
// The platform-independent half of serial:// (serial_common.hpp): the rate table, the flow
// option, the stream's bookkeeping of calls inside the port, and the shared messages. The
// platform files (serial_posix.cpp, serial_win32.cpp) open, configure, read and write.
#include "transport/serial_common.hpp"

#include <algorithm>
#include <array>
#include <utility>

#include "util/error.hpp"

namespace gk::transport {
namespace {

constexpr std::array<std::uint32_t, 11> kRates = {1200,  2400,   4800,   9600,   19200, 38400,
                                                  57600, 115200, 230400, 460800, 921600};

}  // namespace

std::span<const std::uint32_t> standard_baud_rates() { return kRates; }

std::string baud_rate_list() {
  std::string list;
  for (const std::uint32_t r : kRates) list += (list.empty() ? "" : ", ") + std::to_string(r);
  return list;
}

std::optional<FlowControl> parse_flow_control(std::string_view text) {
  if (text == "none") return FlowControl::None;
  if (text == "rtscts") return FlowControl::RtsCts;
  return std::nullopt;
}

std::string_view flow_control_name(FlowControl flow) {
  return flow == FlowControl::RtsCts ? "rtscts" : "none";
}

Reopener SerialStream::reopener() const {
  return [path = path_, options = options_]() -> std::unique_ptr<ByteStream> {
    return SerialStream::open(path, options);
  };
}

namespace serial_detail {

void check_options(const std::string &path, const SerialOptions &options,
                   std::string_view example) {
  if (std::find(kRates.begin(), kRates.end(), options.baud) == kRates.end()) {
    util::raise(util::Errc::invalid_argument,
                "serial://{}: baud={} is not a standard rate (use one of: {})", path, options.baud,
                baud_rate_list());
  }
  if (path.empty()) {
    util::raise(util::Errc::invalid_argument, "serial:// needs a port: {}", example);
  }
}

std::string description(const std::string &path, const SerialOptions &options) {
  return "serial://" + path + "?baud=" + std::to_string(options.baud) +
         (options.flow == FlowControl::RtsCts ? "&flow=rtscts" : "");
}

void raise_missing(const std::string &path) {
  util::raise(util::Errc::not_found, "serial port '{}' does not exist", path);
}

void raise_busy(const std::string &path, std::string_view how, std::string_view examples) {
  util::raise(util::Errc::io, "serial port '{}' is busy: another program {} (close it, e.g. {})",
              path, how, examples);
}

std::string hangup_message(std::string_view detail) {
  return fmt::format("the port hung up (the device or the other end went away{}{})",
                     detail.empty() ? "" : "; ", detail);
}

std::string write_timeout_message(const SerialOptions &options, std::size_t done,
                                  std::size_t total) {
  return fmt::format("write timed out after {} ms with {} of {} bytes sent{}",
                     options.write_timeout.count(), done, total,
                     options.flow == FlowControl::RtsCts ? " (CTS is held low?)" : "");
}

}  // namespace serial_detail

// The stream's bookkeeping: read() and write() count themselves in active_, so that close()
// from another thread never releases the port under a call (release_locked() is per platform).
bool SerialStream::enter() {
  std::lock_guard lock(mutex_);
  if (closed_) return false;
  ++active_;
  return true;
}

void SerialStream::leave() {
  std::lock_guard lock(mutex_);
  --active_;
  if (closed_ && active_ == 0) release_locked();
}

void SerialStream::set_error(std::string message) {
  std::lock_guard lock(mutex_);
  error_ = std::move(message);
}

IoResult SerialStream::fail(IoStatus status, std::string message) {
  set_error(std::move(message));
  return {status, 0};
}

std::string SerialStream::describe() const { return description_; }

std::string SerialStream::error_message() const {
  std::lock_guard lock(mutex_);
  return error_;
}

}  // namespace gk::transport
