// SPDX-License-Identifier: Apache-2.0
// The glove's own copy of its calibration over a real link (device/device_copy.hpp): against
// the simulator's sim:// stream, whose SimGlove answers CMD_READ_CALIB / CMD_WRITE_CALIB as the
// firmware does, before start (the caller reads the link) and while streaming (the stream
// thread hands the replies over); NACKs with their reason; a recording (replay://) that is
// never asked; a glove that never answers, which costs one command and its retry.
#include "device/device_copy.hpp"

#include <gtest/gtest.h>
#include <stdlib.h>

#include <atomic>
#include <chrono>
#include <random>
#include <thread>

#include "device/device.hpp"
#include "protocol/gk_sensor_units.h"
#include "quiet_owner.hpp"
#include "sim/sim_stream.hpp"
#include "store/calibration_blob.hpp"
#include "store/test_records.hpp"
#include "transport/gkrec.hpp"
#include "transport/replay_stream.hpp"

namespace gk::device {
namespace {

using Bytes = std::vector<std::uint8_t>;

// Short waits for the tests that expect no reply; the simulator answers within microseconds.
const DeviceCopyParams kShort{30'000'000, 60'000'000, 1};

class DeviceCopy : public ::testing::Test {
 protected:
  void SetUp() override {
    // Device::open loads stored calibrations: never from the user's ~/.config.
    ASSERT_EQ(::setenv("GLOVEKIT_CONFIG_DIR", scratch_.path().c_str(), 1), 0);
  }
  void open(const std::string &uri = "sim://?side=left&realtime=0&factory=0") {
    device_ = Device::open(uri);
    link_ = device_->link(GK_SIDE_LEFT);
    ASSERT_NE(link_, nullptr);
  }
  store::CalibrationRecord record_of_link(std::uint64_t seed) const {
    return store::test::make_record(seed, link_->info().serial, skeleton::Side::Left);
  }
  static Bytes blob_of(const store::CalibrationRecord &r) {
    store::BlobError error;
    std::optional<Bytes> b = store::encode_blob(r, error);
    EXPECT_TRUE(b.has_value()) << error.message;
    return b.value_or(Bytes{});
  }
  // What reading @p r back must give: the record as the blob holds it (float32 values).
  static store::CalibrationRecord as_stored(const store::CalibrationRecord &r) {
    store::BlobError error;
    std::optional<store::CalibrationRecord> back = store::decode_blob(blob_of(r), error);
    EXPECT_TRUE(back.has_value()) << error.message;
    return back.value_or(store::CalibrationRecord{});
  }
  void expect_reads_back(const store::CalibrationRecord &r) {
    const DeviceCopyResult read = read_device_copy(*link_, DeviceCopyParams{});
    ASSERT_EQ(read.status, DeviceCopyStatus::Ok) << read.message;
    ASSERT_TRUE(read.record.has_value());
    EXPECT_TRUE(store::bit_identical(*read.record, as_stored(r)));
    Bytes raw;
    ASSERT_TRUE(read_device_blob(*link_, raw).ok());
    EXPECT_EQ(raw, blob_of(r));
  }

  store::test::ScratchDir scratch_;
  std::unique_ptr<Device> device_;
  Link *link_ = nullptr;
};

TEST_F(DeviceCopy, WriteThenReadBackBeforeStart) {
  open();
  EXPECT_TRUE(link_->answers_commands());
  EXPECT_FALSE(link_->calibration_blob_stored());
  const store::CalibrationRecord r = record_of_link(4);  // with a pose
  const DeviceCopyResult w = write_device_copy(*link_, r, DeviceCopyParams{});
  ASSERT_EQ(w.status, DeviceCopyStatus::Ok) << w.message;
  EXPECT_EQ(w.bytes, blob_of(r).size());
  EXPECT_GT(w.bytes, 3 * GK_PROTO_CALIB_CHUNK_MAX);  // several chunks
  EXPECT_TRUE(link_->calibration_blob_stored());
  expect_reads_back(r);
  // The simple forms say the same.
  std::string why = "untouched";
  const std::optional<store::CalibrationRecord> back = read_device_copy(*link_, why);
  ASSERT_TRUE(back.has_value()) << why;
  EXPECT_TRUE(why.empty());
  const store::CalibrationRecord r2 = record_of_link(7);
  EXPECT_TRUE(write_device_copy(*link_, r2, why)) << why;
  expect_reads_back(r2);
}

TEST_F(DeviceCopy, WriteThenReadBackWhileStreaming) {
  open("sim://?side=left&realtime=1&factory=0");
  device_->start();
  Frame frame;
  ASSERT_TRUE(link_->wait(0, 2'000'000'000, frame).ok());
  const std::uint64_t before = frame.index;
  const store::CalibrationRecord r = record_of_link(2);
  const DeviceCopyResult w = write_device_copy(*link_, r, DeviceCopyParams{});
  ASSERT_EQ(w.status, DeviceCopyStatus::Ok) << w.message;
  expect_reads_back(r);
  // Frames kept coming through the same thread that delivered the replies.
  ASSERT_TRUE(link_->wait(before, 2'000'000'000, frame).ok());
  EXPECT_GT(frame.index, before);
  device_->stop();
  // And after the stream thread has gone, the caller reads the link again.
  expect_reads_back(r);
}

TEST_F(DeviceCopy, TwoThreadsReadTheCopyAtOnceWhileStreaming) {
  open("sim://?side=left&realtime=1&factory=0");
  const store::CalibrationRecord r = record_of_link(3);
  ASSERT_EQ(write_device_copy(*link_, r, DeviceCopyParams{}).status, DeviceCopyStatus::Ok);
  device_->start();
  // A read is a command per chunk. Two threads' commands share the link's command slot: one at
  // a time, each reply (matched by token) to the command that asked for it, so both read the
  // whole copy every time.
  const Bytes expected = blob_of(r);
  std::atomic<int> good{0};
  const auto reader = [&] {
    for (int i = 0; i < 3; ++i) {
      Bytes raw;
      if (read_device_blob(*link_, raw).ok() && raw == expected) ++good;
    }
  };
  std::thread other(reader);
  reader();
  other.join();
  EXPECT_EQ(good.load(), 6);
  device_->stop();
}

TEST_F(DeviceCopy, NackStopsTheTransferAndTheStoredCopyStays) {
  open();
  const store::CalibrationRecord r = record_of_link(6);
  ASSERT_TRUE(write_device_copy(*link_, r, DeviceCopyParams{}).ok());
  // Longer than the glove's 4096 bytes: the first chunk is refused, nothing else is sent.
  const Bytes big(sim::kCalibCapacityBytes + 1, 0xA5);
  const DeviceCopyResult w = write_device_blob(*link_, big);
  EXPECT_EQ(w.status, DeviceCopyStatus::Refused);
  EXPECT_NE(w.message.find("OUT_OF_RANGE"), std::string::npos) << w.message;
  EXPECT_NE(w.message.find("at offset 0 of 4097"), std::string::npos) << w.message;
  EXPECT_NE(w.message.find(link_->describe()), std::string::npos) << w.message;
  expect_reads_back(r);
  EXPECT_EQ(nack_reason_text(GK_PROTO_NACK_CALIB_INVALID),
            "CALIB_INVALID (the committed blob failed the device's checks)");
  EXPECT_EQ(nack_reason_text(200), "reason 200 (unknown to this library)");
}

TEST_F(DeviceCopy, AnUnusableCopyIsRefusedWithItsReason) {
  open();
  // The glove stores opaque bytes; the SDK refuses what they are not.
  Bytes garbage(300);
  std::mt19937 rng(5);
  for (auto &b : garbage) b = static_cast<std::uint8_t>(rng());
  ASSERT_TRUE(write_device_blob(*link_, garbage).ok());
  DeviceCopyResult read = read_device_copy(*link_, DeviceCopyParams{});
  EXPECT_EQ(read.status, DeviceCopyStatus::InvalidBlob);
  ASSERT_TRUE(read.blob_error.has_value());
  EXPECT_EQ(read.blob_error->code, store::BlobErrorCode::BadMagic);
  EXPECT_NE(read.message.find("not usable"), std::string::npos) << read.message;
  std::string why;
  EXPECT_FALSE(read_device_copy(*link_, why).has_value());
  EXPECT_NE(why.find("not a GloveKit calibration blob"), std::string::npos) << why;

  // A valid blob of another glove (a copy moved by hand): OtherDevice.
  ASSERT_TRUE(write_device_blob(*link_, blob_of(store::test::make_record(3, "GK-OTHER"))).ok());
  read = read_device_copy(*link_, DeviceCopyParams{});
  EXPECT_EQ(read.status, DeviceCopyStatus::InvalidBlob);
  ASSERT_TRUE(read.blob_error.has_value());
  EXPECT_EQ(read.blob_error->code, store::BlobErrorCode::OtherDevice);
  EXPECT_NE(read.message.find("\"GK-OTHER\""), std::string::npos) << read.message;
}

TEST_F(DeviceCopy, ARecordOfAnotherGloveIsNotWritten) {
  open();
  const DeviceCopyResult w =
      write_device_copy(*link_, store::test::make_record(1, "GK-OTHER"), DeviceCopyParams{});
  EXPECT_EQ(w.status, DeviceCopyStatus::InvalidRecord);
  EXPECT_NE(w.message.find("not of this left glove"), std::string::npos) << w.message;
  store::CalibrationRecord bad = record_of_link(1);
  bad.created_utc = "yesterday";
  const DeviceCopyResult w2 = write_device_copy(*link_, bad, DeviceCopyParams{});
  EXPECT_EQ(w2.status, DeviceCopyStatus::InvalidRecord);
  ASSERT_TRUE(w2.blob_error.has_value());
  EXPECT_EQ(w2.blob_error->code, store::BlobErrorCode::Invalid);
  EXPECT_FALSE(link_->calibration_blob_stored());
}

TEST_F(DeviceCopy, NothingStoredIsNoErrorAndClearRetiresTheCopy) {
  open();
  DeviceCopyResult read = read_device_copy(*link_, DeviceCopyParams{});
  EXPECT_EQ(read.status, DeviceCopyStatus::NoneStored);
  EXPECT_TRUE(read.message.empty());
  std::string why = "untouched";
  EXPECT_FALSE(read_device_copy(*link_, why).has_value());
  EXPECT_TRUE(why.empty()) << why;
  EXPECT_TRUE(clear_device_copy(*link_).ok());  // nothing to clear

  ASSERT_TRUE(write_device_copy(*link_, record_of_link(8), DeviceCopyParams{}).ok());
  const DeviceCopyResult cleared = clear_device_copy(*link_);
  ASSERT_EQ(cleared.status, DeviceCopyStatus::Ok) << cleared.message;
  EXPECT_FALSE(link_->calibration_blob_stored());
  EXPECT_EQ(read_device_copy(*link_, DeviceCopyParams{}).status, DeviceCopyStatus::NoneStored);
}

class CountingStream final : public transport::ByteStream {
 public:
  explicit CountingStream(std::unique_ptr<transport::ByteStream> inner)
      : inner_(std::move(inner)) {}
  transport::IoResult read(std::span<std::uint8_t> buffer,
                           std::chrono::nanoseconds timeout) override {
    return inner_->read(buffer, timeout);
  }
  transport::IoResult write(std::span<const std::uint8_t> bytes) override {
    writes->fetch_add(1);
    return inner_->write(bytes);
  }
  void close() override { inner_->close(); }
  std::string describe() const override { return inner_->describe(); }
  bool answers_commands() const override { return inner_->answers_commands(); }
  std::shared_ptr<std::atomic<int>> writes = std::make_shared<std::atomic<int>>(0);

 private:
  std::unique_ptr<transport::ByteStream> inner_;
};

// A glove that says hello (with a stored blob and 4 KiB of storage) and then never answers.
class SilentStream final : public transport::ByteStream {
 public:
  explicit SilentStream(const std::string &serial) {
    gk_proto_packet p{};
    p.type = GK_PROTO_PKT_DEVICE_INFO;
    gk_proto_device_info &d = p.body.device_info;
    d.protocol_major = GK_PROTO_VERSION_MAJOR;
    std::snprintf(d.serial, sizeof d.serial, "%s", serial.c_str());
    d.side = GK_PROTO_SIDE_LEFT;
    d.flags = GK_PROTO_INFO_CALIB_STORED;
    d.unit_count = GK_PROTO_MAX_UNITS;
    d.sample_rate_hz = 100;
    d.max_sample_rate_hz = 1000;
    d.gyro_range_dps = 2000;
    d.accel_range_g = 16;
    d.mag_range_uT = 4912;
    d.gyro_scale_ndps_per_lsb = GK_SU_GYRO_NDPS_PER_LSB_FS3;  // the scales of those ranges: a
    d.accel_scale_ng_per_lsb = GK_SU_ACCEL_NG_PER_LSB_FS3;    // hello with others is refused
    d.mag_scale_nuT_per_lsb = GK_SU_MAG_NUT_PER_LSB;
    d.calib_capacity_bytes = 4096;
    for (std::uint8_t u = 0; u < GK_PROTO_MAX_UNITS; ++u) d.units[u].segment = u;
    hello_.resize(GK_PROTO_MAX_FRAME_BYTES);
    std::size_t n = 0;
    EXPECT_EQ(gk_proto_encode(hello_.data(), hello_.size(), &n, &p), GK_PROTO_OK);
    hello_.resize(n);
  }
  transport::IoResult read(std::span<std::uint8_t> buffer,
                           std::chrono::nanoseconds timeout) override {
    if (!hello_sent_) {
      hello_sent_ = true;
      std::copy(hello_.begin(), hello_.end(), buffer.begin());
      return {transport::IoStatus::Ok, hello_.size()};
    }
    std::this_thread::sleep_for(std::min(timeout, std::chrono::nanoseconds(2'000'000)));
    return {transport::IoStatus::Timeout, 0};
  }
  transport::IoResult write(std::span<const std::uint8_t> bytes) override {
    return {transport::IoStatus::Ok, bytes.size()};
  }
  void close() override {}
  std::string describe() const override { return "silent://"; }

 private:
  Bytes hello_;
  bool hello_sent_ = false;
};

TEST_F(DeviceCopy, ARecordingIsNeverAsked) {
  open();  // a Device for the extra link to belong to
  // A recording whose hello says a blob is stored: only answers_commands() keeps it unasked.
  sim::SimGlove glove(sim::SimConfig{}, skeleton::Side::Left);
  Bytes hello(sim::kMaxFrameBytes);
  hello.resize(glove.encode_device_info(0, hello));
  gk_proto_decoder decoder;
  gk_proto_decoder_init(&decoder);
  gk_proto_packet info{};
  const std::uint8_t *p = hello.data();
  std::size_t n = hello.size();
  ASSERT_EQ(gk_proto_decoder_next(&decoder, &p, &n, &info), 1);
  info.body.device_info.flags |= GK_PROTO_INFO_CALIB_STORED;
  hello.resize(GK_PROTO_MAX_FRAME_BYTES);
  ASSERT_EQ(gk_proto_encode(hello.data(), hello.size(), &n, &info), GK_PROTO_OK);
  hello.resize(n);
  const std::string path = (scratch_.path() / "hello.gkrec").string();
  transport::GkrecWriter writer;
  std::string error;
  ASSERT_TRUE(writer.open(path, {0, {{"sim://?side=left", hello}}}, error)) << error;
  ASSERT_TRUE(writer.close()) << writer.error();
  transport::GkrecError gkrec_error;
  auto replay = transport::ReplayStream::open(path, 0, false, 0, gkrec_error);
  ASSERT_NE(replay, nullptr) << gkrec_error.message;
  EXPECT_FALSE(replay->answers_commands());
  auto counting = std::make_unique<CountingStream>(std::move(replay));
  const auto writes = counting->writes;
  QuietOwner owner;
  Link link(owner, owner.poses, 9, std::move(counting));
  link.handshake();
  EXPECT_EQ(writes->load(), 1);  // the GET_INFO of the hello
  EXPECT_TRUE(link.calibration_blob_stored());
  EXPECT_FALSE(link.answers_commands());

  EXPECT_EQ(read_device_copy(link, kShort).status, DeviceCopyStatus::NotAsked);
  std::string why = "untouched";
  EXPECT_FALSE(read_device_copy(link, why).has_value());
  EXPECT_TRUE(why.empty()) << why;
  const store::CalibrationRecord r =
      store::test::make_record(1, link.info().serial, skeleton::Side::Left);
  EXPECT_EQ(write_device_copy(link, r, kShort).status, DeviceCopyStatus::NotAsked);
  EXPECT_FALSE(write_device_copy(link, r, why));
  EXPECT_NE(why.find("a recording cannot store a calibration"), std::string::npos) << why;
  EXPECT_EQ(clear_device_copy(link, kShort).status, DeviceCopyStatus::NotAsked);
  gk_proto_packet command{};
  command.type = GK_PROTO_PKT_CMD_READ_CALIB;
  gk_proto_packet reply{};
  EXPECT_EQ(link.command(command, 1'000'000, reply, why), CommandOutcome::Failed);
  EXPECT_EQ(writes->load(), 1) << "nothing was sent to the recording";
}

TEST_F(DeviceCopy, ASilentGloveCostsOneCommandAndItsRetry) {
  open();
  auto counting = std::make_unique<CountingStream>(std::make_unique<SilentStream>("GK-SILENT"));
  const auto writes = counting->writes;
  QuietOwner owner;
  Link link(owner, owner.poses, 9, std::move(counting));
  link.handshake();
  ASSERT_EQ(writes->load(), 1);
  const DeviceCopyResult read = read_device_copy(link, kShort);
  EXPECT_EQ(read.status, DeviceCopyStatus::Timeout);
  EXPECT_NE(read.message.find("no reply to CMD_READ_CALIB within 30 ms"), std::string::npos)
      << read.message;
  EXPECT_NE(read.message.find("2 tries"), std::string::npos) << read.message;
  EXPECT_EQ(writes->load(), 3);
  // A 14-chunk write stops at its first chunk.
  const DeviceCopyResult w = write_device_copy(
      link, store::test::make_record(2, "GK-SILENT", skeleton::Side::Left), kShort);
  EXPECT_EQ(w.status, DeviceCopyStatus::Timeout);
  EXPECT_EQ(writes->load(), 5);
  EXPECT_TRUE(link.calibration_blob_stored()) << "a failed write changes nothing known";
}

}  // namespace
}  // namespace gk::device
