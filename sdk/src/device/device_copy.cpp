// SPDX-License-Identifier: Apache-2.0
#include "device/device_copy.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cstring>

#include "device/device.hpp"

namespace gk::device {

namespace {

DeviceCopyResult result(DeviceCopyStatus status, std::string message = {}) {
  DeviceCopyResult r;
  r.status = status;
  r.message = std::move(message);
  return r;
}

skeleton::Side skeleton_side(gk_side side) {
  return side == GK_SIDE_LEFT ? skeleton::Side::Left : skeleton::Side::Right;
}

// One command with its retries (a new token each, as Link::command assigns them). Ok: @p reply
// is the device's answer and not a NACK. A NACK is final: retrying would be refused the same.
DeviceCopyResult exchange(Link &link, gk_proto_packet command, std::int64_t timeout_ns, int retries,
                          gk_proto_packet &reply, std::string_view what) {
  std::string why;
  for (int attempt = 0; attempt <= retries; ++attempt) {
    const CommandOutcome outcome = link.command(command, timeout_ns, reply, why);
    if (outcome == CommandOutcome::Failed) return result(DeviceCopyStatus::LinkError, why);
    if (outcome == CommandOutcome::Timeout) continue;
    if (reply.type == GK_PROTO_PKT_NACK) {
      return result(DeviceCopyStatus::Refused,
                    fmt::format("{}: the glove refused {} {}: {}", link.describe(),
                                gk_proto_packet_type_string(command.type), what,
                                nack_reason_text(reply.body.nack.reason)));
    }
    return result(DeviceCopyStatus::Ok);
  }
  return result(DeviceCopyStatus::Timeout,
                fmt::format("{} ({} tries; is the firmware older than the calibration commands?)",
                            why, retries + 1));
}

DeviceCopyResult unexpected(Link &link, const gk_proto_packet &reply, std::string_view expected) {
  return result(DeviceCopyStatus::LinkError,
                fmt::format("{}: expected {} in reply, the glove sent {}", link.describe(),
                            expected, gk_proto_packet_type_string(reply.type)));
}

}  // namespace

std::string_view device_copy_status_name(DeviceCopyStatus status) {
  switch (status) {
    case DeviceCopyStatus::Ok:
      return "Ok";
    case DeviceCopyStatus::NotAsked:
      return "NotAsked";
    case DeviceCopyStatus::NoneStored:
      return "NoneStored";
    case DeviceCopyStatus::NoStorage:
      return "NoStorage";
    case DeviceCopyStatus::Refused:
      return "Refused";
    case DeviceCopyStatus::Timeout:
      return "Timeout";
    case DeviceCopyStatus::LinkError:
      return "LinkError";
    case DeviceCopyStatus::InvalidBlob:
      return "InvalidBlob";
    case DeviceCopyStatus::InvalidRecord:
      return "InvalidRecord";
  }
  return "Unknown";
}

std::string nack_reason_text(std::uint8_t reason) {
  switch (reason) {
    case GK_PROTO_NACK_UNKNOWN_COMMAND:
      return "UNKNOWN_COMMAND (the firmware does not know this command)";
    case GK_PROTO_NACK_MALFORMED:
      return "MALFORMED (the payload is too short or a field is invalid)";
    case GK_PROTO_NACK_BAD_ARGUMENT:
      return "BAD_ARGUMENT (a value the device does not support)";
    case GK_PROTO_NACK_WRONG_STATE:
      return "WRONG_STATE (not possible in the device's present state)";
    case GK_PROTO_NACK_UNSUPPORTED:
      return "UNSUPPORTED (not available on this hardware or firmware)";
    case GK_PROTO_NACK_OUT_OF_RANGE:
      return "OUT_OF_RANGE (offset or length beyond the device's calibration storage)";
    case GK_PROTO_NACK_STORAGE_ERROR:
      return "STORAGE_ERROR (the flash erase or write failed; the previous copy is kept)";
    case GK_PROTO_NACK_CALIB_INVALID:
      return "CALIB_INVALID (the committed blob failed the device's checks)";
    case GK_PROTO_NACK_BUSY:
      return "BUSY (a previous command is still running)";
    default:
      return fmt::format("reason {} (unknown to this library)", reason);
  }
}

DeviceCopyResult read_device_blob(Link &link, std::vector<std::uint8_t> &blob,
                                  const DeviceCopyParams &params) {
  blob.clear();
  if (!link.answers_commands()) return result(DeviceCopyStatus::NotAsked);
  const std::uint32_t capacity = link.info().calib_capacity_bytes;
  if (capacity == 0) {
    return result(DeviceCopyStatus::NoStorage,
                  fmt::format("{}: the glove has no calibration storage", link.describe()));
  }
  if (!link.calibration_blob_stored()) return result(DeviceCopyStatus::NoneStored);
  std::uint32_t offset = 0;
  std::uint32_t total = 0;
  bool first = true;
  while (first || offset < total) {
    const std::uint32_t room = first ? capacity : total - offset;
    gk_proto_packet command{};
    command.type = GK_PROTO_PKT_CMD_READ_CALIB;
    command.body.read_calib.offset = offset;
    command.body.read_calib.length =
        static_cast<std::uint16_t>(std::min<std::uint32_t>(GK_PROTO_CALIB_CHUNK_MAX, room));
    gk_proto_packet reply{};
    DeviceCopyResult r = exchange(link, command, params.reply_timeout_ns, params.retries, reply,
                                  fmt::format("at offset {}", offset));
    if (!r.ok()) return r;
    if (reply.type != GK_PROTO_PKT_CALIB_DATA) return unexpected(link, reply, "CALIB_DATA");
    const gk_proto_calib_data &d = reply.body.calib_data;
    if (d.offset != offset) {
      return result(DeviceCopyStatus::LinkError,
                    fmt::format("{}: asked for the calibration blob at offset {}, got offset {}",
                                link.describe(), offset, d.offset));
    }
    if (first) {
      total = d.total_length;
      if (total == 0) return result(DeviceCopyStatus::NoneStored);
      if (total > capacity) {
        return result(DeviceCopyStatus::LinkError,
                      fmt::format("{}: the glove says its calibration blob has {} bytes, more "
                                  "than its capacity of {}",
                                  link.describe(), total, capacity));
      }
      blob.reserve(total);
      first = false;
    } else if (d.total_length != total) {
      return result(DeviceCopyStatus::LinkError,
                    fmt::format("{}: the stored calibration blob changed during the read ({} "
                                "bytes, then {})",
                                link.describe(), total, d.total_length));
    }
    if (d.length == 0 || d.length > command.body.read_calib.length || d.length > total - offset) {
      return result(
          DeviceCopyStatus::LinkError,
          fmt::format("{}: asked for {} bytes of the calibration blob at offset {} of "
                      "{}, got {}",
                      link.describe(), command.body.read_calib.length, offset, total, d.length));
    }
    blob.insert(blob.end(), d.data, d.data + d.length);
    offset += d.length;
  }
  DeviceCopyResult r = result(DeviceCopyStatus::Ok);
  r.bytes = blob.size();
  return r;
}

DeviceCopyResult write_device_blob(Link &link, std::span<const std::uint8_t> blob,
                                   const DeviceCopyParams &params) {
  if (!link.answers_commands()) return result(DeviceCopyStatus::NotAsked);
  if (link.info().calib_capacity_bytes == 0) {
    return result(DeviceCopyStatus::NoStorage,
                  fmt::format("{}: the glove has no calibration storage", link.describe()));
  }
  const auto total = static_cast<std::uint32_t>(blob.size());
  std::uint32_t offset = 0;
  do {
    const auto n = static_cast<std::uint16_t>(
        std::min<std::size_t>(GK_PROTO_CALIB_CHUNK_MAX, blob.size() - offset));
    const bool last = offset + n == total;
    gk_proto_packet command{};
    command.type = GK_PROTO_PKT_CMD_WRITE_CALIB;
    gk_proto_cmd_write_calib &w = command.body.write_calib;
    w.offset = offset;
    w.total_length = total;
    w.flags = last ? GK_PROTO_CALIB_COMMIT : 0;
    w.length = n;
    if (n > 0) std::memcpy(w.data, blob.data() + offset, n);
    gk_proto_packet reply{};
    DeviceCopyResult r = exchange(
        link, command, last ? params.commit_timeout_ns : params.reply_timeout_ns, params.retries,
        reply, fmt::format("at offset {} of {}{}", offset, total, last ? " (commit)" : ""));
    if (!r.ok()) return r;
    if (reply.type != GK_PROTO_PKT_ACK) return unexpected(link, reply, "ACK");
    offset += n;
  } while (offset < total);
  link.note_calibration_blob_written(total > 0);
  DeviceCopyResult r = result(DeviceCopyStatus::Ok);
  r.bytes = total;
  return r;
}

DeviceCopyResult read_device_copy(Link &link, const DeviceCopyParams &params) {
  std::vector<std::uint8_t> blob;
  DeviceCopyResult r = read_device_blob(link, blob, params);
  if (!r.ok()) return r;
  const store::DeviceIdentity identity{link.info().serial, skeleton_side(link.side())};
  store::BlobError error;
  r.record = store::decode_blob(blob, error, identity);
  if (!r.record) {
    r.status = DeviceCopyStatus::InvalidBlob;
    r.message = fmt::format("{}: the glove's calibration copy is not usable: {}", link.describe(),
                            error.message);
    r.blob_error = std::move(error);
  }
  return r;
}

std::optional<store::CalibrationRecord> read_device_copy(Link &link, std::string &why) {
  DeviceCopyResult r = read_device_copy(link, DeviceCopyParams{});
  why = std::move(r.message);
  return std::move(r.record);
}

DeviceCopyResult write_device_copy(Link &link, const store::CalibrationRecord &record,
                                   const DeviceCopyParams &params) {
  if (!link.answers_commands()) return result(DeviceCopyStatus::NotAsked);
  const gk_proto_device_info &info = link.info();
  if (info.calib_capacity_bytes == 0) {
    return result(DeviceCopyStatus::NoStorage,
                  fmt::format("{}: the glove has no calibration storage", link.describe()));
  }
  // A copy the glove would refuse to hand back (decode_blob checks the identity) is not written.
  if (record.serial != info.serial || record.side != skeleton_side(link.side())) {
    return result(DeviceCopyStatus::InvalidRecord,
                  fmt::format("{}: the calibration is of the {} glove {}, not of this {} glove {}",
                              link.describe(), skeleton::side_name(record.side),
                              store::quoted_for_message(record.serial),
                              skeleton::side_name(skeleton_side(link.side())),
                              store::quoted_for_message(info.serial)));
  }
  store::BlobError error;
  const std::optional<std::vector<std::uint8_t>> blob =
      store::encode_blob(record, error, info.calib_capacity_bytes);
  if (!blob) {
    DeviceCopyResult r = result(DeviceCopyStatus::InvalidRecord,
                                fmt::format("{}: {}", link.describe(), error.message));
    r.blob_error = std::move(error);
    return r;
  }
  return write_device_blob(link, *blob, params);
}

bool write_device_copy(Link &link, const store::CalibrationRecord &record, std::string &why) {
  DeviceCopyResult r = write_device_copy(link, record, DeviceCopyParams{});
  if (r.status == DeviceCopyStatus::NotAsked) {
    r.message = fmt::format("{}: a recording cannot store a calibration", link.describe());
  }
  why = std::move(r.message);
  return r.ok();
}

DeviceCopyResult clear_device_copy(Link &link, const DeviceCopyParams &params) {
  if (!link.answers_commands()) return result(DeviceCopyStatus::NotAsked);
  if (!link.calibration_blob_stored()) return result(DeviceCopyStatus::Ok);
  return write_device_blob(link, {}, params);
}

}  // namespace gk::device
