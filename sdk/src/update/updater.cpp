// SPDX-License-Identifier: Apache-2.0
// The firmware update flow (updater.hpp).
#include "update/updater.hpp"

#include <fmt/format.h>

#include "device/device.hpp"
#include "protocol/gk_protocol.h"
#include "util/error.hpp"

namespace gk::update {

namespace {

constexpr std::int64_t kRebootReplyTimeoutNs = 2'000'000'000;

const char *nack_reason(std::uint8_t reason) {
  switch (reason) {
    case GK_PROTO_NACK_UNKNOWN_COMMAND:
      return "it does not know the command";
    case GK_PROTO_NACK_BAD_ARGUMENT:
      return "bad magic";
    case GK_PROTO_NACK_WRONG_STATE:
      return "not in this state";
    case GK_PROTO_NACK_UNSUPPORTED:
      return "this glove (or simulator) has no bootloader to reboot into";
    case GK_PROTO_NACK_BUSY:
      return "busy";
    default:
      return "refused";
  }
}

std::uint16_t parse_hex16(const std::string &s, const std::string &uri) {
  std::size_t used = 0;
  unsigned long v = 0;
  try {
    v = std::stoul(s, &used, 16);
  } catch (const std::exception &) {
    used = 0;
  }
  if (s.empty() || used != s.size() || v > 0xFFFF) {
    util::raise(util::Errc::invalid_argument, "'{}': '{}' is not a 4-digit hexadecimal USB ID", uri,
                s);
  }
  return static_cast<std::uint16_t>(v);
}

/// The one glove of @p device (an update goes to one wrist controller at a time).
device::Link &only_link(device::Device &device, const std::string &uri) {
  device::Link *left = device.link(GK_SIDE_LEFT);
  device::Link *right = device.link(GK_SIDE_RIGHT);
  if (left != nullptr && right != nullptr) {
    util::raise(util::Errc::invalid_argument,
                "'{}' opens two gloves: update one glove at a time (e.g. sim://?side=right)", uri);
  }
  if (left == nullptr && right == nullptr) {
    util::raise(util::Errc::not_found, "'{}' has no glove", uri);
  }
  return left != nullptr ? *left : *right;
}

}  // namespace

Target parse_target(const std::string &uri) {
  Target t;
  const std::string scheme = "dfu://";
  if (uri.rfind(scheme, 0) != 0) {
    t.glove_uri = uri;
    return t;
  }
  t.bootloader = true;
  const std::string rest = uri.substr(scheme.size());
  if (rest.empty()) return t;
  const std::size_t colon = rest.find(':');
  if (colon == std::string::npos) {
    util::raise(util::Errc::invalid_argument, "'{}': expected dfu:// or dfu://VID:PID", uri);
  }
  t.vendor_id = parse_hex16(rest.substr(0, colon), uri);
  t.product_id = parse_hex16(rest.substr(colon + 1), uri);
  return t;
}

bool check_image(std::span<const std::uint8_t> bytes, const PublicKey &key, Image &image,
                 ImageError &error) {
  return parse(bytes, image, error) && verify(image, key, error);
}

bool check_against(const Image &image, const std::optional<GloveIdentity> &glove,
                   std::optional<std::uint32_t> expected_hardware_id, bool allow_downgrade,
                   ImageError &error) {
  const ImageHeader &h = image.header;
  if (!glove) {
    if (!expected_hardware_id) {
      error = {Failure::WrongHardware,
               "a device in its bootloader cannot say which board it is: give the expected "
               "hardware id (--hardware ID) to update it"};
      return false;
    }
    if (*expected_hardware_id != h.hardware_id) {
      error = {Failure::WrongHardware,
               fmt::format("wrong hardware id: the image is for 0x{:08X}, the board is 0x{:08X}",
                           h.hardware_id, *expected_hardware_id)};
      return false;
    }
    return true;
  }
  if (glove->hardware_id != h.hardware_id) {
    error = {Failure::WrongHardware,
             fmt::format("wrong hardware id: the image is for 0x{:08X}, the glove is 0x{:08X}",
                         h.hardware_id, glove->hardware_id)};
    return false;
  }
  // As tuples at full width: the glove's patch has 16 bits, the packed form 12, so a packed
  // comparison would take 0.1.4096 for 0.1.0 (or, saturated, equal to 0.1.4095).
  const util::Version image_version = util::unpack(h.firmware_version);
  if (image_version < glove->firmware && !allow_downgrade) {
    error = {Failure::Downgrade,
             fmt::format("downgrade refused: the image is {}, the glove runs {} (allow it with "
                         "--allow-downgrade)",
                         util::to_string(image_version), util::to_string(glove->firmware))};
    return false;
  }
  return true;
}

namespace {

/// The engine's glove: device::Device with its one link.
class EngineGlove final : public GloveSession {
 public:
  explicit EngineGlove(const std::string &uri)
      : device_(device::Device::open(uri)), link_(only_link(*device_, uri)) {}

  GloveIdentity identity() const override {
    const gk_proto_device_info info = link_.info();
    GloveIdentity id;
    id.hardware_id = info.hardware_id;
    id.firmware = {info.firmware_major, info.firmware_minor, info.firmware_patch};
    return id;
  }
  bool answers_commands() const override { return link_.answers_commands(); }
  RebootReply reboot_to_bootloader() override {
    gk_proto_packet cmd{};
    cmd.type = GK_PROTO_PKT_CMD_REBOOT_BOOTLOADER;
    cmd.body.reboot.magic = GK_PROTO_BOOTLOADER_MAGIC;
    gk_proto_packet reply{};
    std::string why;
    switch (link_.command(cmd, kRebootReplyTimeoutNs, reply, why)) {
      case device::CommandOutcome::Replied:
        break;
      case device::CommandOutcome::Timeout:
        return {RebootReply::Kind::NoAnswer, why};
      case device::CommandOutcome::Failed:
        return {RebootReply::Kind::LinkLost, why};
    }
    if (reply.type == GK_PROTO_PKT_ACK) return {RebootReply::Kind::Acked, {}};
    if (reply.type == GK_PROTO_PKT_NACK) {
      return {RebootReply::Kind::Refused, nack_reason(reply.body.nack.reason)};
    }
    return {RebootReply::Kind::Other, gk_proto_packet_type_string(reply.type)};
  }

 private:
  std::unique_ptr<device::Device> device_;
  device::Link &link_;
};

// The endings of the messages: the state the glove is left in and what to do (one sentence each,
// docs/firmware-update.md "If an update is interrupted" lists them).
constexpr const char *kUnchanged = "nothing on the device was changed";
constexpr const char *kUnchangedGlove =
    "nothing on the device was changed: the glove runs its firmware as before";

}  // namespace

std::unique_ptr<GloveSession> open_engine_glove(const std::string &uri) {
  return std::make_unique<EngineGlove>(uri);
}

UpdateOutcome run_update(const UpdateRequest &rq, const UsbOpener &open_usb) {
  UpdateOutcome out;
  auto refuse = [&](Failure f, std::string message) {
    out.failure = f;
    out.message = std::move(message);
    return out;
  };
  Image image;
  ImageError ie{};
  if (!check_image(rq.image, rq.key, image, ie)) {
    return refuse(ie.failure, fmt::format("{}; {}", ie.message, kUnchanged));
  }
  // The command that finishes the job from the bootloader, with what the user named.
  const std::string recover =
      fmt::format("glovekit firmware update {} --device dfu:// --hardware 0x{:08X}",
                  rq.image_name.empty() ? "IMAGE.gkfw" : rq.image_name, image.header.hardware_id);

  std::uint32_t wait_ms = 0;
  if (rq.target.bootloader) {
    if (!check_against(image, std::nullopt, rq.expected_hardware_id, rq.allow_downgrade, ie)) {
      return refuse(ie.failure, fmt::format("{}; {}", ie.message, kUnchanged));
    }
  } else {
    // The glove's hello says what it is; the image is checked against it before the glove is
    // asked to reboot, so a refused image leaves the glove running as it was.
    const std::string &uri = rq.target.glove_uri;
    std::unique_ptr<GloveSession> glove;
    try {
      glove = rq.open_glove ? rq.open_glove(uri) : open_engine_glove(uri);
    } catch (const util::Error &e) {
      return refuse(Failure::Device, fmt::format("glove '{}': {}; {}", uri, e.what(), kUnchanged));
    }
    out.glove = glove->identity();
    if (!check_against(image, out.glove, rq.expected_hardware_id, rq.allow_downgrade, ie)) {
      return refuse(ie.failure, fmt::format("{}; {}", ie.message, kUnchangedGlove));
    }
    if (!glove->answers_commands()) {
      return refuse(Failure::Device,
                    fmt::format("'{}' is a recording: nothing to update; {}", uri, kUnchanged));
    }
    RebootReply reply;
    try {
      reply = glove->reboot_to_bootloader();
    } catch (const util::Error &e) {
      reply = {RebootReply::Kind::LinkLost, e.what()};
    }
    switch (reply.kind) {
      case RebootReply::Kind::Acked:
        break;
      case RebootReply::Kind::Refused:
        return refuse(Failure::Device,
                      fmt::format("the glove refused to reboot into its bootloader: {}; {}",
                                  reply.detail, kUnchangedGlove));
      case RebootReply::Kind::Other:
        return refuse(Failure::Device,
                      fmt::format("the glove answered CMD_REBOOT_BOOTLOADER with {}; {}",
                                  reply.detail, kUnchangedGlove));
      case RebootReply::Kind::NoAnswer:
      case RebootReply::Kind::LinkLost:
        // The command may have arrived and only its ACK got lost: then the glove sits in its
        // bootloader. Nothing was erased either way.
        return refuse(
            Failure::Device,
            fmt::format("the glove did not acknowledge CMD_REBOOT_BOOTLOADER: {}. Nothing on the "
                        "device was changed (nothing was erased). If the glove still streams, "
                        "it runs its firmware as before; if it went quiet, it may be waiting in "
                        "its DFU bootloader: unplug and replug it (power-cycle it) to start its "
                        "firmware again, or finish the update from the bootloader: {}",
                        reply.detail.empty() ? "no reply" : reply.detail, recover));
    }
    if (rq.rebooting) rq.rebooting(*out.glove);
    wait_ms = rq.bootloader_wait_ms;
  }

  std::unique_ptr<UsbControl> usb;
  try {
    usb = open_usb(wait_ms);
  } catch (const util::Error &e) {
    if (rq.target.bootloader)
      return refuse(Failure::NoBootloader, fmt::format("{}; {}", e.what(), kUnchanged));
    // The glove ACKed: it has left its firmware for the ROM bootloader, which waits there for
    // ever (no timeout back to the application); its flash is untouched. A power cycle boots
    // the firmware again (the bootloader request lives in RAM, firmware/port/stm32f4/system.c).
    return refuse(
        Failure::NoBootloader,
        fmt::format("{}. The glove acknowledged the reboot: it is in its DFU bootloader (or "
                    "still starting it), which waits there until it is powered off; nothing was "
                    "erased or written. Unplug and replug the glove to return to its firmware "
                    "as it was, or, once it shows on USB as 0483:df11 (the bootloader speaks "
                    "DFU over USB only; on Linux it needs the udev rule of "
                    "docs/firmware-update.md), run: {}",
                    e.what(), recover));
  }
  out.device_touched = true;
  DfuseError de;
  if (!dfuse_program(*usb, image.payload, image.header.load_address, rq.dfuse, de)) {
    const std::string what = fmt::format("{}: {}", usb->describe(), de.message);
    const Failure f = de.verify_mismatch ? Failure::VerifyMismatch : Failure::Transfer;
    switch (de.reached) {
      case Reached::Nothing: {
        // With a glove URI the flash holds the firmware that just ran; a dfu:// device may be in
        // its bootloader because an earlier update broke the image, so no replug is promised.
        const std::string replug =
            rq.target.bootloader
                ? std::string("run the update again: ") + recover
                : "unplug and replug the glove to start the firmware it ran before, or run the "
                  "update again: " +
                      recover;
        return refuse(f, fmt::format("{}. {}: the flash is as it was; {}", what,
                                     de.device_gone ? "The device left USB before anything was "
                                                      "erased"
                                                    : "Nothing was erased and the device waits "
                                                      "in its DFU bootloader",
                                     replug));
      }
      case Reached::Erase:
        // The image's first 8 bytes (stack pointer, reset vector) are written last
        // (dfuse_program): until then a power-up locks the core up, it never runs half an image.
        if (de.device_gone) {
          return refuse(
              f, fmt::format("{}. The glove left USB in the middle of the update (unplugged, "
                             "power lost or reset) with its new image incomplete: it will not "
                             "start its firmware. If it is back on USB as 0483:df11 (its "
                             "bootloader still running), run: {}. If it lost power, it starts "
                             "only in its bootloader: plug it in with BOOT0 held high, then run "
                             "the same command (docs/firmware-update.md, \"If an update is "
                             "interrupted\")",
                             what, recover));
        }
        return refuse(
            f, fmt::format("{}. The new image is incomplete{} and the glove waits in its DFU "
                           "bootloader: keep it plugged in and run the update again, which "
                           "starts over from the erase: {}.{} Unplugged now, it would start only "
                           "with BOOT0 held high (docs/firmware-update.md, \"If an update is "
                           "interrupted\")",
                           what, de.verify_mismatch ? " and was not started" : "", recover,
                           de.verify_mismatch ? " If the same address differs again, the flash "
                                                "is damaged."
                                              : ""));
      case Reached::Written:
        if (de.device_gone) {
          return refuse(
              f, fmt::format("{}. Everything was written and read back except the vector table "
                             "(its first 8 bytes), which the bootloader acknowledged: powered "
                             "again, the glove starts the new image. To check it, run the update "
                             "again: {} (in its bootloader), or with the glove's URI once it "
                             "runs",
                             what, recover));
        }
        return refuse(f, fmt::format("{}. The glove waits in its DFU bootloader and may not start "
                                     "its firmware: keep it plugged in and run the update "
                                     "again: {}",
                                     what, recover));
      case Reached::Verified:
        return refuse(f, fmt::format("{}. The image was written and read back equal; only the "
                                     "start of it was not confirmed. Unplug and replug the glove: "
                                     "it starts the new firmware",
                                     what));
    }
  }
  return out;
}

}  // namespace gk::update
