// SPDX-License-Identifier: Apache-2.0
// The whole update (updater.hpp): image checks against the glove's hello (the simulated glove of
// sim://), the bootloader path against the simulated DfuSe device, and every refusal of bad
// input before anything on the device is erased: bad signature, wrong hardware id, truncated or
// altered image, downgrade without allow_downgrade. Plus libusb with no device present.
#include <gtest/gtest.h>

#include <cstdio>

#include "device/device.hpp"
#include "support/synthetic_recording.hpp"
#include "update/dfuse_sim.hpp"
#include "update/libusb_dfu.hpp"
#include "update/updater.hpp"
#include "util/error.hpp"
#include "util/version.hpp"

namespace gk::update {
namespace {

using test::DfuseSimDevice;
using test::PowerCut;
using test::Runs;
using test::SimFaults;
using util::Version;

constexpr std::uint32_t kSimHardware = 0x53494D01u;  // the simulated glove's DEVICE_INFO
constexpr std::uint32_t kBoard = 0x47460405u;
constexpr std::uint32_t v(std::uint32_t a, std::uint32_t b, std::uint32_t c) {
  return (a << 22) | (b << 12) | c;
}

struct Fixture : ::testing::Test {
  PublicKey pub{};
  SecretKey secret{};
  DfuseSimDevice dev;
  int opened = 0;
  std::vector<std::uint8_t> payload;

  void SetUp() override {
    keygen(pub, secret);
    payload.resize(30000);
    for (std::size_t i = 0; i < payload.size(); ++i) {
      payload[i] = static_cast<std::uint8_t>(i * 5 + 3);
    }
    DfuseSimDevice::put_vector_table(payload);  // a complete image boots
  }
  std::vector<std::uint8_t> image(std::uint32_t version, std::uint32_t hardware) {
    return pack(payload, version, hardware, kImageAreaStart, secret);
  }
  UsbOpener opener() {
    return [this](std::uint32_t wait_ms) {
      ++opened;
      std::unique_ptr<UsbControl> usb = dev.connect();
      if (!usb) {
        util::raise(util::Errc::not_found, "no DfuSe bootloader 0483:df11 on USB within {} ms",
                    wait_ms);
      }
      return usb;
    };
  }
  UpdateOutcome to_bootloader(const std::vector<std::uint8_t> &bytes,
                              std::optional<std::uint32_t> hardware = kBoard) {
    UpdateRequest rq;
    rq.image = bytes;
    rq.key = pub;
    rq.target = parse_target("dfu://");
    rq.expected_hardware_id = hardware;
    rq.image_name = "fw.gkfw";
    return run_update(rq, opener());
  }
  UpdateOutcome to_glove(const std::vector<std::uint8_t> &bytes, bool allow_downgrade = false) {
    UpdateRequest rq;
    rq.image = bytes;
    rq.key = pub;
    rq.target = parse_target("sim://?side=right");
    rq.allow_downgrade = allow_downgrade;
    return run_update(rq, opener());
  }
  /// Nothing was sent to the bootloader and its flash is as it was.
  void expect_untouched(const UpdateOutcome &o) {
    EXPECT_FALSE(o.device_touched);
    EXPECT_EQ(opened, 0);
    EXPECT_EQ(dev.transfers(), 0);
    EXPECT_EQ(dev.erases(), 0);
    EXPECT_TRUE(dev.untouched_outside(0, 0));
  }
};

using UpdateFlow = Fixture;

TEST_F(UpdateFlow, BootloaderUpdateCompletes) {
  const UpdateOutcome o = to_bootloader(image(v(1, 0, 0), kBoard));
  ASSERT_EQ(o.failure, Failure::None) << o.message;
  EXPECT_EQ(opened, 1);
  EXPECT_TRUE(std::equal(payload.begin(), payload.end(), dev.flash().begin()));
  EXPECT_TRUE(dev.left_dfu());
}

TEST_F(UpdateFlow, BadSignatureIsRefusedBeforeTheDevice) {
  PublicKey other{};
  SecretKey other_secret{};
  keygen(other, other_secret);
  const auto bytes = pack(payload, v(1, 0, 0), kBoard, kImageAreaStart, other_secret);
  const UpdateOutcome o = to_bootloader(bytes);
  EXPECT_EQ(o.failure, Failure::Signature);
  EXPECT_NE(o.message.find("bad signature"), std::string::npos) << o.message;
  expect_untouched(o);
}

TEST_F(UpdateFlow, WrongHardwareIsRefusedBeforeTheDevice) {
  const UpdateOutcome o = to_bootloader(image(v(1, 0, 0), 0x11111111u));
  EXPECT_EQ(o.failure, Failure::WrongHardware);
  EXPECT_NE(o.message.find("0x11111111"), std::string::npos) << o.message;
  expect_untouched(o);
  // A bootloader cannot name its board: without the expected id nothing is written either.
  const UpdateOutcome unknown = to_bootloader(image(v(1, 0, 0), kBoard), std::nullopt);
  EXPECT_EQ(unknown.failure, Failure::WrongHardware);
  EXPECT_NE(unknown.message.find("--hardware"), std::string::npos) << unknown.message;
  expect_untouched(unknown);
}

TEST_F(UpdateFlow, TruncatedImageIsRefusedBeforeTheDevice) {
  auto bytes = image(v(1, 0, 0), kBoard);
  bytes.resize(bytes.size() - 100);
  const UpdateOutcome o = to_bootloader(bytes);
  EXPECT_EQ(o.failure, Failure::Malformed);
  EXPECT_NE(o.message.find("truncated"), std::string::npos) << o.message;
  expect_untouched(o);
}

TEST_F(UpdateFlow, AlteredImageIsRefusedBeforeTheDevice) {
  auto bytes = image(v(1, 0, 0), kBoard);
  bytes[kHeaderSize + 1000] ^= 0x10;
  const UpdateOutcome o = to_bootloader(bytes);
  EXPECT_EQ(o.failure, Failure::Hash);
  expect_untouched(o);
  auto header = image(v(1, 0, 0), kBoard);
  header[12] ^= 0x01;  // the hardware id, changed after signing
  const UpdateOutcome h = to_bootloader(header, kBoard ^ 0x01u);
  EXPECT_EQ(h.failure, Failure::Signature);
  expect_untouched(h);
}

TEST_F(UpdateFlow, GloveIdentityIsCheckedBeforeTheReboot) {
  // The simulated glove says hardware 0x53494D01, firmware 0.1.0.
  const UpdateOutcome wrong = to_glove(image(v(0, 2, 0), kBoard));
  EXPECT_EQ(wrong.failure, Failure::WrongHardware);
  ASSERT_TRUE(wrong.glove.has_value());
  EXPECT_EQ(wrong.glove->hardware_id, kSimHardware);
  EXPECT_EQ(wrong.glove->firmware, (Version{0, 1, 0}));
  expect_untouched(wrong);

  const UpdateOutcome down = to_glove(image(v(0, 0, 9), kSimHardware));
  EXPECT_EQ(down.failure, Failure::Downgrade);
  EXPECT_NE(down.message.find("0.0.9"), std::string::npos) << down.message;
  EXPECT_NE(down.message.find("0.1.0"), std::string::npos) << down.message;
  EXPECT_NE(down.message.find("--allow-downgrade"), std::string::npos) << down.message;
  expect_untouched(down);
}

TEST_F(UpdateFlow, AcceptedImageAsksTheGloveToReboot) {
  // The simulator has no bootloader: it NACKs CMD_REBOOT_BOOTLOADER as unsupported, and the
  // update stops there, nothing sent over USB.
  const UpdateOutcome up = to_glove(image(v(0, 2, 0), kSimHardware));
  EXPECT_EQ(up.failure, Failure::Device);
  EXPECT_NE(up.message.find("refused to reboot"), std::string::npos) << up.message;
  expect_untouched(up);
  // The same for a downgrade that is allowed, and for a reinstall of the same version.
  EXPECT_EQ(to_glove(image(v(0, 0, 9), kSimHardware), true).failure, Failure::Device);
  EXPECT_EQ(to_glove(image(v(0, 1, 0), kSimHardware)).failure, Failure::Device);
  EXPECT_EQ(opened, 0);
}

TEST_F(UpdateFlow, AFailedRunLeavesTheBootloaderAndASecondRunCompletes) {
  SimFaults f;
  f.disconnect_at_transfer = 25;
  dev.set_faults(f);
  const auto bytes = image(v(1, 0, 0), kBoard);
  const UpdateOutcome first = to_bootloader(bytes);
  EXPECT_EQ(first.failure, Failure::Transfer);
  EXPECT_TRUE(first.device_touched);
  EXPECT_NE(first.message.find("glovekit firmware update fw.gkfw --device dfu:// --hardware "
                               "0x47460405"),
            std::string::npos)
      << first.message;
  EXPECT_FALSE(dev.left_dfu());
  dev.set_faults({});
  const UpdateOutcome second = to_bootloader(bytes);
  ASSERT_EQ(second.failure, Failure::None) << second.message;
  EXPECT_TRUE(std::equal(payload.begin(), payload.end(), dev.flash().begin()));
  EXPECT_TRUE(dev.left_dfu());
}

/// A glove that answers CMD_REBOOT_BOOTLOADER as told; an ACK resets the simulated board into its
/// ROM bootloader (unless the board is not on USB, as a glove on a Bluetooth link).
struct FakeGlove final : GloveSession {
  GloveIdentity id;
  bool commands = true;
  RebootReply reply{RebootReply::Kind::Acked, {}};
  DfuseSimDevice *board = nullptr;
  int *reboots = nullptr;
  GloveIdentity identity() const override { return id; }
  bool answers_commands() const override { return commands; }
  RebootReply reboot_to_bootloader() override {
    if (reboots != nullptr) ++*reboots;
    if (reply.kind == RebootReply::Kind::Acked && board != nullptr) board->reboot_to_bootloader();
    return reply;
  }
};

struct GloveFlow : Fixture {
  GloveIdentity glove{kBoard, {0, 1, 0}};
  RebootReply reply{RebootReply::Kind::Acked, {}};
  bool on_usb = true;
  int reboots = 0;

  void SetUp() override {
    Fixture::SetUp();
    ASSERT_EQ(dev.power_up(false), Runs::Firmware);  // the glove runs its old firmware
  }
  UpdateOutcome update(const std::vector<std::uint8_t> &bytes, bool allow_downgrade = false) {
    UpdateRequest rq;
    rq.image = bytes;
    rq.key = pub;
    rq.target = parse_target("serial:///dev/ttyGLOVE");
    rq.allow_downgrade = allow_downgrade;
    rq.image_name = "fw.gkfw";
    rq.open_glove = [this](const std::string &) {
      auto g = std::make_unique<FakeGlove>();
      g->id = glove;
      g->reply = reply;
      g->board = on_usb ? &dev : nullptr;
      g->reboots = &reboots;
      return g;
    };
    return run_update(rq, opener());
  }
  bool holds_image() const {
    return std::equal(payload.begin(), payload.end(), dev.flash().begin());
  }
};

constexpr const char *kRecover =
    "glovekit firmware update fw.gkfw --device dfu:// --hardware 0x47460405";

// Issue 18: the glove's 16-bit patch was packed into 12 bits, so a glove running 0.1.4096 took
// an image 0.1.5 for an upgrade over "0.1.0".
TEST_F(GloveFlow, DowngradeCheckComparesTheFullPatch) {
  glove.firmware = {0, 1, 4096};
  const UpdateOutcome o = update(image(v(0, 1, 5), kBoard));
  EXPECT_EQ(o.failure, Failure::Downgrade) << o.message;
  EXPECT_NE(o.message.find("the image is 0.1.5, the glove runs 0.1.4096"), std::string::npos)
      << o.message;
  EXPECT_EQ(reboots, 0);
  expect_untouched(o);
  // The largest patch an image can name is below a 0.1.4096 glove too; the next minor is not.
  EXPECT_EQ(update(image(v(0, 1, 4095), kBoard)).failure, Failure::Downgrade);
  EXPECT_EQ(reboots, 0);
  EXPECT_EQ(update(image(v(0, 2, 0), kBoard)).failure, Failure::None);
  EXPECT_EQ(reboots, 1);
}

TEST_F(GloveFlow, DowngradeBoundaries) {
  struct Case {
    Version glove;
    std::uint32_t image;
    bool accepted;
  };
  const Case cases[] = {
      {{0, 1, 5}, v(0, 1, 5), true},                  // the same version may be reinstalled
      {{0, 1, 6}, v(0, 1, 5), false},                 //
      {{0, 1, 65535}, v(0, 2, 0), true},              // the largest wire patch, then the next minor
      {{0, 1, 65535}, v(0, 1, 4095), false},          //
      {{0, 255, 65535}, v(1, 0, 0), true},            //
      {{0, 255, 0}, v(0, 254, 4095), false},          //
      {{255, 255, 65535}, v(255, 255, 4095), false},  // the top of both ranges
      {{255, 255, 4095}, v(255, 255, 4095), true},    //
      {{0, 0, 0}, v(0, 0, 0), true},                  //
      {{1, 0, 0}, v(0, 255, 4095), false},            //
  };
  for (const Case &c : cases) {
    glove.firmware = c.glove;
    const UpdateOutcome o = update(image(c.image, kBoard));
    const std::string what = util::to_string(c.glove) + " <- " + version_string(c.image);
    EXPECT_EQ(o.failure == Failure::Downgrade, !c.accepted) << what << ": " << o.message;
    // Allowed, the same image goes through.
    if (!c.accepted) {
      EXPECT_NE(update(image(c.image, kBoard), true).failure, Failure::Downgrade) << what;
    }
  }
}

// The engine's glove: a recording whose DEVICE_INFO says 0.1.4096 (replay:// has nobody to
// reboot, so an accepted image stops at "is a recording"), and gk_glove_info of the same link.
TEST(GloveVersion, EngineReadsTheFullPatch) {
  const std::string path = gk::test::temp_path("fw4096.gkrec");
  gk_proto_device_info info = gk::test::make_info(GK_PROTO_SIDE_RIGHT);
  info.firmware_major = 0;
  info.firmware_minor = 1;
  info.firmware_patch = 4096;
  transport::GkrecHeader header;
  header.start_host_ns = 5'000'000'000;
  header.links.push_back({"test://glove", gk::test::encode_info(info)});
  {
    transport::GkrecWriter writer;
    std::string error;
    ASSERT_TRUE(writer.open(path, header, error)) << error;
    for (std::uint32_t i = 0; i < 20; ++i) {
      ASSERT_TRUE(writer.write(0, header.start_host_ns + i * 10'000'000LL,
                               gk::test::encode_raw(gk::test::make_raw(i))));
    }
    ASSERT_TRUE(writer.close());
  }
  const std::string uri = "replay://" + path;
  {
    std::unique_ptr<GloveSession> g = open_engine_glove(uri);
    EXPECT_EQ(g->identity().firmware, (Version{0, 1, 4096}));
    EXPECT_FALSE(g->answers_commands());
  }
  {
    std::unique_ptr<device::Device> d = device::Device::open(uri);
    ASSERT_NE(d->link(GK_SIDE_RIGHT), nullptr);
    const device::GloveInfo gi = d->link(GK_SIDE_RIGHT)->glove_info();
    // The engine keeps the full version; the C struct's packing saturates it to 0.1.4095, not
    // carried into the minor (0.2.0) nor masked to 0.1.0 (capi/convert.cpp, gk_convert_tests).
    EXPECT_EQ(gi.firmware_major, 0u);
    EXPECT_EQ(gi.firmware_minor, 1u);
    EXPECT_EQ(gi.firmware_patch, 4096u);
  }
  PublicKey pub{};
  SecretKey secret{};
  keygen(pub, secret);
  std::vector<std::uint8_t> payload(1000, 0x5A);
  UpdateRequest rq;
  rq.key = pub;
  rq.target = parse_target(uri);
  const auto old = pack(payload, v(0, 1, 5), info.hardware_id, kImageAreaStart, secret);
  rq.image = old;
  const UpdateOutcome down = run_update(rq, [](std::uint32_t) -> std::unique_ptr<UsbControl> {
    ADD_FAILURE() << "USB opened";
    return nullptr;
  });
  EXPECT_EQ(down.failure, Failure::Downgrade) << down.message;
  const auto newer = pack(payload, v(0, 2, 0), info.hardware_id, kImageAreaStart, secret);
  rq.image = newer;
  const UpdateOutcome up = run_update(rq, [](std::uint32_t) -> std::unique_ptr<UsbControl> {
    ADD_FAILURE() << "USB opened";
    return nullptr;
  });
  EXPECT_EQ(up.failure, Failure::Device) << up.message;
  EXPECT_NE(up.message.find("is a recording"), std::string::npos) << up.message;
  std::remove(path.c_str());
}

// Every way out of the update, each with its message: what failed, the state of the glove and
// what to do (docs/firmware-update.md "If an update is interrupted").
TEST_F(GloveFlow, AGoodUpdateStartsTheNewImage) {
  const UpdateOutcome o = update(image(v(0, 2, 0), kBoard));
  ASSERT_EQ(o.failure, Failure::None) << o.message;
  EXPECT_TRUE(holds_image());
  EXPECT_EQ(dev.runs(), Runs::Firmware);
  EXPECT_TRUE(dev.untouched_outside(kImageAreaStart, kImageAreaStart + 2 * 16384));
}

TEST_F(GloveFlow, RefusalsBeforeTheRebootSayNothingChanged) {
  const UpdateOutcome hw = update(image(v(0, 2, 0), 0x11111111u));
  EXPECT_EQ(hw.failure, Failure::WrongHardware);
  EXPECT_NE(hw.message.find("nothing on the device was changed: the glove runs its firmware as "
                            "before"),
            std::string::npos)
      << hw.message;
  reply = {RebootReply::Kind::Refused, "busy"};
  const UpdateOutcome nack = update(image(v(0, 2, 0), kBoard));
  EXPECT_EQ(nack.failure, Failure::Device);
  EXPECT_NE(nack.message.find("refused to reboot into its bootloader: busy; nothing on the "
                              "device was changed: the glove runs its firmware as before"),
            std::string::npos)
      << nack.message;
  reply = {RebootReply::Kind::Other, "DEVICE_INFO"};
  EXPECT_NE(update(image(v(0, 2, 0), kBoard))
                .message.find("nothing on the device was changed: the glove runs"),
            std::string::npos);
  EXPECT_EQ(dev.runs(), Runs::Firmware);
  EXPECT_EQ(opened, 0);
  EXPECT_TRUE(dev.untouched_outside(0, 0));
}

TEST_F(GloveFlow, NoAnswerToTheRebootSaysBothPossibleStates) {
  reply = {RebootReply::Kind::NoAnswer, "no reply within 2000 ms"};
  const UpdateOutcome o = update(image(v(0, 2, 0), kBoard));
  EXPECT_EQ(o.failure, Failure::Device);
  EXPECT_FALSE(o.device_touched);
  for (const char *says :
       {"no reply within 2000 ms", "nothing was erased", "it runs its firmware as before",
        "may be waiting in its DFU bootloader", "unplug and replug it", kRecover}) {
    EXPECT_NE(o.message.find(says), std::string::npos) << says << ": " << o.message;
  }
  EXPECT_EQ(opened, 0);
}

// Issue 18: after the ACK, with no DFU device on USB, the CLI said "nothing on the device was
// changed" while the glove sat in its bootloader.
TEST_F(GloveFlow, AckedButNoBootloaderOnUsbSaysWhereTheGloveIs) {
  on_usb = false;  // e.g. a glove updated over its Bluetooth link: its bootloader is on USB only
  const UpdateOutcome o = update(image(v(0, 2, 0), kBoard));
  EXPECT_EQ(o.failure, Failure::NoBootloader);
  EXPECT_FALSE(o.device_touched);
  EXPECT_EQ(o.message.find("nothing on the device was changed"), std::string::npos) << o.message;
  for (const char *says :
       {"no DfuSe bootloader 0483:df11 on USB within 10000 ms", "acknowledged the reboot",
        "it is in its DFU bootloader", "nothing was erased or written",
        "Unplug and replug the glove", "DFU over USB only", kRecover}) {
    EXPECT_NE(o.message.find(says), std::string::npos) << says << ": " << o.message;
  }
  // What the message promises: a power cycle brings the old firmware back, untouched ...
  EXPECT_EQ(dev.power_up(false), Runs::Firmware);
  EXPECT_TRUE(dev.untouched_outside(0, 0));
  // ... and the command it names finishes the job from the bootloader.
  dev.reboot_to_bootloader();
  const UpdateOutcome again = to_bootloader(image(v(0, 2, 0), kBoard));
  ASSERT_EQ(again.failure, Failure::None) << again.message;
  EXPECT_TRUE(holds_image());
}

TEST_F(GloveFlow, FailureBeforeTheEraseSaysTheFlashIsAsItWas) {
  SimFaults f;
  f.stall_at_transfer = 0;  // the first GETSTATUS
  dev.set_faults(f);
  const UpdateOutcome o = update(image(v(0, 2, 0), kBoard));
  EXPECT_EQ(o.failure, Failure::Transfer);
  for (const char *says :
       {"stalled", "Nothing was erased", "waits in its DFU bootloader",
        "unplug and replug the glove to start the firmware it ran before", kRecover}) {
    EXPECT_NE(o.message.find(says), std::string::npos) << says << ": " << o.message;
  }
  EXPECT_TRUE(dev.untouched_outside(0, 0));
  EXPECT_EQ(dev.power_up(false), Runs::Firmware);  // as promised: the old firmware
  // From dfu:// the flash's content is not known to be good: no replug is promised.
  dev.reboot_to_bootloader();
  dev.set_faults(f);
  const UpdateOutcome b = to_bootloader(image(v(0, 2, 0), kBoard));
  EXPECT_EQ(b.failure, Failure::Transfer);
  EXPECT_NE(b.message.find("the flash is as it was; run the update again: "), std::string::npos)
      << b.message;
  EXPECT_EQ(b.message.find("replug"), std::string::npos) << b.message;
}

TEST_F(GloveFlow, TransferErrorAfterTheEraseSaysKeepItPluggedIn) {
  SimFaults f;
  f.error_at_block = 3;
  dev.set_faults(f);
  const UpdateOutcome o = update(image(v(0, 2, 0), kBoard));
  EXPECT_EQ(o.failure, Failure::Transfer);
  for (const char *says : {"errPROG", "new image is incomplete", "waits in its DFU bootloader",
                           "keep it plugged in", kRecover, "BOOT0"}) {
    EXPECT_NE(o.message.find(says), std::string::npos) << says << ": " << o.message;
  }
  EXPECT_EQ(dev.runs(), Runs::Bootloader);
  dev.set_faults({});
  const UpdateOutcome again = to_bootloader(image(v(0, 2, 0), kBoard));
  ASSERT_EQ(again.failure, Failure::None) << again.message;
  EXPECT_TRUE(holds_image());
  EXPECT_EQ(dev.runs(), Runs::Firmware);
}

TEST_F(GloveFlow, ReadBackMismatchSaysTheImageWasNotStarted) {
  SimFaults f;
  f.flip_bit_when_writing = true;
  dev.set_faults(f);
  const UpdateOutcome o = update(image(v(0, 2, 0), kBoard));
  EXPECT_EQ(o.failure, Failure::VerifyMismatch);
  for (const char *says : {"read-back differs", "was not started", "keep it plugged in", kRecover,
                           "flash is damaged"}) {
    EXPECT_NE(o.message.find(says), std::string::npos) << says << ": " << o.message;
  }
  EXPECT_EQ(dev.runs(), Runs::Bootloader);
}

// Power lost (the glove unplugged: it is bus-powered) at each stage of the transfer: the first
// run reports it with the recovery, the board then powers up as the F405 would, and the command
// of the message, from the bootloader (BOOT0 high where the image is broken), leaves a verified
// image that boots.
struct Cut {
  const char *name;
  PowerCut at;
  int index;
  bool boots_alone;  // a BOOT0-low power-up starts the new image
  const char *says;  // in the first run's message
};

class PowerLoss : public GloveFlow, public ::testing::WithParamInterface<Cut> {};

TEST_P(PowerLoss, IsReportedAndASecondRunRecovers) {
  const Cut c = GetParam();
  SimFaults f;
  f.power_cut = c.at;
  f.power_cut_index = c.index;
  dev.set_faults(f);
  const auto bytes = image(v(0, 2, 0), kBoard);
  const UpdateOutcome first = update(bytes);
  EXPECT_EQ(first.failure, Failure::Transfer) << first.message;
  EXPECT_TRUE(first.device_touched);
  EXPECT_NE(first.message.find("the device disconnected"), std::string::npos) << first.message;
  EXPECT_NE(first.message.find(c.says), std::string::npos) << first.message;
  EXPECT_EQ(dev.runs(), Runs::Unpowered);
  EXPECT_TRUE(dev.untouched_outside(kImageAreaStart, kImageAreaStart + 2 * 16384))
      << "the calibration sectors were touched";

  // Plugged in again as it is: what the board does.
  const Runs alone = dev.power_up(false);
  if (c.boots_alone) {
    EXPECT_EQ(alone, Runs::Firmware);
    EXPECT_TRUE(holds_image());
    return;
  }
  EXPECT_FALSE(holds_image());
  // Dark: the vector table is written last, so the F405 never runs half an image, and it does
  // not fall back to its bootloader either.
  EXPECT_EQ(alone, Runs::Nothing);
  EXPECT_EQ(opened, 1);
  EXPECT_EQ(to_bootloader(bytes).failure, Failure::NoBootloader);  // not on USB like this

  // The message's recovery: BOOT0 high at power-up, then the update from dfu://.
  ASSERT_EQ(dev.power_up(true), Runs::Bootloader);
  dev.set_faults({});
  const UpdateOutcome second = to_bootloader(bytes);
  ASSERT_EQ(second.failure, Failure::None) << second.message;
  EXPECT_TRUE(holds_image());
  EXPECT_EQ(dev.runs(), Runs::Firmware);  // the bootloader started the verified image
  EXPECT_EQ(dev.power_up(false), Runs::Firmware);
  EXPECT_TRUE(holds_image());
  EXPECT_TRUE(dev.untouched_outside(kImageAreaStart, kImageAreaStart + 2 * 16384));
}

constexpr const char *kDark = "it will not start its firmware";
INSTANTIATE_TEST_SUITE_P(
    Stages, PowerLoss,
    // 30000 bytes: sectors 0 and 1; bytes 8.. in 15 blocks (programming DNLOADs and UPLOADs
    // 0-14), then the vector table (the 16th of each).
    ::testing::Values(Cut{"EraseOfSector0", PowerCut::Erase, 0, false, kDark},
                      Cut{"EraseOfSector1", PowerCut::Erase, 1, false, kDark},
                      Cut{"FirstBlock", PowerCut::Program, 0, false, kDark},
                      Cut{"Block7", PowerCut::Program, 7, false, kDark},
                      Cut{"LastBlock", PowerCut::Program, 14, false, kDark},
                      Cut{"VectorTable", PowerCut::Program, 15, false, kDark},
                      Cut{"ReadBack", PowerCut::ReadBack, 5, false, kDark},
                      Cut{"ReadBackOfTheVectorTable", PowerCut::ReadBack, 15, true,
                          "powered again, the glove starts the new image"},
                      Cut{"BeforeManifest", PowerCut::Leave, 0, true,
                          "written and read back equal"}),
    [](const ::testing::TestParamInfo<Cut> &i) { return std::string(i.param.name); });

// Power lost during the manifestation, after the bootloader took the request to leave: the
// client cannot tell it from the bootloader leaving USB, and the verified image boots.
TEST_F(GloveFlow, PowerLossDuringTheManifestationLeavesTheVerifiedImage) {
  SimFaults f;
  f.power_cut = PowerCut::Manifest;
  dev.set_faults(f);
  const UpdateOutcome o = update(image(v(0, 2, 0), kBoard));
  EXPECT_EQ(o.failure, Failure::None) << o.message;
  EXPECT_EQ(dev.runs(), Runs::Unpowered);
  EXPECT_EQ(dev.power_up(false), Runs::Firmware);
  EXPECT_TRUE(holds_image());
}

// The sim's boot model itself: an erased vector table does not start.
TEST(DfuseSimBoot, ErasedVectorTableLocksUp) {
  DfuseSimDevice d;
  EXPECT_EQ(d.power_up(false), Runs::Firmware);
  std::fill_n(d.flash().begin(), 8, 0xFF);
  EXPECT_EQ(d.power_up(false), Runs::Nothing);
  EXPECT_EQ(d.connect(), nullptr);
  EXPECT_EQ(d.power_up(true), Runs::Bootloader);
  EXPECT_NE(d.connect(), nullptr);
}

TEST(UpdateTarget, Parse) {
  EXPECT_FALSE(parse_target("serial:///dev/ttyACM0").bootloader);
  const Target t = parse_target("dfu://");
  EXPECT_TRUE(t.bootloader);
  EXPECT_EQ(t.vendor_id, 0x0483);
  EXPECT_EQ(t.product_id, 0xDF11);
  const Target u = parse_target("dfu://1209:abcd");
  EXPECT_EQ(u.vendor_id, 0x1209);
  EXPECT_EQ(u.product_id, 0xABCD);
  for (const char *bad : {"dfu://0483", "dfu://zz:df11", "dfu://0483:", "dfu://12345:df11"}) {
    EXPECT_THROW(parse_target(bad), util::Error) << bad;
  }
}

TEST(LibusbDfu, NoDeviceIsReportedClearly) {
  // These machines have no USB stack: libusb initialises and enumerates zero devices. Where a
  // bus exists, there is still no STM32 bootloader at this made-up ID.
  try {
    open_libusb_dfu(0x0483, 0xDF1F, 0);
    FAIL() << "a device 0483:df1f was opened";
  } catch (const util::Error &e) {
    EXPECT_EQ(e.code(), util::Errc::not_found) << e.what();
    const std::string m = e.what();
    EXPECT_NE(m.find("no DfuSe bootloader 0483:df1f on USB"), std::string::npos) << m;
    EXPECT_NE(m.find("libusb enumerated"), std::string::npos) << m;
  }
}

}  // namespace
}  // namespace gk::update
