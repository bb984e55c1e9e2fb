// SPDX-License-Identifier: Apache-2.0
// The whole firmware update (docs/firmware-update.md): check the image (structure, hash,
// signature), check it against the glove (hardware id, no downgrade), reboot the glove into the
// STM32 system bootloader (CMD_REBOOT_BOOTLOADER), program it over DfuSe, read it back, leave.
// Every refusal of the image happens before the first USB transfer, so nothing is erased.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <span>
#include <string>

#include "update/dfuse.hpp"
#include "update/gkfw.hpp"
#include "update/usb_control.hpp"
#include "util/version.hpp"

namespace gk::update {

/// How long a glove gets to re-enumerate as a bootloader after CMD_REBOOT_BOOTLOADER's ACK.
inline constexpr std::uint32_t kBootloaderWaitMs = 10000;

/// Opens the bootloader's USB interface, waiting up to the given time for it; throws util::Error
/// (as open_libusb_dfu does) when none appears.
using UsbOpener = std::function<std::unique_ptr<UsbControl>(std::uint32_t wait_ms)>;

/// Where the update goes: a glove URI (serial://, hid://, sim://), or `dfu://[VID:PID]` for a
/// device already in its bootloader (recovery after a failed run).
struct Target {
  bool bootloader = false;  ///< dfu://
  std::uint16_t vendor_id = 0x0483, product_id = 0xDF11;
  std::string glove_uri;
};
/// Parses a --device value; throws util::Error (Errc::invalid_argument) for a bad dfu:// one.
Target parse_target(const std::string &uri);

/// What the glove said about itself (its hello), to check the image against.
struct GloveIdentity {
  std::uint32_t hardware_id = 0;
  /// DEVICE_INFO's version at its wire widths (8/8/16 bits): the downgrade rule compares it as a
  /// tuple; util::pack_saturated() gives the public packed form.
  util::Version firmware;
};

/// What became of CMD_REBOOT_BOOTLOADER.
struct RebootReply {
  enum class Kind {
    Acked,     ///< the glove ACKed: it resets into its bootloader
    Refused,   ///< a NACK: the glove runs on as before
    NoAnswer,  ///< no reply within the timeout, the link still up
    LinkLost,  ///< not sent, or the link failed while waiting
    Other,     ///< a reply that is neither ACK nor NACK
  };
  Kind kind = Kind::NoAnswer;
  std::string detail;  ///< the NACK's reason, the link's error, the reply's type
};

/// The glove half of an update: its hello and the reboot command. The library's implementation
/// opens the glove through the device engine (open_engine_glove); tests stand in gloves that ACK.
class GloveSession {
 public:
  virtual ~GloveSession() = default;
  GloveSession() = default;
  GloveSession(const GloveSession &) = delete;
  GloveSession &operator=(const GloveSession &) = delete;
  virtual GloveIdentity identity() const = 0;
  /// False for a recording (replay://): it has nobody to reboot.
  virtual bool answers_commands() const = 0;
  /// Sends CMD_REBOOT_BOOTLOADER with its magic and waits for the reply.
  virtual RebootReply reboot_to_bootloader() = 0;
};

/// Opens the glove at a URI; throws util::Error when it cannot.
using GloveOpener = std::function<std::unique_ptr<GloveSession>(const std::string &uri)>;
/// The engine's glove (device::Device::open): one glove only; 2 s for the reboot's reply.
std::unique_ptr<GloveSession> open_engine_glove(const std::string &uri);

/// Parses and verifies @p bytes with @p key. False with @p error for any refusal.
bool check_image(std::span<const std::uint8_t> bytes, const PublicKey &key, Image &image,
                 ImageError &error);

/// The image against the glove: same hardware id; not older unless @p allow_downgrade. With no
/// glove identity (dfu://), @p expected_hardware_id is required and the version is not known.
bool check_against(const Image &image, const std::optional<GloveIdentity> &glove,
                   std::optional<std::uint32_t> expected_hardware_id, bool allow_downgrade,
                   ImageError &error);

struct UpdateRequest {
  std::span<const std::uint8_t> image;
  PublicKey key{};
  Target target;
  bool allow_downgrade = false;
  std::optional<std::uint32_t> expected_hardware_id;  ///< required for dfu://
  std::uint32_t bootloader_wait_ms = kBootloaderWaitMs;
  DfuseOptions dfuse;
  /// Called once the glove has ACKed the reboot command (before waiting for the bootloader).
  std::function<void(const GloveIdentity &)> rebooting;
  /// The image as the user named it, for the recovery command in messages ("IMAGE.gkfw" if empty).
  std::string image_name;
  /// Opens the glove of a glove URI; empty: open_engine_glove.
  GloveOpener open_glove;
};

struct UpdateOutcome {
  Failure failure = Failure::None;
  /// What failed, what state the glove is left in, and what the user does next
  /// (docs/firmware-update.md "If an update is interrupted").
  std::string message;
  std::optional<GloveIdentity> glove;  ///< what the glove said, when it was asked
  bool device_touched = false;         ///< a DfuSe transfer was sent (flash may be erased)
};

/// Runs the update. Never throws for failures of the image, the glove or the transfer: they are
/// in the outcome. @p open_usb is open_libusb_dfu in the library, the simulated device in tests.
UpdateOutcome run_update(const UpdateRequest &request, const UsbOpener &open_usb);

}  // namespace gk::update
