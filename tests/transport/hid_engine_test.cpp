// SPDX-License-Identifier: Apache-2.0
// hid:// through the real engine: the firmware's own application and HID link (firmware/app,
// compiled for the host) on a thread of its own at wall-clock pace, its reports carried by an
// in-process pipe to the SDK's HidStream, and that stream handed to the engine
// (gk::device::Device::from_streams): the engine's hello (CMD_GET_INFO), START, decoding and
// fusion of the firmware's frames, STOP, all over HID reports. Then hid:// reconnection: the
// report device goes away mid-stream (the pipe unplugged: read_report() fails as hidapi's
// hid_read() does when the hidraw node goes) and the glove is plugged back in (the stream's
// ReportDeviceOpener gets a new pipe to a freshly booted firmware), or never comes back.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "device/device.hpp"
#include "transport/hid_report_pipe.hpp"
#include "transport/hid_stream.hpp"
#include "util/clock.hpp"
#include "util/error.hpp"

extern "C" {
#include "app/device.h"
#include "app/hid_link.h"
#include "port/host/ram_flash.h"
#include "port/sim/mpu9250_model.h"
#include "support/thread_count.hpp"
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
      // One IN report per USB frame (1 ms) that has passed: the host polls the endpoint on its
      // own clock, so a loop turn that comes late (this thread descheduled on a loaded machine
      // or under a sanitizer) catches up, as a microcontroller that is never descheduled does
      // not need to; one report a turn would fall behind a raw stream (6 reports per frame).
      const std::uint64_t usb_frames_due = t_us / 1000 + 1;
      while (usb_frames_ < usb_frames_due) {
        ++usb_frames_;
        if (!gk_fw_hid_link_next_in_report(&hid_, report.data())) {
          usb_frames_ = usb_frames_due;  // nothing to send: the frames pass idle
          break;
        }
        if (!pipe_->push_in(report)) {
          // Unplugged, or the host closed its end: what the host wrote before closing (the
          // engine's STOP) still reaches the parser, as it would on a real link.
          while (auto out = pipe_->pop_out()) {
            gk_fw_hid_link_out_report(&hid_, &dev_, out->data(), out->size(), t_us, t_us);
          }
          return;
        }
      }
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
  std::uint64_t usb_frames_ = 0;  // loop thread only: USB frames accounted for so far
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
  device->set_frame_listener([&fr = frames](const gk::device::Frame &f) {
    std::lock_guard lock(fr.mutex);
    fr.sequences.push_back(f.sequence);
    fr.full += f.unit_count == GK_UNITS_PER_SIDE;
    fr.arrived.notify_all();
  });
  device->start();
  {
    std::unique_lock lock(frames.mutex);
    ASSERT_TRUE(frames.arrived.wait_for(lock, 20s, [&] { return frames.sequences.size() >= 50; }))
        << "only " << frames.sequences.size() << " frames in 20 s";
  }
  device->stop();
  gk::device::LinkStats stats = link->stats();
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

// ---- hid:// reconnection ------------------------------------------------------------------

constexpr const char *kUri = "hid://1209:0001/GK-HID-0001";
constexpr std::int64_t kSecondNs = 1'000'000'000;

double ms(std::int64_t ns) { return static_cast<double>(ns) * 1e-6; }

using gk::test::thread_count;

/// The USB port the glove is plugged into, as the stream's ReportDeviceOpener sees it: a pipe
/// while a glove is there, else the opener throws NOT_FOUND as open_hid()'s opener does.
class UsbPort {
 public:
  /// A glove (its pipe's device end) is plugged in; the next reopen attempt finds it.
  void plug(std::shared_ptr<ReportPipe> pipe) {
    std::lock_guard lock(mutex_);
    pipe_ = std::move(pipe);
  }
  /// The opener the stream is given; shares the port with the test.
  gk::transport::ReportDeviceOpener opener() {
    return [this]() -> std::unique_ptr<gk::transport::ReportDevice> {
      std::lock_guard lock(mutex_);
      if (!pipe_) {
        ++refusals_;
        changed_.notify_all();
        gk::util::raise(gk::util::Errc::not_found, "{}: the glove is not connected", kUri);
      }
      ++opens_;
      changed_.notify_all();
      return std::exchange(pipe_, nullptr)->host_end();
    };
  }
  /// Waits until the opener refused at least @p n times in all.
  bool wait_refusals(int n, std::chrono::seconds timeout) {
    std::unique_lock lock(mutex_);
    return changed_.wait_for(lock, timeout, [&] { return refusals_ >= n; });
  }
  int opens() const {
    std::lock_guard lock(mutex_);
    return opens_;
  }

 private:
  mutable std::mutex mutex_;
  std::condition_variable changed_;
  std::shared_ptr<ReportPipe> pipe_;  // plugged in, not yet opened
  int refusals_ = 0;
  int opens_ = 0;
};

/// What the link callback saw, in order, with the host time of each call.
struct LinkEvents {
  struct Event {
    gk_link_state state;
    std::string message;
    std::int64_t t_ns;
  };
  std::mutex mutex;
  std::condition_variable changed;
  std::vector<Event> events;

  static void callback(gk_device *, gk_side, gk_link_state state, const char *message,
                       void *payload) {
    auto &self = *static_cast<LinkEvents *>(payload);
    const std::int64_t t = gk::util::now_ns();
    std::lock_guard lock(self.mutex);
    self.events.push_back({state, message != nullptr ? message : "", t});
    self.changed.notify_all();
  }
  /// The first event of @p state at or after @p from (waits up to 5 s); its index, or -1.
  int wait_for(gk_link_state state, std::size_t from, Event &out) {
    std::unique_lock lock(mutex);
    std::size_t found = 0;
    const bool seen = changed.wait_for(lock, std::chrono::seconds(5), [&] {
      for (std::size_t i = from; i < events.size(); ++i) {
        if (events[i].state == state) {
          found = i;
          return true;
        }
      }
      return false;
    });
    if (!seen) return -1;
    out = events[found];
    return static_cast<int>(found);
  }
  std::size_t size() {
    std::lock_guard lock(mutex);
    return events.size();
  }
  std::string describe() {
    std::lock_guard lock(mutex);
    std::string s;
    for (const Event &e : events) s += std::to_string(static_cast<int>(e.state)) + "; ";
    return s;
  }
};

/// Frames of @p link after index @p after up to index @p until; the last one.
gk::device::Frame frames_until(const gk::device::Link &link, std::uint64_t after,
                               std::uint64_t until) {
  gk::device::Frame f;
  std::uint64_t last = after;
  while (last < until) {
    const gk::util::Result r = link.wait(last, 5 * kSecondNs, f);
    EXPECT_TRUE(r.ok()) << "waiting for frame " << last + 1 << " of " << until;
    if (!r) break;
    last = f.index;
  }
  return f;
}

class HidReconnect : public ::testing::Test {
 protected:
  // A sanitizer runtime starts its own helper thread at the first thread the process makes:
  // made here, before any baseline is counted.
  static void SetUpTestSuite() {
    std::thread([] {}).join();
  }
  void SetUp() override { threads_before_ = thread_count(); }

  /// The engine on a HidStream over @p pipe that reopens through @p port, streaming, frames up
  /// to index 20 read.
  std::unique_ptr<gk::device::Device> open_streaming(std::shared_ptr<ReportPipe> pipe,
                                                     UsbPort &port, LinkEvents &events) {
    auto stream = std::make_unique<gk::transport::HidStream>(pipe->host_end(), kUri, port.opener());
    gk::transport::Reopener reopen = stream->reopener();
    EXPECT_TRUE(reopen) << "a HidStream with an opener can come back";
    std::vector<std::unique_ptr<gk::transport::ByteStream>> streams;
    streams.push_back(std::move(stream));
    auto device = gk::device::Device::from_streams(std::move(streams), {reopen}, false);
    device->set_link_callback(LinkEvents::callback, &events);
    device->start();
    const gk::device::Link *link = device->link(GK_SIDE_LEFT);
    EXPECT_NE(link, nullptr);
    if (link != nullptr) frames_until(*link, 0, 20);
    return device;
  }

  /// Unplugs @p firmware's pipe (its loop ends) and waits for DISCONNECTED: the figure.
  std::int64_t unplug(FirmwareThread &firmware, LinkEvents &events) {
    const std::size_t from = events.size();
    const std::int64_t t0 = gk::util::now_ns();
    firmware.join();  // unplugs the pipe: the host's read_report() returns Disconnected
    LinkEvents::Event e;
    EXPECT_GE(events.wait_for(GK_LINK_STATE_DISCONNECTED, from, e), 0) << events.describe();
    // The link named once, by the engine, then the OS's reason.
    const std::size_t named = e.message.find(kUri);
    EXPECT_NE(named, std::string::npos) << e.message;
    EXPECT_EQ(e.message.find(kUri, named + 1), std::string::npos) << "named twice: " << e.message;
    EXPECT_NE(e.message.find("unplugged"), std::string::npos) << "the OS's reason: " << e.message;
    return e.t_ns - t0;
  }

  int threads_before_ = 0;
};

TEST_F(HidReconnect, UnpluggedAndPluggedBackResumesTheSameDevice) {
  UsbPort port;
  LinkEvents events;
  auto pipe = std::make_shared<ReportPipe>();
  FirmwareThread firmware(pipe);
  auto device = open_streaming(pipe, port, events);
  const gk::device::Link *link = device->link(GK_SIDE_LEFT);
  ASSERT_NE(link, nullptr);
  gk::device::Frame last;

  const std::int64_t latency_ns = unplug(firmware, events);
  EXPECT_EQ(link->link_state(), GK_LINK_STATE_DISCONNECTED);
  ASSERT_TRUE(link->latest(last).ok());
  gk::device::Frame f;
  EXPECT_EQ(link->wait(last.index, 2 * kSecondNs, f), gk::util::Errc::disconnected)
      << "a waiter learns of the lost link";
  EXPECT_TRUE(pipe->host_closed()) << "the dead interface is released at once";
  gk::device::LinkStats stats = link->stats();
  EXPECT_EQ(stats.disconnects, 1u);

  // Nothing plugged in: the engine keeps trying and says nothing new.
  const std::size_t down_events = events.size();
  ASSERT_TRUE(port.wait_refusals(3, std::chrono::seconds(5)));
  EXPECT_EQ(events.size(), down_events) << events.describe();
  EXPECT_EQ(link->link_state(), GK_LINK_STATE_DISCONNECTED);

  // The glove is plugged back in: it boots afresh behind a new report device.
  auto pipe2 = std::make_shared<ReportPipe>();
  FirmwareThread firmware2(pipe2);
  const std::int64_t t_back = gk::util::now_ns();
  port.plug(pipe2);
  LinkEvents::Event reconnecting, streaming;
  const int at_reconnecting =
      events.wait_for(GK_LINK_STATE_RECONNECTING, down_events, reconnecting);
  ASSERT_GE(at_reconnecting, 0) << events.describe();
  const int at_streaming = events.wait_for(GK_LINK_STATE_STREAMING,
                                           static_cast<std::size_t>(at_reconnecting), streaming);
  ASSERT_GT(at_streaming, at_reconnecting) << events.describe();
  EXPECT_NE(streaming.message.find("GK-HID-0001"), std::string::npos) << streaming.message;
  const gk::device::Frame resumed = frames_until(*link, last.index, last.index + 1);
  const std::int64_t t_frame = gk::util::now_ns();
  std::printf(
      "[figure] hid unplug to DISCONNECTED callback: %.3f ms; plugged back to STREAMING: %.1f ms "
      "(RECONNECTING to STREAMING, the hello and START over reports: %.1f ms), to the first "
      "frame: %.1f ms (reopen back-off %lld..%lld ms)\n",
      ms(latency_ns), ms(streaming.t_ns - t_back), ms(streaming.t_ns - reconnecting.t_ns),
      ms(t_frame - t_back), static_cast<long long>(gk::device::kReopenFirstDelayNs / 1'000'000),
      static_cast<long long>(gk::device::kReopenMaxDelayNs / 1'000'000));

  // The same device and link, the frame index counting on, every unit there.
  EXPECT_EQ(device->link(GK_SIDE_LEFT), link);
  EXPECT_EQ(link->link_state(), GK_LINK_STATE_STREAMING);
  EXPECT_GT(resumed.index, last.index);
  const gk::device::Frame later = frames_until(*link, resumed.index, resumed.index + 30);
  EXPECT_EQ(later.unit_count, GK_UNITS_PER_SIDE);
  EXPECT_EQ(link->reconnects(), 1u);
  EXPECT_EQ(port.opens(), 1);
  stats = link->stats();
  EXPECT_EQ(stats.disconnects, 1u);
  EXPECT_EQ(stats.crc_errors, 0u);

  device->stop();
  device.reset();
  EXPECT_TRUE(pipe2->host_closed());
  for (int i = 0; i < 5000 && pipe2->out_pending() > 0; ++i) std::this_thread::sleep_for(1ms);
  firmware2.join();
  // The freshly booted firmware was asked for its hello and started by the engine, then stopped.
  EXPECT_GE(firmware2.device().stats.commands, 3u);
  EXPECT_EQ(firmware2.device().stats.nacks, 0u);
  EXPECT_EQ(firmware2.device().streaming, 0) << "STOP arrived";
  EXPECT_EQ(thread_count(), threads_before_) << "a thread outlived its device";
}

TEST_F(HidReconnect, NoGloveComesBackAndCloseIsPrompt) {
  UsbPort port;
  LinkEvents events;
  auto pipe = std::make_shared<ReportPipe>();
  FirmwareThread firmware(pipe);
  auto device = open_streaming(pipe, port, events);
  const gk::device::Link *link = device->link(GK_SIDE_LEFT);
  ASSERT_NE(link, nullptr);
  const std::int64_t latency_ns = unplug(firmware, events);
  const std::size_t down_events = events.size();

  // It keeps trying: attempts at 20, 40, 80, 160 ms... after the loss, each refused.
  ASSERT_TRUE(port.wait_refusals(4, std::chrono::seconds(5)));
  EXPECT_EQ(link->link_state(), GK_LINK_STATE_DISCONNECTED);
  EXPECT_EQ(events.size(), down_events) << events.describe();
  EXPECT_EQ(port.opens(), 0);

  // Closing (what gk_device_close does: the engine destroyed) while it waits between attempts.
  const std::int64_t t0 = gk::util::now_ns();
  device.reset();
  const std::int64_t close_ns = gk::util::now_ns() - t0;
  std::printf(
      "[figure] hid unplug to DISCONNECTED callback: %.3f ms; close while reconnecting: %.3f ms\n",
      ms(latency_ns), ms(close_ns));
  EXPECT_EQ(thread_count(), threads_before_) << "the stream thread outlived its device";
}

}  // namespace
