// SPDX-License-Identifier: Apache-2.0
// The glove's own copy of its calibration (issue 6 item 3): the host side of the transfer of the
// calibration blob (store/calibration_blob.hpp, docs/formats.md "Calibration blob (device copy)")
// over a Link, with CMD_READ_CALIB / CALIB_DATA and CMD_WRITE_CALIB (docs/protocol.md
// "Commands and replies"). The glove keeps the blob in flash, so the calibration travels with it
// to the next PC; the engine compares it with the host file (stored_calibration.hpp,
// choose_newer) and says which one it used.
//
// Every function works before Link::start (the caller's thread reads the link, as the hello
// does: what Device::open needs) and while streaming (the stream thread hands the replies
// over). Not concurrently with Link::start/stop on the same link; calls on one link are
// serialised by Link::command. A link that answers no commands (replay://, feed://) is never
// asked: the calls return at once, without waiting for a timeout.
//
// Cost: a 4 KiB blob is 16 chunks of 256 bytes, one round trip each: a few ms over USB or a
// pty, about 0.4 s over a 115200-baud Bluetooth link; the commit adds the flash erase (up to
// 2 s typical on the STM32F405).
#pragma once

#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "store/calibration_blob.hpp"
#include "store/calibration_record.hpp"

namespace gk::device {

class Link;

/// Timeouts of the transfer, from docs/protocol.md "Timeouts": a device answers a command within
/// 50 ms (a commit, which erases a flash sector, within 5 s); the host waits 500 ms (5.5 s),
/// retries once with a new token, then gives up. A transfer stops at its first command that
/// gets no reply, so a silent glove costs one command's wait, not one per chunk.
struct DeviceCopyParams {
  std::int64_t reply_timeout_ns = 500'000'000;     ///< per READ/WRITE chunk
  std::int64_t commit_timeout_ns = 5'500'000'000;  ///< the chunk with GK_PROTO_CALIB_COMMIT
  int retries = 1;                                 ///< extra tries per command (new token each)
};

/// How a transfer ended.
enum class DeviceCopyStatus : std::uint8_t {
  Ok = 0,             ///< read: a valid record of this glove; write/clear: stored and committed
  NotAsked = 1,       ///< the link answers no commands (a recording, a feed): nothing was sent
  NoneStored = 2,     ///< read: the glove holds no blob (DEVICE_INFO flag clear, or length 0)
  NoStorage = 3,      ///< the glove has no calibration storage (calib_capacity_bytes 0)
  Refused = 4,        ///< the glove NACKed a command (the message names the reason)
  Timeout = 5,        ///< a command got no reply within the timeout, after the retries
  LinkError = 6,      ///< the link failed or ended, or a reply made no sense (wrong offset...)
  InvalidBlob = 7,    ///< read: the blob is not a valid calibration of this glove (blob_error)
  InvalidRecord = 8,  ///< write: the record cannot be encoded (blob_error: Invalid, TooLarge)
};

/// "Ok", "NotAsked", ...
std::string_view device_copy_status_name(DeviceCopyStatus status);

struct DeviceCopyResult {
  DeviceCopyStatus status = DeviceCopyStatus::LinkError;
  /// Read with status Ok: the decoded record (store::decode_blob checked it against the
  /// glove's serial number and side and ran store::validate()).
  std::optional<store::CalibrationRecord> record;
  /// Empty for Ok, NotAsked and NoneStored; otherwise a sentence starting with the link's
  /// description, e.g. "sim://?side=left...: the glove refused CMD_WRITE_CALIB at offset 3840
  /// of 3372: CALIB_INVALID (the committed blob failed the device's checks)".
  std::string message;
  /// InvalidBlob / InvalidRecord: what store::decode_blob / encode_blob said.
  std::optional<store::BlobError> blob_error;
  /// Bytes moved (the blob's length for a read or write that got that far).
  std::size_t bytes = 0;
  bool ok() const { return status == DeviceCopyStatus::Ok; }
};

/// Reads the glove's copy: nothing is sent when the link answers no commands or the glove says
/// it holds no blob (Link::calibration_blob_stored); otherwise CMD_READ_CALIB chunks of
/// GK_PROTO_CALIB_CHUNK_MAX bytes until CALIB_DATA's total_length, then store::decode_blob
/// with the glove's identity (serial number and side from its DEVICE_INFO).
DeviceCopyResult read_device_copy(Link &link, const DeviceCopyParams &params);

/// The same for a caller that only needs the record: nullopt with @p why empty when there is
/// simply nothing to read (NotAsked, NoneStored, NoStorage); nullopt with @p why set when the
/// glove's copy could not be read or is unusable (Refused, Timeout, LinkError, InvalidBlob), so
/// that the caller can say why it fell back to the host file.
std::optional<store::CalibrationRecord> read_device_copy(Link &link, std::string &why);

/// Stores @p record in the glove: store::encode_blob for the glove's calib_capacity_bytes (its
/// reasons shortened to fit), CMD_WRITE_CALIB chunks at increasing offsets, the last with
/// GK_PROTO_CALIB_COMMIT; each chunk ACKed. A NACK stops the transfer: the glove keeps the blob
/// it had (its two flash slots; the chunks of an unfinished transfer are never committed).
/// Returns NotAsked for a recording without sending anything.
DeviceCopyResult write_device_copy(Link &link, const store::CalibrationRecord &record,
                                   const DeviceCopyParams &params);

/// The same, true when stored; false with @p why set otherwise (NotAsked included: a caller
/// that skips recordings checks Link::answers_commands() first).
bool write_device_copy(Link &link, const store::CalibrationRecord &record, std::string &why);

/// Retires the glove's copy (a calibration reset): commits an empty blob, which the glove
/// reports as "none stored". NotAsked for a recording; Ok at once when none is stored.
DeviceCopyResult clear_device_copy(Link &link, const DeviceCopyParams &params = {});

/// The raw transfer under the three above, for any bytes (tests, tools). read_device_blob's
/// result has no record; its bytes are in @p blob (empty: none stored).
DeviceCopyResult read_device_blob(Link &link, std::vector<std::uint8_t> &blob,
                                  const DeviceCopyParams &params = {});
/// Writes @p blob as it is (no check of its content: the glove moves opaque bytes); an empty
/// blob clears. The glove refuses one longer than its capacity (OUT_OF_RANGE).
DeviceCopyResult write_device_blob(Link &link, std::span<const std::uint8_t> blob,
                                   const DeviceCopyParams &params = {});

/// The NACK reason byte in words: "CALIB_INVALID (the committed blob failed the device's
/// checks)"; "reason N (unknown to this library)" for any other value.
std::string nack_reason_text(std::uint8_t reason);

}  // namespace gk::device
