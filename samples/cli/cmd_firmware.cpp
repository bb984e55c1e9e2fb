// SPDX-License-Identifier: Apache-2.0
// glovekit firmware: keys, signed .gkfw images, .dfu files and the firmware update of a glove
// (docs/firmware-update.md), all through the public C API (glovekit/firmware.h).
#include <fmt/format.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>

#include "cli/cli.hpp"

namespace gk::cli {
namespace {

/// Exit codes of `glovekit firmware` beyond the common ones (docs/firmware-update.md).
enum FirmwareExit : int {
  kExitImageRefused = 3,    ///< malformed, truncated, altered or badly signed image
  kExitWrongTarget = 4,     ///< the image is for another board, or a refused downgrade
  kExitGlove = 5,           ///< the glove cannot be reached or refused to reboot
  kExitNoBootloader = 6,    ///< no DfuSe bootloader appeared on USB
  kExitTransfer = 7,        ///< a DfuSe transfer failed: the device waits in its bootloader
  kExitVerifyMismatch = 8,  ///< the flash read back differs from the image
};

int exit_of(int32_t failure) {
  switch (failure) {
    case GK_FIRMWARE_FAILURE_MALFORMED:
    case GK_FIRMWARE_FAILURE_HASH:
    case GK_FIRMWARE_FAILURE_SIGNATURE:
      return kExitImageRefused;
    case GK_FIRMWARE_FAILURE_WRONG_HARDWARE:
    case GK_FIRMWARE_FAILURE_DOWNGRADE:
      return kExitWrongTarget;
    case GK_FIRMWARE_FAILURE_DEVICE:
      return kExitGlove;
    case GK_FIRMWARE_FAILURE_NO_BOOTLOADER:
      return kExitNoBootloader;
    case GK_FIRMWARE_FAILURE_TRANSFER:
      return kExitTransfer;
    case GK_FIRMWARE_FAILURE_VERIFY:
      return kExitVerifyMismatch;
    default:
      return kExitFailure;
  }
}

/// Ends the command with the message and the exit code of @p failure (or of @p r).
void refuse(gk_result r, int32_t failure) {
  fmt::print(stderr, "glovekit: {}\n", gk_last_error_message());
  g_exit_code = failure != GK_FIRMWARE_FAILURE_NONE ? exit_of(failure)
                : r == GK_ERROR_INVALID_ARGUMENT    ? kExitUsage
                                                    : kExitFailure;
}

std::string version_text(uint32_t v) {
  return fmt::format("{}.{}.{}", GK_VERSION_MAJOR_OF(v), GK_VERSION_MINOR_OF(v),
                     GK_VERSION_PATCH_OF(v));
}

bool parse_version(const std::string &text, uint32_t &out) {
  unsigned long parts[3];
  const char *p = text.c_str();
  for (int i = 0; i < 3; ++i) {
    if (*p < '0' || *p > '9') return false;
    char *end = nullptr;
    errno = 0;
    parts[i] = std::strtoul(p, &end, 10);
    if (errno != 0 || end - p > 4) return false;
    p = end;
    if (i < 2 && *p++ != '.') return false;
  }
  // An image may claim at most 255.255.4095: a glove reports major and minor in 8 bits
  // (DEVICE_INFO), the image's packed field has 12 bits of patch (docs/firmware-update.md).
  if (*p != '\0' || parts[0] > 255 || parts[1] > 255 || parts[2] > 0xFFF) return false;
  out = GK_MAKE_VERSION(parts[0], parts[1], parts[2]);
  return true;
}

bool parse_u32(const std::string &text, uint32_t &out) {
  if (text.empty() || text[0] == '-' || text[0] == '+') return false;
  char *end = nullptr;
  errno = 0;
  const unsigned long long v = std::strtoull(text.c_str(), &end, 0);
  if (errno != 0 || *end != '\0' || v > 0xFFFFFFFFull) return false;
  out = static_cast<uint32_t>(v);
  return true;
}

std::string hex(const uint8_t *bytes, std::size_t n) {
  std::string s;
  for (std::size_t i = 0; i < n; ++i) s += fmt::format("{:02x}", bytes[i]);
  return s;
}

const char *key_or_null(const std::string &path) { return path.empty() ? nullptr : path.c_str(); }

// --- keygen ----------------------------------------------------------------------------------

struct KeygenOptions {
  std::string out;
};

void run_keygen(const KeygenOptions &o) {
  const std::string pub = o.out + ".pub";
  std::error_code ec;
  for (const std::string &p : {o.out, pub}) {
    if (std::filesystem::exists(p, ec)) {
      fmt::print(stderr, "glovekit: '{}' exists: a key is never overwritten (remove it first)\n",
                 p);
      g_exit_code = kExitFailure;
      return;
    }
  }
  if (gk_result r = gk_firmware_keygen(o.out.c_str(), pub.c_str()); r != GK_OK) {
    return refuse(r, GK_FIRMWARE_FAILURE_NONE);
  }
  fmt::print("secret key: {} (keep it offline; it signs firmware)\npublic key: {}\n", o.out, pub);
}

// --- pack ------------------------------------------------------------------------------------

struct PackOptions {
  std::string bin, version, hardware, key, out, address = "0x08000000";
};

void run_pack(const PackOptions &o) {
  uint32_t version = 0, hardware = 0, address = 0;
  if (!parse_version(o.version, version)) {
    throw CLI::ValidationError("--version",
                               "'" + o.version + "' is not X.Y.Z with X, Y <= 255 and Z <= 4095");
  }
  if (!parse_u32(o.hardware, hardware)) {
    throw CLI::ValidationError("--hardware", "'" + o.hardware + "' is not a 32-bit number");
  }
  if (!parse_u32(o.address, address)) {
    throw CLI::ValidationError("--address", "'" + o.address + "' is not a 32-bit number");
  }
  if (gk_result r =
          gk_firmware_pack(o.out.c_str(), o.bin.c_str(), version, hardware, address, o.key.c_str());
      r != GK_OK) {
    return refuse(r, GK_FIRMWARE_FAILURE_NONE);
  }
  fmt::print("{}: firmware {} for hardware 0x{:08X} at 0x{:08X}, signed\n", o.out,
             version_text(version), hardware, address);
}

// --- verify / info ---------------------------------------------------------------------------

struct VerifyOptions {
  std::string image, pubkey;
  bool json = false;
};

void print_info(const gk_firmware_info &i, const std::string &signature, bool json) {
  if (json) {
    fmt::print("{}\n", nlohmann::json{{"format_version", i.format_version},
                                      {"hardware_id", fmt::format("0x{:08X}", i.hardware_id)},
                                      {"firmware_version", version_text(i.firmware_version)},
                                      {"load_address", fmt::format("0x{:08X}", i.load_address)},
                                      {"payload_length", i.payload_length},
                                      {"payload_sha256", hex(i.payload_sha256, 32)},
                                      {"key_id", hex(i.key_id, 8)},
                                      {"signature", signature}}
                           .dump(2));
    return;
  }
  fmt::print(
      "format version   {}\nhardware id      0x{:08X}\nfirmware version {}\nload address     "
      "0x{:08X}\npayload          {} bytes\npayload sha256   {}\nsigned by key    {}\nsignature"
      "        {}\n",
      i.format_version, i.hardware_id, version_text(i.firmware_version), i.load_address,
      i.payload_length, hex(i.payload_sha256, 32), hex(i.key_id, 8), signature);
}

void run_verify(const VerifyOptions &o) {
  gk_firmware_info info = GK_FIRMWARE_INFO_INIT;
  const gk_result r = gk_firmware_verify(&info, o.image.c_str(), key_or_null(o.pubkey));
  if (r != GK_OK) return refuse(r, info.failure);
  fmt::print("{}: good: firmware {} for hardware 0x{:08X}, signed by {}\n", o.image,
             version_text(info.firmware_version), info.hardware_id,
             o.pubkey.empty() ? "the vendor key" : o.pubkey);
}

void run_info(const VerifyOptions &o) {
  gk_firmware_info info = GK_FIRMWARE_INFO_INIT;
  gk_result r = gk_firmware_verify(&info, o.image.c_str(), "");  // the header only
  if (r != GK_OK) return refuse(r, info.failure);
  gk_firmware_info checked = GK_FIRMWARE_INFO_INIT;
  r = gk_firmware_verify(&checked, o.image.c_str(), key_or_null(o.pubkey));
  const std::string key = o.pubkey.empty() ? "the vendor key" : o.pubkey;
  const std::string signature =
      r == GK_OK ? fmt::format("good ({})", key)
                 : fmt::format("NOT good with {}: {}", key, gk_last_error_message());
  print_info(info, signature, o.json);
}

// --- dfu -------------------------------------------------------------------------------------

struct DfuOptions {
  std::string image, out, pubkey;
};

void run_dfu(const DfuOptions &o) {
  if (gk_result r = gk_firmware_write_dfu(o.out.c_str(), o.image.c_str(), key_or_null(o.pubkey));
      r != GK_OK) {
    gk_firmware_info info = GK_FIRMWARE_INFO_INIT;
    const std::string message = gk_last_error_message();
    gk_firmware_verify(&info, o.image.c_str(), key_or_null(o.pubkey));
    fmt::print(stderr, "glovekit: {}\n", message);
    g_exit_code = info.failure != GK_FIRMWARE_FAILURE_NONE ? exit_of(info.failure) : kExitFailure;
    return;
  }
  fmt::print("{}: DfuSe file for dfu-util -a 0 -D {}\n", o.out, o.out);
}

// --- update ----------------------------------------------------------------------------------

struct UpdateOptions {
  std::string image, device = "dfu://", pubkey, hardware;
  bool allow_downgrade = false;
  double wait_s = 10.0;
};

/// The progress bar on stderr: redrawn in place on a terminal, one line per phase otherwise.
struct Progress {
  bool tty = ::isatty(2) != 0;
  int phase = -1;
  int shown = -1;  // percent last drawn

  static const char *name(gk_firmware_phase p) {
    switch (p) {
      case GK_FIRMWARE_PHASE_CHECK:
        return "checked";
      case GK_FIRMWARE_PHASE_REBOOT:
        return "rebooting into the bootloader";
      case GK_FIRMWARE_PHASE_ERASE:
        return "erase";
      case GK_FIRMWARE_PHASE_DOWNLOAD:
        return "write";
      case GK_FIRMWARE_PHASE_VERIFY:
        return "verify";
      default:
        return "done";
    }
  }

  static void on_progress(gk_firmware_phase p, uint64_t done, uint64_t total, void *payload) {
    if (quiet()) return;  // -q: errors only
    auto &self = *static_cast<Progress *>(payload);
    const int percent = total == 0 ? 100 : static_cast<int>(done * 100 / total);
    const bool new_phase = static_cast<int>(p) != self.phase;
    if (new_phase && self.phase >= 0 && self.tty) fmt::print(stderr, "\n");
    if (!new_phase && percent == self.shown) return;
    self.phase = static_cast<int>(p);
    self.shown = percent;
    if (self.tty) {
      const int width = 30, filled = percent * width / 100;
      fmt::print(stderr, "\r{:<8} [{}{}] {:3d}%  {}/{} bytes", name(p), std::string(filled, '#'),
                 std::string(width - filled, '.'), percent, done, total);
    } else if (new_phase || percent == 100) {
      fmt::print(stderr, "{} {:3d}%\n", name(p), percent);
    }
    if (p == GK_FIRMWARE_PHASE_LEAVE && self.tty) fmt::print(stderr, "\n");
  }
};

void run_update(const UpdateOptions &o) {
  Library library(log_level());
  gk_firmware_update_options opts = GK_FIRMWARE_UPDATE_OPTIONS_INIT;
  opts.device_uri = o.device.c_str();
  opts.public_key_path = key_or_null(o.pubkey);
  opts.allow_downgrade = o.allow_downgrade ? 1 : 0;
  if (!o.hardware.empty()) {
    if (!parse_u32(o.hardware, opts.expected_hardware_id)) {
      throw CLI::ValidationError("--hardware", "'" + o.hardware + "' is not a 32-bit number");
    }
    opts.has_expected_hardware_id = 1;
  }
  if (!(o.wait_s > 0 && o.wait_s <= 600)) {
    throw CLI::ValidationError("--wait", "must be in (0, 600] seconds");
  }
  opts.bootloader_wait_ms = static_cast<uint32_t>(o.wait_s * 1000.0);
  Progress progress;
  opts.progress = &Progress::on_progress;
  opts.progress_payload = &progress;
  gk_firmware_report report = GK_FIRMWARE_REPORT_INIT;
  const gk_result r = gk_firmware_update(&report, o.image.c_str(), &opts);
  if (progress.tty && progress.phase >= 0 && progress.phase != GK_FIRMWARE_PHASE_LEAVE) {
    fmt::print(stderr, "\n");
  }
  if (r != GK_OK) {
    // The message says what failed, the state the glove is left in and what to do next (the
    // library words it for each way out of the update: docs/firmware-update.md).
    return refuse(r, report.failure);
  }
  fmt::print("updated to firmware {}{}\n", version_text(report.image_firmware_version),
             report.has_glove
                 ? fmt::format(" (was {})", version_text(report.glove_firmware_version))
                 : "");
}

}  // namespace

void register_firmware(CLI::App &app) {
  auto *fw = app.add_subcommand("firmware", "Firmware images and the update of a glove")
                 ->require_subcommand(1);

  auto k = std::make_shared<KeygenOptions>();
  auto *keygen = fw->add_subcommand("keygen", "Make an Ed25519 signing key pair: KEY, KEY.pub");
  keygen->add_option("--out", k->out, "Secret key file (the public key goes to KEY.pub)")
      ->required();
  keygen->callback([k] { run_keygen(*k); });

  auto p = std::make_shared<PackOptions>();
  auto *pack = fw->add_subcommand("pack", "Pack and sign a raw firmware binary into a .gkfw");
  pack->add_option("BIN", p->bin, "Raw flash image (glovekit-fw.bin)")->required();
  pack->add_option("--version", p->version, "Firmware version X.Y.Z")->required();
  pack->add_option("--hardware", p->hardware, "Hardware id of the board (e.g. 0x47460405)")
      ->required();
  pack->add_option("--key", p->key, "Secret signing key (firmware keygen)")->required();
  pack->add_option("--out", p->out, "Image to write (.gkfw)")->required();
  pack->add_option("--address", p->address, "Load address (default 0x08000000)");
  pack->callback([p] { run_pack(*p); });

  auto v = std::make_shared<VerifyOptions>();
  auto *verify = fw->add_subcommand(
      "verify", "Exit 0 only for an intact image signed by the key (default: the vendor key)");
  verify->add_option("IMAGE", v->image, ".gkfw image")->required();
  verify->add_option("--pubkey", v->pubkey, "Public key file (default: the vendor key)");
  verify->callback([v] { run_verify(*v); });

  auto i = std::make_shared<VerifyOptions>();
  auto *info = fw->add_subcommand("info",
                                  "Print an image's header and whether its signature is "
                                  "good");
  info->add_option("IMAGE", i->image, ".gkfw image")->required();
  info->add_option("--pubkey", i->pubkey, "Public key file (default: the vendor key)");
  info->add_flag("--json", i->json, "Print JSON");
  info->callback([i] { run_info(*i); });

  auto d = std::make_shared<DfuOptions>();
  auto *dfu = fw->add_subcommand("dfu", "Write the DfuSe file (.dfu) of a verified image");
  dfu->add_option("IMAGE", d->image, ".gkfw image")->required();
  dfu->add_option("--out", d->out, "DfuSe file to write")->required();
  dfu->add_option("--pubkey", d->pubkey, "Public key file (default: the vendor key)");
  dfu->callback([d] { run_dfu(*d); });

  auto u = std::make_shared<UpdateOptions>();
  auto *update = fw->add_subcommand("update", "Update a glove's firmware over USB DfuSe");
  update->add_option("IMAGE", u->image, ".gkfw image")->required();
  update->add_option("--device", u->device,
                     "A glove URI (serial://, hid://: rebooted into its bootloader) or dfu:// "
                     "(a device already in its bootloader; default)");
  update->add_option("--pubkey", u->pubkey, "Public key file (default: the vendor key)");
  update->add_option("--hardware", u->hardware,
                     "Expected hardware id (required with dfu://: a bootloader cannot say)");
  update->add_flag("--allow-downgrade", u->allow_downgrade, "Accept an older firmware");
  update->add_option("--wait", u->wait_s,
                     "Seconds to wait for the bootloader after the reboot (default 10)");
  update->callback([u] { run_update(*u); });
}

}  // namespace gk::cli
