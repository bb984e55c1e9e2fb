// SPDX-License-Identifier: Apache-2.0
// The fault-injecting stream on its own: deterministic from its seed, each fault of the size and
// rate asked for, only inside its active range, delays that hold bytes back without losing them,
// and refused configurations.
#include "transport/fault_stream.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <bit>
#include <cmath>
#include <cstdio>
#include <thread>
#include <vector>

#include "util/error.hpp"

namespace {

using gk::transport::ByteStream;
using gk::transport::FaultConfig;
using gk::transport::FaultCounts;
using gk::transport::FaultStream;
using gk::transport::IoResult;
using gk::transport::IoStatus;
using namespace std::chrono_literals;

/// A finite stream of known bytes, handed out in reads of at most 1000.
class MemoryStream final : public ByteStream {
 public:
  explicit MemoryStream(std::vector<std::uint8_t> bytes) : bytes_(std::move(bytes)) {}
  IoResult read(std::span<std::uint8_t> buffer, std::chrono::nanoseconds) override {
    if (closed_) return {IoStatus::Closed, 0};
    if (pos_ == bytes_.size()) return {IoStatus::EndOfStream, 0};
    const std::size_t n = std::min({buffer.size(), bytes_.size() - pos_, std::size_t{1000}});
    std::copy_n(bytes_.begin() + static_cast<std::ptrdiff_t>(pos_), n, buffer.begin());
    pos_ += n;
    return {IoStatus::Ok, n};
  }
  IoResult write(std::span<const std::uint8_t> bytes) override {
    written_ += bytes.size();
    return {IoStatus::Ok, bytes.size()};
  }
  void close() override { closed_ = true; }
  std::string describe() const override { return "memory://"; }
  std::size_t written() const { return written_; }

 private:
  std::vector<std::uint8_t> bytes_;
  std::size_t pos_ = 0;
  std::size_t written_ = 0;
  std::atomic<bool> closed_{false};
};

std::vector<std::uint8_t> pattern(std::size_t n) {
  std::vector<std::uint8_t> v(n);
  for (std::size_t i = 0; i < n; ++i) v[i] = static_cast<std::uint8_t>((i * 37u + 11u) & 0xFFu);
  return v;
}

/// Everything the stream gives until its end.
std::vector<std::uint8_t> drain(FaultStream &s) {
  std::vector<std::uint8_t> out;
  std::uint8_t buffer[512];
  for (;;) {
    const IoResult r = s.read(buffer, 1s);
    if (r.status == IoStatus::Ok) {
      out.insert(out.end(), buffer, buffer + r.bytes);
    } else if (r.status != IoStatus::Timeout) {
      EXPECT_EQ(r.status, IoStatus::EndOfStream);
      return out;
    }
  }
}

std::vector<std::uint8_t> run(const std::vector<std::uint8_t> &in, const FaultConfig &config,
                              FaultCounts *counts = nullptr) {
  FaultStream s(std::make_unique<MemoryStream>(in), config);
  std::vector<std::uint8_t> out = drain(s);
  if (counts != nullptr) *counts = s.counts();
  return out;
}

TEST(FaultStream, WithoutFaultsEveryBytePassesUnchanged) {
  const auto in = pattern(50'000);
  FaultCounts c;
  EXPECT_EQ(run(in, FaultConfig{}, &c), in);
  EXPECT_EQ(c.bytes_in, in.size());
  EXPECT_EQ(c.bytes_out, in.size());
  EXPECT_EQ(c.dropped + c.corrupted + c.duplicated + c.delays, 0u);
}

TEST(FaultStream, TheSameSeedGivesTheSameFaults) {
  const auto in = pattern(50'000);
  FaultConfig config;
  config.seed = 42;
  config.drop_rate = 0.01;
  config.corrupt_rate = 0.01;
  config.duplicate_rate = 0.01;
  const auto a = run(in, config);
  const auto b = run(in, config);
  EXPECT_EQ(a, b);
  config.seed = 43;
  EXPECT_NE(run(in, config), a);
}

TEST(FaultStream, CorruptionFlipsOneBitAtTheRateAsked) {
  const auto in = pattern(200'000);
  FaultConfig config;
  config.seed = 7;
  config.corrupt_rate = 0.01;
  FaultCounts c;
  const auto out = run(in, config, &c);
  ASSERT_EQ(out.size(), in.size());
  std::uint64_t differing = 0;
  for (std::size_t i = 0; i < in.size(); ++i) {
    if (out[i] == in[i]) continue;
    ++differing;
    EXPECT_EQ(std::popcount(static_cast<unsigned>(out[i] ^ in[i])), 1) << "byte " << i;
  }
  EXPECT_EQ(differing, c.corrupted);
  std::printf("[figure] corrupted %llu of %zu bytes (%.3f %%, asked 1 %%)\n",
              static_cast<unsigned long long>(c.corrupted), in.size(),
              100.0 * static_cast<double>(c.corrupted) / static_cast<double>(in.size()));
  // 2000 expected; 5 sigma of a binomial is about 220.
  EXPECT_GT(c.corrupted, 1700u);
  EXPECT_LT(c.corrupted, 2300u);
}

TEST(FaultStream, DropsAndDuplicatesChangeTheLength) {
  const auto in = pattern(200'000);
  FaultConfig config;
  config.seed = 9;
  config.drop_rate = 0.01;
  FaultCounts c;
  auto out = run(in, config, &c);
  EXPECT_EQ(out.size(), in.size() - c.dropped);
  EXPECT_GT(c.dropped, 1700u);
  EXPECT_LT(c.dropped, 2300u);
  // What is left is the input in order, a subsequence.
  std::size_t j = 0;
  for (std::size_t i = 0; i < in.size() && j < out.size(); ++i) {
    if (in[i] == out[j]) ++j;
  }
  EXPECT_EQ(j, out.size());
  const std::uint64_t dropped = c.dropped;

  config.drop_rate = 0.0;
  config.duplicate_rate = 0.01;
  out = run(in, config, &c);
  EXPECT_EQ(out.size(), in.size() + c.duplicated);
  EXPECT_GT(c.duplicated, 1700u);
  EXPECT_LT(c.duplicated, 2300u);
  EXPECT_EQ(c.bytes_out, out.size());
  std::printf("[figure] dropped 1 %%: %llu of %zu bytes; duplicated 1 %%: %llu\n",
              static_cast<unsigned long long>(dropped), in.size(),
              static_cast<unsigned long long>(c.duplicated));
}

TEST(FaultStream, FaultsStayInsideTheActiveRange) {
  const auto in = pattern(100'000);
  FaultConfig config;
  config.corrupt_rate = 0.05;
  config.active_from_byte = 30'000;
  config.active_until_byte = 60'000;
  FaultCounts c;
  const auto out = run(in, config, &c);
  ASSERT_EQ(out.size(), in.size());
  std::size_t first = SIZE_MAX, last = 0;
  for (std::size_t i = 0; i < in.size(); ++i) {
    if (out[i] != in[i]) {
      first = std::min(first, i);
      last = i;
    }
  }
  EXPECT_GE(first, 30'000u);
  EXPECT_LT(last, 60'000u);
  EXPECT_GT(c.corrupted, 1000u);
}

TEST(FaultStream, ADelayHoldsBytesBackWithoutLosingThem) {
  const auto in = pattern(2'000);
  FaultConfig config;
  config.delay_rate = 1.0;  // the first byte of the range starts a hold
  config.delay = 150ms;
  config.active_from_byte = 500;
  config.active_until_byte = 501;
  FaultStream s(std::make_unique<MemoryStream>(in), config);
  std::uint8_t buffer[4096];
  // The bytes before the held one come at once.
  IoResult r = s.read(buffer, 1s);
  ASSERT_EQ(r.status, IoStatus::Ok);
  std::size_t got = r.bytes;
  while (got < 500) {
    r = s.read({buffer + got, sizeof buffer - got}, 1s);
    ASSERT_EQ(r.status, IoStatus::Ok);
    got += r.bytes;
  }
  EXPECT_EQ(got, 500u);
  // Then nothing within a short timeout...
  EXPECT_EQ(s.read({buffer + got, sizeof buffer - got}, 10ms).status, IoStatus::Timeout);
  // ...and the rest after the delay.
  const auto t0 = std::chrono::steady_clock::now();
  for (;;) {
    r = s.read({buffer + got, sizeof buffer - got}, 1s);
    if (r.status != IoStatus::Ok) break;
    got += r.bytes;
  }
  EXPECT_EQ(r.status, IoStatus::EndOfStream);
  EXPECT_EQ(got, in.size());
  EXPECT_TRUE(std::equal(in.begin(), in.end(), buffer));
  EXPECT_EQ(s.counts().delays, 1u);
  const auto waited = std::chrono::steady_clock::now() - t0;
  std::printf("[figure] held for %.1f ms after the 10 ms poll (delay 150 ms)\n",
              std::chrono::duration<double, std::milli>(waited).count());
}

TEST(FaultStream, CloseEndsADelayAtOnce) {
  FaultConfig config;
  config.delay_rate = 1.0;
  config.delay = 10s;
  FaultStream s(std::make_unique<MemoryStream>(pattern(100)), config);
  std::thread closer([&] {
    std::this_thread::sleep_for(50ms);
    s.close();
  });
  std::uint8_t buffer[256];
  const auto t0 = std::chrono::steady_clock::now();
  EXPECT_EQ(s.read(buffer, 5s).status, IoStatus::Closed);
  EXPECT_LT(std::chrono::steady_clock::now() - t0, 4s);
  closer.join();
}

TEST(FaultStream, WritesPassThrough) {
  auto inner = std::make_unique<MemoryStream>(pattern(10));
  MemoryStream *raw = inner.get();
  FaultConfig config;
  config.corrupt_rate = 1.0;
  FaultStream s(std::move(inner), config);
  const std::uint8_t command[3] = {1, 2, 3};
  EXPECT_EQ(s.write(command).status, IoStatus::Ok);
  EXPECT_EQ(raw->written(), 3u);
  EXPECT_EQ(s.describe(), "memory://");
}

TEST(FaultStream, BadConfigurationsAreRefused) {
  const auto refused = [](FaultConfig c, const char *needle) {
    try {
      FaultStream s(std::make_unique<MemoryStream>(pattern(1)), c);
      ADD_FAILURE() << "accepted; expected: " << needle;
    } catch (const gk::util::Error &e) {
      EXPECT_EQ(e.code(), gk::util::Errc::invalid_argument);
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
  };
  FaultConfig c;
  c.drop_rate = -0.1;
  refused(c, "drop_rate -0.1 is not a rate");
  c = FaultConfig{};
  c.corrupt_rate = 1.5;
  refused(c, "corrupt_rate 1.5");
  c = FaultConfig{};
  c.duplicate_rate = std::nan("");
  refused(c, "duplicate_rate nan");
  c = FaultConfig{};
  c.drop_rate = 0.6;
  c.delay_rate = 0.6;
  refused(c, "sum to 1.2");
  c = FaultConfig{};
  c.delay = -1ms;
  refused(c, "negative");
  c = FaultConfig{};
  c.active_from_byte = 10;
  c.active_until_byte = 10;
  refused(c, "empty range");
  try {
    FaultStream s(nullptr, FaultConfig{});
    ADD_FAILURE() << "a null inner stream was accepted";
  } catch (const gk::util::Error &e) {
    EXPECT_EQ(e.code(), gk::util::Errc::invalid_argument);
  }
}

}  // namespace
