// SPDX-License-Identifier: Apache-2.0
// The firmware entry points (glovekit/firmware.h): keys, .gkfw images, .dfu files and the update
// itself, over the update stage (sdk/src/update).
#include <glovekit/firmware.h>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include "capi/error.hpp"
#include "capi/struct_size.hpp"
#include "update/dfu_file.hpp"
#include "update/gkfw.hpp"
#include "update/libusb_dfu.hpp"
#include "update/updater.hpp"
#include "util/files.hpp"

namespace {

namespace up = gk::update;
using gk::capi::fail;
using gk::capi::failf;
using gk::capi::guard;
using gk::util::Errc;
using gk::util::raise;

// The largest legal size of each file read here: what a read is capped at (util/files.hpp).
// A key file is one text line of about 150 bytes; a payload fills at most the image area; an
// image is its header, that payload and the signature.
constexpr std::size_t kMaxKeyFileBytes = 4096;
constexpr std::size_t kMaxPayloadBytes = up::kImageAreaEnd - up::kImageAreaStart;
constexpr std::size_t kMaxImageFileBytes = up::kHeaderSize + kMaxPayloadBytes + up::kSignatureSize;

/// The whole regular file @p path through the one reader: a FIFO, device or directory is
/// refused without blocking, and nothing above @p max_bytes is read.
std::vector<std::uint8_t> read_file(const char *path, const char *what,
                                    std::size_t max_bytes = kMaxImageFileBytes) {
  gk::files::ReadResult r = gk::files::read_file(path, max_bytes, what);
  if (r.error) {
    switch (r.error->kind) {
      case gk::files::FileErrorKind::NotFound:
        raise(Errc::not_found, "{} '{}' does not exist", what, path);
      case gk::files::FileErrorKind::NotRegular:
        raise(Errc::invalid_argument, "{} {}", what, r.error->message);
      case gk::files::FileErrorKind::TooLarge:
        raise(Errc::corrupt_data, "{} {}", what, r.error->message);
      case gk::files::FileErrorKind::Io:
      case gk::files::FileErrorKind::Exists:  // never for a read
        break;
    }
    raise(Errc::io, "{} {}", what, r.error->message);
  }
  return std::vector<std::uint8_t>(r.contents->begin(), r.contents->end());
}

/// The image file through read_file(): one larger than any image is a refused image
/// (GK_FIRMWARE_FAILURE_MALFORMED in @p failure, the CLI's exit 3), as docs/formats.md ".gkfw"
/// and docs/firmware-update.md say, like a truncated image or bytes after the signature; not an
/// unreadable file.
std::vector<std::uint8_t> read_image(const char *path, std::int32_t &failure) {
  try {
    return read_file(path, "image");
  } catch (const gk::util::Error &e) {
    if (e.code() == Errc::corrupt_data) failure = GK_FIRMWARE_FAILURE_MALFORMED;
    throw;
  }
}

/// Writes through the one writer (util/files.hpp): a new temporary file with an unpredictable
/// name (O_EXCL, O_NOFOLLOW), mode 0600 when @p secret, fsync, rename: @p path is whole or
/// untouched, and a name planted next to it is never opened.
void write_file(const char *path, const void *data, std::size_t size, bool secret) {
  if (auto e = gk::files::write_file(
          path, std::string_view(static_cast<const char *>(data), size),
          secret ? gk::files::FileMode::Private : gk::files::FileMode::Shared)) {
    raise(Errc::io, "'{}' cannot be written: {}", path, e->message);
  }
}

/// The result of a key file that could not be created: an existing file is the caller's
/// mistake (INVALID_ARGUMENT), anything else the system's (IO).
gk_result key_write_failure(const gk::files::FileError &e, const char *path) {
  if (e.kind == gk::files::FileErrorKind::Exists) {
    return failf(GK_ERROR_INVALID_ARGUMENT,
                 "gk_firmware_keygen: '{}' exists: a key is never overwritten (remove it first)",
                 path);
  }
  return failf(GK_ERROR_IO, "gk_firmware_keygen: '{}' cannot be written: {}", path, e.message);
}

up::PublicKey load_public_key(const char *path) {
  if (path == nullptr) return up::vendor_public_key();
  const std::vector<std::uint8_t> bytes = read_file(path, "public key", kMaxKeyFileBytes);
  up::PublicKey key{};
  std::string why;
  if (!up::parse_public_key(std::string(bytes.begin(), bytes.end()), key, why)) {
    raise(Errc::corrupt_data, "public key '{}': {}", path, why);
  }
  return key;
}

void fill_info(gk_firmware_info &out, const up::ImageHeader &h) {
  out.format_version = h.format_version;
  out.hardware_id = h.hardware_id;
  out.firmware_version = h.firmware_version;
  out.load_address = h.load_address;
  out.payload_length = h.payload_length;
  std::memcpy(out.payload_sha256, h.payload_sha256.data(), 32);
  std::memcpy(out.key_id, h.key_id.data(), 8);
}

/// Parses and (with a key) verifies; fills @p info as far as the image was read. Returns the
/// parsed image, or raises GK_ERROR_CORRUPT_DATA with info->failure set.
up::Image load_image(gk_firmware_info &info, const char *image_path, const char *public_key_path,
                     bool check_signature) {
  const std::vector<std::uint8_t> bytes = read_image(image_path, info.failure);
  up::Image image;
  up::ImageError error{};
  const bool parsed = up::parse(bytes, image, error);
  if (parsed || error.failure == up::Failure::Hash) fill_info(info, image.header);
  if (parsed && check_signature) {
    const up::PublicKey key = load_public_key(public_key_path);
    if (up::verify(image, key, error)) {
      info.signature_checked = 1;
      return image;
    }
  } else if (parsed) {
    return image;
  }
  info.failure = static_cast<std::int32_t>(error.failure);
  raise(Errc::corrupt_data, "'{}': {}", image_path, error.message);
}

gk_result code_of(up::Failure f) {
  switch (f) {
    case up::Failure::None:
      return GK_OK;
    case up::Failure::Malformed:
    case up::Failure::Hash:
    case up::Failure::Signature:
      return GK_ERROR_CORRUPT_DATA;
    case up::Failure::WrongHardware:
    case up::Failure::Downgrade:
      return GK_ERROR_VERSION_MISMATCH;
    case up::Failure::Device:
      return GK_ERROR_PROTOCOL;
    case up::Failure::NoBootloader:
      return GK_ERROR_NOT_FOUND;
    case up::Failure::Transfer:
    case up::Failure::VerifyMismatch:
    case up::Failure::Io:
      return GK_ERROR_IO;
  }
  return GK_ERROR_UNKNOWN;
}

}  // namespace

extern "C" {

GK_API gk_result gk_firmware_keygen(const char *secret_key_path, const char *public_key_path) {
  return guard("gk_firmware_keygen", [&] {
    if (secret_key_path == nullptr || public_key_path == nullptr) {
      return fail(GK_ERROR_INVALID_ARGUMENT, "gk_firmware_keygen: a path is NULL");
    }
    if (std::strcmp(secret_key_path, public_key_path) == 0) {
      return fail(GK_ERROR_INVALID_ARGUMENT,
                  "gk_firmware_keygen: the secret and the public key need two paths");
    }
    up::PublicKey pub{};
    up::SecretKey secret{};
    up::keygen(pub, secret);
    const std::string s = up::format_secret_key(secret);
    const std::string p = up::format_public_key(pub);
    // A key is never overwritten, and the check is the write itself (Replace::Never: no
    // check-then-rename window in which another key could be lost). Both files or neither.
    if (auto e = gk::files::write_file(secret_key_path, s, gk::files::FileMode::Private,
                                       gk::files::Replace::Never)) {
      return key_write_failure(*e, secret_key_path);
    }
    if (auto e = gk::files::write_file(public_key_path, p, gk::files::FileMode::Shared,
                                       gk::files::Replace::Never)) {
      std::error_code ec;
      std::filesystem::remove(secret_key_path, ec);  // the secret we just made, not another's
      return key_write_failure(*e, public_key_path);
    }
    return GK_OK;
  });
}

GK_API gk_result gk_firmware_pack(const char *out_path, const char *bin_path,
                                  uint32_t firmware_version, uint32_t hardware_id,
                                  uint32_t load_address, const char *secret_key_path) {
  return guard("gk_firmware_pack", [&] {
    if (out_path == nullptr || bin_path == nullptr || secret_key_path == nullptr) {
      return fail(GK_ERROR_INVALID_ARGUMENT, "gk_firmware_pack: a path is NULL");
    }
    const std::vector<std::uint8_t> key_bytes =
        read_file(secret_key_path, "secret key", kMaxKeyFileBytes);
    up::SecretKey secret{};
    std::string why;
    if (!up::parse_secret_key(std::string(key_bytes.begin(), key_bytes.end()), secret, why)) {
      return failf(GK_ERROR_CORRUPT_DATA, "gk_firmware_pack: secret key '{}': {}", secret_key_path,
                   why);
    }
    const std::vector<std::uint8_t> payload =
        read_file(bin_path, "firmware binary", kMaxPayloadBytes);
    const std::vector<std::uint8_t> image =
        up::pack(payload, firmware_version, hardware_id, load_address, secret);
    write_file(out_path, image.data(), image.size(), false);
    return GK_OK;
  });
}

GK_API gk_result gk_firmware_verify(gk_firmware_info *info, const char *image_path,
                                    const char *public_key_path) {
  return guard("gk_firmware_verify", [&] {
    if (info == nullptr || image_path == nullptr) {
      return fail(GK_ERROR_INVALID_ARGUMENT, "gk_firmware_verify: info or image_path is NULL");
    }
    if (gk_result r = gk::capi::check_sized("gk_firmware_verify", "info", info); r != GK_OK) {
      return r;
    }
    gk_firmware_info out = GK_FIRMWARE_INFO_INIT;
    const bool check = public_key_path == nullptr || public_key_path[0] != '\0';
    try {
      load_image(out, image_path, public_key_path, check);
    } catch (...) {
      gk::capi::copy_out(info, out);
      throw;
    }
    gk::capi::copy_out(info, out);
    return GK_OK;
  });
}

GK_API gk_result gk_firmware_write_dfu(const char *dfu_path, const char *image_path,
                                       const char *public_key_path) {
  return guard("gk_firmware_write_dfu", [&] {
    if (dfu_path == nullptr || image_path == nullptr) {
      return fail(GK_ERROR_INVALID_ARGUMENT, "gk_firmware_write_dfu: a path is NULL");
    }
    if (public_key_path != nullptr && public_key_path[0] == '\0') {
      return fail(GK_ERROR_INVALID_ARGUMENT,
                  "gk_firmware_write_dfu: only verified images are converted (give a key)");
    }
    gk_firmware_info info = GK_FIRMWARE_INFO_INIT;
    const up::Image image = load_image(info, image_path, public_key_path, true);
    const std::vector<std::uint8_t> dfu =
        up::write_dfuse_file(image.payload, image.header.load_address);
    write_file(dfu_path, dfu.data(), dfu.size(), false);
    return GK_OK;
  });
}

GK_API gk_result gk_firmware_update(gk_firmware_report *report, const char *image_path,
                                    const gk_firmware_update_options *options) {
  return guard("gk_firmware_update", [&] {
    if (image_path == nullptr) {
      return fail(GK_ERROR_INVALID_ARGUMENT, "gk_firmware_update: image_path is NULL");
    }
    if (report != nullptr) {
      if (gk_result r = gk::capi::check_sized("gk_firmware_update", "report", report); r != GK_OK) {
        return r;
      }
    }
    gk_firmware_update_options o = GK_FIRMWARE_UPDATE_OPTIONS_INIT;
    if (options != nullptr) {
      if (gk_result r = gk::capi::check_sized("gk_firmware_update", "options", options);
          r != GK_OK) {
        return r;
      }
      o = gk::capi::read_in(options, o);
    }
    const std::string uri = o.device_uri != nullptr ? o.device_uri : "dfu://";
    up::UpdateRequest rq;
    rq.target = up::parse_target(uri);
    if (!rq.target.bootloader) {
      if (gk_result r = gk::capi::require_initialized("gk_firmware_update"); r != GK_OK) return r;
    }
    std::int32_t read_failure = GK_FIRMWARE_FAILURE_NONE;
    std::vector<std::uint8_t> bytes;
    try {
      bytes = read_image(image_path, read_failure);
    } catch (...) {
      if (report != nullptr && read_failure != GK_FIRMWARE_FAILURE_NONE) {
        gk_firmware_report r = GK_FIRMWARE_REPORT_INIT;
        r.failure = read_failure;  // refused before anything was opened: device_touched 0
        gk::capi::copy_out(report, r);
      }
      throw;
    }
    rq.image = bytes;
    rq.image_name = image_path;
    rq.key = load_public_key(o.public_key_path);
    rq.allow_downgrade = o.allow_downgrade != 0;
    if (o.has_expected_hardware_id != 0) rq.expected_hardware_id = o.expected_hardware_id;
    if (o.bootloader_wait_ms != 0) rq.bootloader_wait_ms = o.bootloader_wait_ms;
    if (o.progress != nullptr) {
      const gk_firmware_progress_callback cb = o.progress;
      void *payload = o.progress_payload;
      rq.dfuse.progress = [cb, payload](up::Phase p, std::uint64_t done, std::uint64_t total) {
        gk_firmware_phase phase = GK_FIRMWARE_PHASE_LEAVE;
        switch (p) {
          case up::Phase::Erase:
            phase = GK_FIRMWARE_PHASE_ERASE;
            break;
          case up::Phase::Download:
            phase = GK_FIRMWARE_PHASE_DOWNLOAD;
            break;
          case up::Phase::Verify:
            phase = GK_FIRMWARE_PHASE_VERIFY;
            break;
          case up::Phase::Leave:
            break;
        }
        cb(phase, done, total, payload);
      };
      rq.rebooting = [cb, payload](const up::GloveIdentity &) {
        cb(GK_FIRMWARE_PHASE_CHECK, 1, 1, payload);
        cb(GK_FIRMWARE_PHASE_REBOOT, 1, 1, payload);
      };
    }
    const up::Target target = rq.target;
    const up::UpdateOutcome outcome = up::run_update(rq, [target](std::uint32_t wait_ms) {
      return up::open_libusb_dfu(target.vendor_id, target.product_id, wait_ms);
    });
    if (report != nullptr) {
      gk_firmware_report r = GK_FIRMWARE_REPORT_INIT;
      r.failure = static_cast<std::int32_t>(outcome.failure);
      r.device_touched = outcome.device_touched ? 1 : 0;
      if (outcome.glove) {
        r.has_glove = 1;
        r.glove_hardware_id = outcome.glove->hardware_id;
        r.glove_firmware_version = gk::util::pack_saturated(outcome.glove->firmware);
      }
      up::Image image;
      up::ImageError ignored{};
      if (up::parse(bytes, image, ignored))
        r.image_firmware_version = image.header.firmware_version;
      gk::capi::copy_out(report, r);
    }
    if (outcome.failure != up::Failure::None) {
      return failf(code_of(outcome.failure), "gk_firmware_update: {}", outcome.message);
    }
    return GK_OK;
  });
}

GK_API const char *gk_firmware_failure_string(int32_t failure) {
  switch (failure) {
    case GK_FIRMWARE_FAILURE_NONE:
      return "GK_FIRMWARE_FAILURE_NONE";
    case GK_FIRMWARE_FAILURE_MALFORMED:
      return "GK_FIRMWARE_FAILURE_MALFORMED";
    case GK_FIRMWARE_FAILURE_HASH:
      return "GK_FIRMWARE_FAILURE_HASH";
    case GK_FIRMWARE_FAILURE_SIGNATURE:
      return "GK_FIRMWARE_FAILURE_SIGNATURE";
    case GK_FIRMWARE_FAILURE_WRONG_HARDWARE:
      return "GK_FIRMWARE_FAILURE_WRONG_HARDWARE";
    case GK_FIRMWARE_FAILURE_DOWNGRADE:
      return "GK_FIRMWARE_FAILURE_DOWNGRADE";
    case GK_FIRMWARE_FAILURE_DEVICE:
      return "GK_FIRMWARE_FAILURE_DEVICE";
    case GK_FIRMWARE_FAILURE_NO_BOOTLOADER:
      return "GK_FIRMWARE_FAILURE_NO_BOOTLOADER";
    case GK_FIRMWARE_FAILURE_TRANSFER:
      return "GK_FIRMWARE_FAILURE_TRANSFER";
    case GK_FIRMWARE_FAILURE_VERIFY:
      return "GK_FIRMWARE_FAILURE_VERIFY";
    case GK_FIRMWARE_FAILURE_IO:
      return "GK_FIRMWARE_FAILURE_IO";
    default:
      return "GK_FIRMWARE_FAILURE_UNRECOGNIZED";
  }
}

}  // extern "C"
