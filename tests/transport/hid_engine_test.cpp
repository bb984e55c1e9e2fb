// hid:// through the real engine: the firmware's own application and HID link (firmware/app,
// compiled for the host) on a thread of its own at wall-clock pace, its reports carried by an
// in-process pipe to the SDK's HidStream, and that stream handed to the engine
// (gk::device::Device::from_streams): the engine's hello (CMD_GET_INFO), START, decoding and
// fusion of the firmware's frames, STOP, all over HID reports.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <mutex>
#include <thread>
#include <vector>

#include "device/device.hpp"
#include "transport/hid_report_pipe.hpp"
#include "transport/hid_stream.hpp"

extern "C" {
#include "app/device.h"
#include "app/hid_link.h"
#include "port/host/ram_flash.h"
#include "port/sim/mpu9250_model.h"
}

namespace {

using gk::test::ReportPipe;
using namespace std::chrono_literals;

constexpr std::uint32_t kSlotBytes = 8192;

// The wrist controller's main loop, as firmware/port/qemu/qemu_main.c runs it: every 1 ms the
// OUT reports to the link, a sweep when due, one IN report per USB frame.
class FirmwareThread {
 public:
  explicit FirmwareThread(std::shared_ptr<ReportPipe> pipe)
      : pipe_(std::move(pipe)), flash_mem_(2 * kSlotBytes) {
    gk_fw_sim_bus_init(&sim_, &bus_);
    gk_fw_ram_flash_init(&flash_state_, flash_mem_.data(), kSlotBytes, &flash_);
    gk_fw_hid_link_init(&hid_);
    const gk_fw_identity id{"GK-HID-0001", 0x48494431u, GK_PROTO_SIDE_LEFT};
    const gk_fw_link link = gk_fw_hid_link_as_link(&hid_);
    gk_fw_device_init(&dev_, &id, &link, &bus_, &flash_);
    thread_ = std::thread([this] { run(); });
  }
  ~FirmwareThread() { join(); }
  /// Stops the loop; unplugging wakes a push_in() waiting for room.
  void join() {
    stop_.store(true);
    pipe_->unplug();
    if (thread_.joinable()) thread_.join();
  }
  // Read after join(): no race with the loop.
  const gk_fw_device &device() const { return dev_; }
  const gk_fw_hid_link &link() const { return hid_; }

 private:
  void run() {
    const auto t0 = std::chrono::steady_clock::now();
    std::vector<std::uint8_t> report(GK_HID_REPORT_BYTES);
    std::uint32_t sweep = 0;
    while (!stop_.load()) {
      const auto t_us =
          static_cast<std::uint64_t>(std::chrono::duration_cast<std::chrono::microseconds>(
                                         std::chrono::steady_clock::now() - t0)
                                         .count());
      while (auto out = pipe_->pop_out()) {
        gk_fw_hid_link_out_report(&hid_, &dev_, out->data(), out->size(), t_us, t_us);
      }
      if (gk_fw_device_frame_due(&dev_, t_us)) gk_fw_sim_motion(&sim_, sweep++, dev_.rate_hz);
      gk_fw_device_poll(&dev_, t_us);
      if (gk_fw_hid_link_next_in_report(&hid_, report.data()) && !pipe_->push_in(report)) break;
      std::this_thread::sleep_for(1ms);
    }
  }

  std::shared_ptr<ReportPipe> pipe_;
  gk_fw_sim_bus sim_{};
  gk_fw_spi_bus bus_{};
  gk_fw_ram_flash flash_state_{};
  gk_fw_flash flash_{};
  std::vector<std::uint8_t> flash_mem_;
  gk_fw_hid_link hid_{};
  gk_fw_device dev_{};
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

TEST(HidEngine, OpensStreamsAndStopsTheFirmwareOverReports) {
  auto pipe = std::make_shared<ReportPipe>();
  FirmwareThread firmware(pipe);
  std::vector<std::unique_ptr<gk::transport::ByteStream>> streams;
  streams.push_back(
      std::make_unique<gk::transport::HidStream>(pipe->host_end(), "hid://1209:0001/GK-HID-0001"));
  auto device = gk::device::Device::from_streams(std::move(streams), {}, false);
  ASSERT_NE(device, nullptr);
  const gk::device::Link *link = device->link(GK_SIDE_LEFT);
  ASSERT_NE(link, nullptr) << "the firmware says it is the left glove";
  EXPECT_STREQ(link->info().serial, "GK-HID-0001");
  EXPECT_EQ(link->info().unit_count, 18);
  EXPECT_EQ(link->info().sample_rate_hz, GK_FW_DEFAULT_RATE_HZ);

  // Every frame, on the engine's stream thread.
  struct Frames {
    std::mutex mutex;
    std::condition_variable arrived;
    std::vector<std::uint32_t> sequences;
    std::uint32_t full = 0;  // frames with all 18 units
  } frames;
  device->set_frame_callback(
      [](gk_device *, const gk_frame *f, void *payload) {
        auto &fr = *static_cast<Frames *>(payload);
        std::lock_guard lock(fr.mutex);
        fr.sequences.push_back(f->sequence);
        fr.full += f->unit_count == GK_UNITS_PER_SIDE;
        fr.arrived.notify_all();
      },
      &frames);
  device->start();
  {
    std::unique_lock lock(frames.mutex);
    ASSERT_TRUE(frames.arrived.wait_for(lock, 20s, [&] { return frames.sequences.size() >= 50; }))
        << "only " << frames.sequences.size() << " frames in 20 s";
  }
  device->stop();
  gk_stats stats{};
  stats.struct_size = sizeof stats;
  link->stats(stats);
  device.reset();  // closes the stream: the pipe's host end is released
  // stop() wrote CMD_STOP; let the firmware take it (a loop turn handles what it took before it
  // looks at the stop flag again).
  for (int i = 0; i < 5000 && pipe->out_pending() > 0; ++i) std::this_thread::sleep_for(1ms);
  firmware.join();

  const std::vector<std::uint32_t> &sequences = frames.sequences;
  for (std::size_t i = 1; i < sequences.size(); ++i) {
    EXPECT_EQ(sequences[i], sequences[i - 1] + 1) << "frame lost between " << i - 1 << " and " << i;
  }
  EXPECT_EQ(frames.full, sequences.size());
  EXPECT_EQ(stats.crc_errors, 0u);
  EXPECT_EQ(stats.framing_errors, 0u);
  EXPECT_EQ(stats.frames_lost, 0u);
  EXPECT_TRUE(pipe->host_closed());
  // The engine's commands reached the firmware's parser whole: GET_INFO, START, STOP at least,
  // none refused, no bad frame, no bad report.
  EXPECT_GE(firmware.device().stats.commands, 3u);
  EXPECT_EQ(firmware.device().stats.nacks, 0u);
  EXPECT_EQ(firmware.device().stats.rx_bad_frames, 0u);
  EXPECT_EQ(firmware.link().stats.out_bad_reports, 0u);
  EXPECT_EQ(firmware.device().streaming, 0) << "STOP arrived";
}

}  // namespace
