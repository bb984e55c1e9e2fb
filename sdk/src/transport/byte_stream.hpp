// SPDX-License-Identifier: Apache-2.0
// The byte-stream interface every transport backend implements (serial, hid, replay, sim).
// Backends move bytes only; framing and meaning belong to protocol/ and device/.
#pragma once

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <span>
#include <string>

namespace gk::transport {

/// Outcome of a read or write. Returned, not thrown: these happen on the per-frame path.
enum class IoStatus {
  Ok,            ///< bytes were moved (possibly fewer than asked)
  Timeout,       ///< nothing arrived within the timeout; the stream is still usable
  EndOfStream,   ///< a finite source (a recording) is exhausted; nothing more will come
  Disconnected,  ///< the link went away (peer closed, port removed); a reopen may bring it back
  Closed,        ///< close() was called on this stream
  Error,         ///< an OS error; error_message() says which
};

struct IoResult {
  IoStatus status = IoStatus::Ok;
  std::size_t bytes = 0;
};

class ByteStream;

/// Opens a transport again after its link went away: the same port, the same glove. Throws
/// util::Error while it is not back (device/device.cpp's reconnect loop tries again later).
using Reopener = std::function<std::unique_ptr<ByteStream>()>;

class ByteStream {
 public:
  virtual ~ByteStream() = default;
  ByteStream() = default;
  ByteStream(const ByteStream &) = delete;
  ByteStream &operator=(const ByteStream &) = delete;

  /// Reads what is available into @p buffer, waiting at most @p timeout for the first byte.
  /// Called from one thread at a time (the device's stream thread).
  virtual IoResult read(std::span<std::uint8_t> buffer, std::chrono::nanoseconds timeout) = 0;

  /// Writes all of @p bytes (host commands). May be called from any thread, serialised by the
  /// caller with other writes.
  virtual IoResult write(std::span<const std::uint8_t> bytes) = 0;

  /// Makes a blocked read() return IoStatus::Closed; later calls return Closed. Thread-safe.
  virtual void close() = 0;

  /// Human-readable identity for logs and errors, e.g. "serial:///dev/rfcomm0".
  virtual std::string describe() const = 0;

  /// Message for the last IoStatus::Error or Disconnected.
  virtual std::string error_message() const { return {}; }

  /// Whether a device at the other end answers host commands (docs/protocol.md "Commands and
  /// replies"). False for a recording: nothing will ever reply, so a caller that needs a reply
  /// (the calibration transfer, device/device_copy.hpp) does not even ask.
  virtual bool answers_commands() const { return true; }

  /// Whether the bytes come at the device's pace, so that a stream bringing no frame for long
  /// means a glove that fell silent (the engine's data timeout, docs/transports.md "Data
  /// timeout"). True for a live glove; false for a recording and for a simulator run as fast as
  /// it is read, whose pace is the reader's (it waits, for example, for the other glove's turn).
  virtual bool device_paced() const { return answers_commands(); }

  /// How this transport is opened again once it reported Disconnected or Error (docs/
  /// transports.md "Disconnect and reconnect"): serial:// its path with its options, hid:// its
  /// VID:PID and serial number. Empty (the default) for a stream that cannot come back: a
  /// recording or the simulator has nothing to reopen, and the engine then stops at
  /// DISCONNECTED. Asked once, when the engine takes the stream; the opener may outlive it and
  /// is called from the engine's stream thread only.
  virtual Reopener reopener() const { return {}; }

  /// The host time at which the bytes of the last successful read() arrived the first time, when
  /// the stream replays them (a recording as fast as it runs): the engine then maps the device
  /// clock with the recorded times, as the live run did (docs/recording.md, "Replay"). nullopt
  /// for live streams (the engine takes the time of the read).
  virtual std::optional<std::int64_t> arrival_host_ns() const { return std::nullopt; }
};

}  // namespace gk::transport
