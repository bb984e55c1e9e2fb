// SPDX-License-Identifier: Apache-2.0
#include "transport/gkrec.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <memory>
#include <mutex>
#include <random>
#include <thread>

#include "support/scratch_files.hpp"
#include "support/synthetic_recording.hpp"
#include "transport/replay_stream.hpp"

namespace {

using gk::transport::GkrecError;
using gk::transport::GkrecReader;

TEST(Gkrec, RoundTripsRecordsAndHeader) {
  const auto path = gk::test::temp_path("roundtrip.gkrec");
  ASSERT_TRUE(gk::test::write_recording(path, 25));
  GkrecReader reader;
  GkrecError error;
  ASSERT_TRUE(reader.open(path, error)) << error.message;
  EXPECT_EQ(reader.record_count(), 25u);
  ASSERT_EQ(reader.header().links.size(), 1u);
  EXPECT_EQ(reader.header().links[0].name, "test://glove");
  EXPECT_EQ(reader.header().links[0].hello,
            gk::test::encode_info(gk::test::make_info(GK_PROTO_SIDE_RIGHT)));
  GkrecReader::Record r;
  for (std::uint32_t i = 0; i < 25; ++i) {
    ASSERT_TRUE(reader.next(r));
    EXPECT_EQ(r.host_ns, 5'000'000'000LL + i * 10'000'000LL);
    const auto expected = gk::test::encode_raw(gk::test::make_raw(i));
    EXPECT_EQ(std::vector<std::uint8_t>(r.data.begin(), r.data.end()), expected);
  }
  EXPECT_FALSE(reader.next(r));
  EXPECT_TRUE(reader.error().message.empty());
  std::remove(path.c_str());
}

// A file cut at any byte is refused at open, with the offset where the damage starts, except at
// a record boundary, where it is a shorter but valid recording.
TEST(Gkrec, TruncationAnywhereIsReportedWithItsOffset) {
  const auto path = gk::test::temp_path("trunc.gkrec");
  ASSERT_TRUE(gk::test::write_recording(path, 3));
  const auto whole = gk::test::read_file(path);
  const auto cut_path = gk::test::temp_path("cut.gkrec");
  int refused = 0, accepted = 0;
  for (std::size_t len = 0; len < whole.size(); ++len) {
    gk::test::write_file(cut_path, {whole.begin(), whole.begin() + static_cast<long>(len)});
    GkrecReader reader;
    GkrecError error;
    if (reader.open(cut_path, error)) {
      ++accepted;
      EXPECT_LT(reader.record_count(), 3u);
    } else {
      ++refused;
      EXPECT_LE(error.offset, len) << error.message;
      EXPECT_NE(error.message.find("byte offset"), std::string::npos) << error.message;
      EXPECT_NE(error.message.find(cut_path), std::string::npos) << error.message;
    }
  }
  EXPECT_EQ(accepted, 3);  // cut exactly after the header, after record 1, after record 2
  EXPECT_GT(refused, 100);
  std::remove(path.c_str());
  std::remove(cut_path.c_str());
}

TEST(Gkrec, AFlippedBitAnywhereIsCaught) {
  const auto path = gk::test::temp_path("flip.gkrec");
  ASSERT_TRUE(gk::test::write_recording(path, 2));
  const auto whole = gk::test::read_file(path);
  const auto bad_path = gk::test::temp_path("flipped.gkrec");
  for (std::size_t at = 0; at < whole.size(); ++at) {
    auto bytes = whole;
    bytes[at] ^= 0x10;
    gk::test::write_file(bad_path, bytes);
    GkrecReader reader;
    GkrecError error;
    EXPECT_FALSE(reader.open(bad_path, error)) << "flip at " << at << " went unnoticed";
    EXPECT_LE(error.offset, at + 4) << error.message;
  }
  std::remove(path.c_str());
  std::remove(bad_path.c_str());
}

namespace version_rule {

void put32(std::vector<std::uint8_t> &b, std::size_t at, std::uint32_t v) {
  for (int i = 0; i < 4; ++i)
    b[at + static_cast<std::size_t>(i)] = static_cast<std::uint8_t>(v >> (8 * i));
}

std::size_t header_size(const std::vector<std::uint8_t> &b) {
  return b[12] | b[13] << 8 | b[14] << 16 | static_cast<std::size_t>(b[15]) << 24;
}

/// @p b with version @p major.@p minor and the kind of its first record set to @p kind, CRCs
/// made again (so that only the version rule decides).
std::vector<std::uint8_t> variant(std::vector<std::uint8_t> b, std::uint8_t major,
                                  std::uint8_t minor, std::uint8_t kind) {
  const std::size_t h = header_size(b);
  b[8] = major;
  b[9] = minor;
  put32(b, h - 4, gk_proto_crc32c(0, b.data(), h - 4));
  b[h + 1] = kind;
  const std::size_t len = b[h + 2] | b[h + 3] << 8;
  std::uint32_t crc = gk_proto_crc32c(0, b.data() + h, 12);
  crc = gk_proto_crc32c(crc, b.data() + h + 16, len);
  put32(b, h + 12, crc);
  return b;
}

}  // namespace version_rule

// docs/recording.md "Versions": another major version is refused naming it; a newer minor
// version is read, its unknown record kinds skipped; in a known version an unknown kind is
// damage; a version 1.0 file has no calibration records (kind 1 is unknown there).
TEST(Gkrec, VersionRule) {
  using version_rule::variant;
  const auto path = gk::test::temp_path("version.gkrec");
  ASSERT_TRUE(gk::test::write_recording(path, 3));
  const auto good = gk::test::read_file(path);
  EXPECT_EQ(good[8], gk::transport::kGkrecFormatMajor);
  EXPECT_EQ(good[9], gk::transport::kGkrecFormatMinor);
  const auto try_open = [&](const std::vector<std::uint8_t> &bytes, GkrecError &error,
                            std::uint64_t *records = nullptr, std::uint64_t *skipped = nullptr) {
    gk::test::write_file(path, bytes);
    GkrecReader reader;
    const bool ok = reader.open(path, error);
    if (ok && records != nullptr) *records = reader.record_count();
    if (ok && skipped != nullptr) *skipped = reader.skipped_records();
    return ok;
  };
  GkrecError error;
  std::uint64_t records = 0, skipped = 0;
  // A newer major version: refused, with both numbers.
  EXPECT_FALSE(try_open(variant(good, 2, 0, 0), error));
  EXPECT_EQ(error.offset, 8u);
  EXPECT_NE(error.message.find("format version 2.0"), std::string::npos) << error.message;
  // A newer minor version with a record of a kind added since: read, that record skipped.
  ASSERT_TRUE(try_open(variant(good, 1, 9, 7), error, &records, &skipped)) << error.message;
  EXPECT_EQ(records, 2u);
  EXPECT_EQ(skipped, 1u);
  // The same kind in a version this library knows: damage, at the record's offset.
  EXPECT_FALSE(try_open(variant(good, 1, 1, 7), error));
  EXPECT_EQ(error.offset, version_rule::header_size(good));
  EXPECT_NE(error.message.find("unknown record kind 7"), std::string::npos) << error.message;
  // A version 1.0 file (GloveKit before 0.8): read; a calibration record there is damage.
  ASSERT_TRUE(try_open(variant(good, 1, 0, 0), error, &records)) << error.message;
  EXPECT_EQ(records, 3u);
  EXPECT_FALSE(try_open(variant(good, 1, 0, 1), error));
  EXPECT_NE(error.message.find("unknown record kind 1 in a version 1.0 file"), std::string::npos)
      << error.message;
  std::remove(path.c_str());
}

TEST(Gkrec, RefusesForeignFilesClearly) {
  const auto path = gk::test::temp_path("foreign.gkrec");
  gk::test::write_file(path, std::vector<std::uint8_t>(64, 'x'));
  GkrecReader reader;
  GkrecError error;
  EXPECT_FALSE(reader.open(path, error));
  EXPECT_NE(error.message.find("not a .gkrec file"), std::string::npos);
  GkrecReader missing;
  EXPECT_FALSE(missing.open(path + ".absent", error));
  EXPECT_NE(error.message.find("cannot open"), std::string::npos);
  std::remove(path.c_str());
}

TEST(ReplayStream, DeliversHelloThenRecordedBytesFast) {
  const auto path = gk::test::temp_path("replay.gkrec");
  ASSERT_TRUE(gk::test::write_recording(path, 4));
  GkrecError error;
  auto stream = gk::transport::ReplayStream::open(path, 0, false, 0, error);
  ASSERT_TRUE(stream) << error.message;
  std::vector<std::uint8_t> got;
  std::uint8_t buf[100];
  for (;;) {
    auto r = stream->read(buf, std::chrono::milliseconds(10));
    if (r.status != gk::transport::IoStatus::Ok) {
      EXPECT_EQ(r.status, gk::transport::IoStatus::EndOfStream);
      break;
    }
    got.insert(got.end(), buf, buf + r.bytes);
  }
  auto expected = gk::test::encode_info(gk::test::make_info(GK_PROTO_SIDE_RIGHT));
  for (std::uint32_t i = 0; i < 4; ++i) {
    const auto f = gk::test::encode_raw(gk::test::make_raw(i));
    expected.insert(expected.end(), f.begin(), f.end());
  }
  EXPECT_EQ(got, expected);
  std::remove(path.c_str());
}

// Two reader threads, each with its own records, hand them out in file order whatever the
// scheduling (random pauses in each thread), and a closed link never holds the others up.
TEST(ReplayTurns, LinksTakeTurnsInFileOrder) {
  const std::vector<std::uint8_t> order = {0, 1, 1, 0, 1, 0, 0, 1, 1, 1, 0, 0, 1, 0};
  gk::transport::ReplayTurns turns(order);
  std::mutex log_mutex;
  std::vector<std::uint8_t> log;
  const auto reader = [&](std::uint8_t link, unsigned seed) {
    std::mt19937 rng(seed);
    for (std::uint64_t i = 0; i < order.size(); ++i) {
      if (order[i] != link) continue;
      while (!turns.acquire(link, i, std::chrono::milliseconds(5))) {
      }
      std::this_thread::sleep_for(std::chrono::microseconds(rng() % 2000));
      {
        std::lock_guard lock(log_mutex);
        log.push_back(link);
      }
      turns.release(link);
    }
  };
  std::thread a(reader, std::uint8_t{0}, 1u), b(reader, std::uint8_t{1}, 2u);
  a.join();
  b.join();
  EXPECT_EQ(log, order);

  gk::transport::ReplayTurns closing({1, 1, 0, 1, 0});
  closing.close(1);
  EXPECT_TRUE(closing.acquire(0, 2, std::chrono::milliseconds(100)));
  EXPECT_FALSE(closing.acquire(1, 3, std::chrono::milliseconds(1)));  // closed: no more turns
  closing.release(0);
  EXPECT_TRUE(closing.acquire(0, 4, std::chrono::milliseconds(100)));
  // Not due yet: record 2 of link 0 is out of turn before records 0 and 1 of an open link 1.
  gk::transport::ReplayTurns waiting({1, 0});
  EXPECT_FALSE(waiting.acquire(0, 1, std::chrono::milliseconds(20)));
}

// Issue 18 item 5: a FIFO as recording (replay://FIFO, glovekit export FIFO) blocked in fopen()
// forever. The reader now refuses it at once, naming the file and what it is.
TEST(Gkrec, FifoAndDevicesAreRefusedWithoutBlocking) {
  gk::test::ScratchDir dir("gkrec_fifo");
  const auto fifo = gk::test::make_fifo(dir / "take.gkrec");
  GkrecReader reader;
  GkrecError error;
  bool opened = true;
  ASSERT_TRUE(gk::test::finishes_within(fifo, [&] { opened = reader.open(fifo, error); }))
      << "GkrecReader::open blocked on a FIFO";
  EXPECT_FALSE(opened);
  EXPECT_NE(error.message.find("is a FIFO (named pipe), not a regular file"), std::string::npos)
      << error.message;
  GkrecReader zero;
  EXPECT_FALSE(zero.open("/dev/zero", error));
  EXPECT_NE(error.message.find("/dev/zero: is a character device"), std::string::npos)
      << error.message;
  GkrecReader directory;
  EXPECT_FALSE(directory.open(dir.path().string(), error));
  EXPECT_NE(error.message.find("is a directory"), std::string::npos) << error.message;
  std::unique_ptr<gk::transport::ReplayStream> stream;
  ASSERT_TRUE(gk::test::finishes_within(fifo, [&] {
    stream = gk::transport::ReplayStream::open(fifo.string(), 0, false, 0, error);
  })) << "replay:// blocked on a FIFO";
  EXPECT_EQ(stream, nullptr);
  EXPECT_NE(error.message.find("is a FIFO"), std::string::npos) << error.message;
}

// The recording is written to a new temporary name and renamed into place by close(): a symlink
// planted at "<path>.tmp" is never followed, and the file appears whole.
TEST(Gkrec, WriterUsesTheOneWriter) {
  gk::test::ScratchDir dir("gkrec_writer");
  const auto path = (dir / "take.gkrec").string();
  const auto victim = dir / "victim";
  gk::test::write_file(victim.string(), {'v'});
  std::filesystem::create_symlink(victim, path + ".tmp");
  gk::transport::GkrecHeader header;
  header.links.push_back({"test://glove", {}});
  gk::transport::GkrecWriter writer;
  std::string error;
  ASSERT_TRUE(writer.open(path, header, error)) << error;
  const auto bytes = gk::test::encode_raw(gk::test::make_raw(1));
  ASSERT_TRUE(writer.write(0, 1, bytes));
  EXPECT_FALSE(std::filesystem::exists(path)) << "in place only once closed";
  ASSERT_TRUE(writer.close()) << writer.error();
  EXPECT_EQ(gk::test::read_file(victim.string()), std::vector<std::uint8_t>{'v'});
  GkrecReader reader;
  GkrecError read_error;
  ASSERT_TRUE(reader.open(path, read_error)) << read_error.message;
  EXPECT_EQ(reader.record_count(), 1u);
}

}  // namespace
