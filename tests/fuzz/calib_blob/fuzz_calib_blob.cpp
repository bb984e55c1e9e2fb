// SPDX-License-Identifier: Apache-2.0
// Differential fuzz entry of the calibration blob (docs/formats.md "Calibration blob (device
// copy)"): the SDK's decoder (sdk/src/store/calibration_blob.cpp, decode_blob) against the C
// reader the firmware compiles (sdk/src/protocol/gk_calib_blob.c, used by
// firmware/app/compact.cpp). Each input is tried as given and, so that mutations reach the body
// past the CRC, with its length field and CRC-32C set to match its bytes.
//
// The C reader checks by design a subset (gk_calib_blob.h): not the times, version texts, reason
// texts, quality figures and pose quaternions, which the device does not use. So the two must
// agree as follows, else the entry aborts:
//  1. decode_blob() returns (no exception);
//  2. header refusals are the same problem: Truncated, BadMagic, a major version (NewerVersion,
//     or Malformed for 0), BadLength, BadCrc on both sides or on neither;
//  3. the C reader refuses a body => the SDK refuses it (Malformed or Invalid); the SDK refuses
//     a body the C reader accepts => only for a field the C reader does not check (the list
//     above), never for the identity, the unit mask, ranges, corrections, biases, field norms;
//  4. both accept => the same identity, unit mask, pose flag and length, and every unit record
//     the same, bit for bit (ranges, ASA, corrections, biases, field norm, quality, accepted);
//     gk_calib_blob_check_device() and decode_blob() with an expected identity agree;
//  5. round trip: encode_blob() of the decoded record succeeds and decodes to the same record
//     (pose quaternions, which the encoder renormalises, within the norm tolerance the
//     decoder allows plus 2^-22).
#include <bit>
#include <cmath>
#include <cstdio>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "fuzz/fuzz_entries.hpp"
#include "protocol/gk_calib_blob.h"
#include "protocol/gk_protocol.h"
#include "store/calibration_blob.hpp"

namespace gk::fuzz {
namespace {

using store::BlobErrorCode;

// A broken invariant, with what each reader said (printed before libFuzzer saves the input).
int broken(int invariant, gk_calib_blob_status c, const gk_calib_blob_problem &problem,
           const std::optional<store::CalibrationRecord> &record, const store::BlobError &error) {
  std::fprintf(
      stderr,
      "calib_blob invariant %d: C reader: %s (status %d, offset %u, unit %d, %s); SDK: %s\n",
      invariant, gk_calib_blob_status_text(c), static_cast<int>(c), problem.offset, problem.unit,
      gk_calib_blob_sensor_name(problem.sensor), record ? "accepted" : error.message.c_str());
  return invariant;
}

bool same_f32(double sdk, float c) {
  return std::bit_cast<std::uint32_t>(static_cast<float>(sdk)) == std::bit_cast<std::uint32_t>(c);
}

bool same_correction(const calibration::SensorCorrection &s, const gk_calib_blob_correction &c) {
  for (int r = 0; r < 3; ++r) {
    for (int k = 0; k < 3; ++k) {
      if (!same_f32(s.correction(r, k), c.correction[3 * r + k])) return false;
    }
    if (!same_f32(s.bias(r), c.bias[r])) return false;
  }
  return true;
}

// A field of the record the C reader leaves unchecked (gk_calib_blob.h "Not checked").
bool unchecked_on_device(std::string_view message) {
  constexpr std::string_view kPrefix = "calibration blob: ";
  if (message.rfind(kPrefix, 0) == 0) message.remove_prefix(kPrefix.size());
  for (std::string_view p :
       {"created_utc", "library_version", "device.firmware_version", "pose.", "pose_present"}) {
    if (message.rfind(p, 0) == 0) return true;
  }
  // units.<name>.quality.<figure or reason>: ...
  const std::size_t colon = message.find(": ");
  return message.rfind("units.", 0) == 0 && colon != std::string_view::npos &&
         message.substr(0, colon).find(".quality.") != std::string_view::npos;
}

bool is_header_status(gk_calib_blob_status s) {
  return s == GK_CALIB_BLOB_TRUNCATED || s == GK_CALIB_BLOB_BAD_MAGIC ||
         s == GK_CALIB_BLOB_BAD_VERSION || s == GK_CALIB_BLOB_BAD_LENGTH ||
         s == GK_CALIB_BLOB_BAD_CRC;
}

bool same_header_problem(gk_calib_blob_status c, BlobErrorCode sdk, std::uint8_t major) {
  switch (c) {
    case GK_CALIB_BLOB_TRUNCATED:
      return sdk == BlobErrorCode::Truncated;
    case GK_CALIB_BLOB_BAD_MAGIC:
      return sdk == BlobErrorCode::BadMagic;
    case GK_CALIB_BLOB_BAD_VERSION:
      return major == 0 ? sdk == BlobErrorCode::Malformed : sdk == BlobErrorCode::NewerVersion;
    case GK_CALIB_BLOB_BAD_LENGTH:
      return sdk == BlobErrorCode::BadLength;
    case GK_CALIB_BLOB_BAD_CRC:
      return sdk == BlobErrorCode::BadCrc;
    default:
      return false;
  }
}

bool same_units(const std::vector<std::uint8_t> &blob, const gk_calib_blob_info &info,
                const store::CalibrationRecord &r) {
  if (info.side != static_cast<std::uint8_t>(r.side) || r.serial != info.serial ||
      info.hardware_id != r.hardware_id || info.length != blob.size() ||
      info.pose_present != (r.pose ? 1 : 0)) {
    return false;
  }
  for (unsigned i = 0; i < GK_CALIB_BLOB_MAX_UNITS; ++i) {
    const auto &want = r.units[i];
    gk_calib_blob_unit u;
    if (gk_calib_blob_read_unit(blob.data(), &info, i, &u) != (want ? 1 : 0)) return false;
    if (((info.unit_mask >> i) & 1u) != (want ? 1u : 0u)) return false;
    if (!want) continue;
    const calibration::UnitCalibration &c = want->calibration;
    const store::UnitQuality &q = want->quality;
    if (u.gyro_range != static_cast<std::uint8_t>(c.ranges.gyro) ||
        u.accel_range != static_cast<std::uint8_t>(c.ranges.accel) ||
        u.mag_asa[0] != c.ranges.mag_asa[0] || u.mag_asa[1] != c.ranges.mag_asa[1] ||
        u.mag_asa[2] != c.ranges.mag_asa[2] || u.accepted != (q.accepted ? 1 : 0)) {
      return false;
    }
    if (!same_correction(c.accel, u.accel) || !same_correction(c.gyro, u.gyro) ||
        !same_correction(c.mag, u.mag) || !same_f32(c.mag_field_norm_uT, u.mag_field_norm_uT)) {
      return false;
    }
    const double quality[5] = {q.accel_residual_rms_fraction, q.mag_residual_rms_fraction,
                               q.accel_coverage_fraction, q.mag_coverage_fraction,
                               q.gyro_bias_norm_rad_s};
    for (int k = 0; k < 5; ++k) {
      if (!same_f32(quality[k], u.quality[k])) return false;
    }
  }
  return true;
}

bool near_quaternion(const Eigen::Quaterniond &a, const Eigen::Quaterniond &b) {
  // The decoder accepts a norm within kQuaternionNormTolerance of 1; the encoder renormalises
  // it, then rounds to float32.
  return (a.coeffs() - b.coeffs()).cwiseAbs().maxCoeff() <=
         store::PlausibilityLimits::kQuaternionNormTolerance + 0x1p-22;
}

int round_trip_broken(const char *what, const std::string &message) {
  std::fprintf(stderr, "calib_blob invariant 5: %s %s\n", what, message.c_str());
  return 5;
}

int round_trip(const store::CalibrationRecord &r, std::size_t size) {
  store::BlobError error;
  const auto encoded =
      store::encode_blob(r, error, std::max(size, store::kDefaultBlobCapacityBytes));
  if (!encoded) return round_trip_broken("encode_blob refused the record", error.message);
  const auto again = store::decode_blob(*encoded, error);
  if (!again) return round_trip_broken("the encoded record does not decode", error.message);
  store::CalibrationRecord copy = *again;
  if (r.pose.has_value() != copy.pose.has_value()) return round_trip_broken("pose lost", "");
  if (r.pose) {
    const auto &a = r.pose->calibration;
    auto &b = copy.pose->calibration;
    if (!near_quaternion(a.q_world_from_body, b.q_world_from_body)) {
      return round_trip_broken("q_world_from_body differs", "");
    }
    b.q_world_from_body = a.q_world_from_body;
    for (std::size_t i = 0; i < a.q_segment_from_imu.size(); ++i) {
      if (!near_quaternion(a.q_segment_from_imu[i], b.q_segment_from_imu[i])) {
        return round_trip_broken("q_segment_from_imu differs", "");
      }
      b.q_segment_from_imu[i] = a.q_segment_from_imu[i];
    }
  }
  return store::bit_identical(r, copy) ? 0 : round_trip_broken("the records differ", "");
}

int differential(const std::vector<std::uint8_t> &blob) {
  store::BlobError error;
  std::optional<store::CalibrationRecord> record;
  try {
    record = store::decode_blob(blob, error);
  } catch (...) {
    return 1;
  }
  gk_calib_blob_info info;
  gk_calib_blob_problem problem;
  const gk_calib_blob_status c = gk_calib_blob_check(blob.data(), blob.size(), &info, &problem);
  const std::uint8_t major = blob.size() > 4 ? blob[4] : 0;
  if (!record && error.message.empty()) return broken(1, c, problem, record, error);
  // The SDK's header refusals. Major version 0 is its Malformed, told by the bytes: the message
  // quotes text from the blob, so it cannot tell (the fuzzer put "was never written" in one).
  const bool magic_ok = blob.size() >= GK_CALIB_BLOB_HEADER_BYTES && blob[0] == 'G' &&
                        blob[1] == 'K' && blob[2] == 'C' && blob[3] == 'L';
  const bool sdk_header =
      !record && (error.code == BlobErrorCode::Truncated || error.code == BlobErrorCode::BadMagic ||
                  error.code == BlobErrorCode::NewerVersion ||
                  error.code == BlobErrorCode::BadLength || error.code == BlobErrorCode::BadCrc ||
                  (error.code == BlobErrorCode::Malformed && magic_ok && major == 0));
  if (is_header_status(c) || sdk_header) {
    if (record || !same_header_problem(c, error.code, major))
      return broken(2, c, problem, record, error);
    return 0;
  }
  if (c != GK_CALIB_BLOB_OK) {
    if (record) return broken(3, c, problem, record, error);
    if (error.code != BlobErrorCode::Malformed && error.code != BlobErrorCode::Invalid)
      return broken(3, c, problem, record, error);
    return 0;
  }
  if (!record) {
    if (error.code != BlobErrorCode::Malformed && error.code != BlobErrorCode::Invalid)
      return broken(3, c, problem, record, error);
    return unchecked_on_device(error.message) ? 0 : broken(3, c, problem, record, error);
  }
  if (!same_units(blob, info, *record)) return broken(4, c, problem, record, error);
  const auto side = static_cast<std::uint8_t>(record->side);
  if (gk_calib_blob_check_device(&info, record->serial.c_str(), side) != GK_CALIB_BLOB_OK)
    return broken(4, c, problem, record, error);
  if (!store::decode_blob(blob, error, store::DeviceIdentity{record->serial, record->side}))
    return broken(4, c, problem, record, error);
  const std::string other = record->serial + "x";
  if (gk_calib_blob_check_device(&info, other.c_str(), side) == GK_CALIB_BLOB_OK)
    return broken(4, c, problem, record, error);
  const auto refused = store::decode_blob(blob, error, store::DeviceIdentity{other, record->side});
  if (refused || error.code != BlobErrorCode::OtherDevice)
    return broken(4, c, problem, record, error);
  return round_trip(*record, blob.size());
}

}  // namespace

int calib_blob(const std::uint8_t *data, std::size_t size) {
  std::vector<std::uint8_t> blob(data, data + size);
  if (const int broken = differential(blob)) return broken;
  if (size < GK_CALIB_BLOB_HEADER_BYTES) return 0;
  // The same bytes with a length field and CRC that match them.
  const auto n = static_cast<std::uint32_t>(size);
  for (int i = 0; i < 4; ++i) blob[8 + i] = static_cast<std::uint8_t>(n >> (8 * i));
  std::uint32_t crc = gk_proto_crc32c(0, blob.data(), 12);
  crc = gk_proto_crc32c(crc, blob.data() + GK_CALIB_BLOB_HEADER_BYTES,
                        size - GK_CALIB_BLOB_HEADER_BYTES);
  for (int i = 0; i < 4; ++i) blob[12 + i] = static_cast<std::uint8_t>(crc >> (8 * i));
  if (const int broken = differential(blob)) return 10 + broken;
  return 0;
}

}  // namespace gk::fuzz

GK_FUZZ_DEFINE_MAIN(gk::fuzz::calib_blob)
