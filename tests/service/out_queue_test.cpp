// SPDX-License-Identifier: Apache-2.0
// glovekitd's per-client queue (samples/service/out_queue.*): what one sendmsg() is handed, and
// how sent bytes that end inside a message or span several are taken off.
#include "service/out_queue.hpp"

#include <gtest/gtest.h>

#include <numeric>
#include <string>
#include <vector>

namespace gk::service {
namespace {

std::vector<uint8_t> bytes_of(const std::string &text) { return {text.begin(), text.end()}; }

// What the iovecs point at, concatenated: the bytes one sendmsg() would write.
std::string gathered(const OutQueue &q, size_t max_iov, size_t *count = nullptr) {
  iovec iov[16];
  size_t n = q.gather(iov, std::min<size_t>(max_iov, 16));
  if (count != nullptr) *count = n;
  std::string out;
  for (size_t i = 0; i < n; ++i)
    out.append(static_cast<const char *>(iov[i].iov_base), iov[i].iov_len);
  return out;
}

TEST(OutQueue, GathersEveryQueuedMessageOldestFirst) {
  OutQueue q(1024, 16);
  for (const char *m : {"frame-1|", "gap|", "frame-2|"}) {
    auto b = bytes_of(m);
    ASSERT_TRUE(q.push(b.data(), b.size(), OutQueue::Kind::stream));
  }
  size_t count = 0;
  EXPECT_EQ(gathered(q, 16, &count), "frame-1|gap|frame-2|");
  EXPECT_EQ(count, 3u);
  // At most what the caller has room for.
  EXPECT_EQ(gathered(q, 2, &count), "frame-1|gap|");
  EXPECT_EQ(count, 2u);
}

TEST(OutQueue, ConsumeSpansMessagesAndKeepsAPartlySentOne) {
  OutQueue q(1024, 16);
  for (const char *m : {"aaaa", "bbbb", "cccc"}) {
    auto b = bytes_of(m);
    ASSERT_TRUE(q.push(b.data(), b.size(), OutQueue::Kind::stream));
  }
  q.consume(6);  // "aaaa" and half of "bbbb" went out in one call
  EXPECT_EQ(q.size(), 2u);
  EXPECT_EQ(q.bytes_queued(), 8u);
  EXPECT_EQ(gathered(q, 16), "bbcccc");
  q.consume(2);
  EXPECT_EQ(q.size(), 1u);
  EXPECT_EQ(gathered(q, 16), "cccc");
  q.consume(4);
  EXPECT_TRUE(q.empty());
  EXPECT_EQ(q.bytes_queued(), 0u);
  size_t count = 99;
  EXPECT_EQ(gathered(q, 16, &count), "");
  EXPECT_EQ(count, 0u);
}

TEST(OutQueue, GathersAcrossTheRingsWrap) {
  // 40 bytes of ring: after 3 x 12 and two taken off, the next message starts at the front.
  OutQueue q(40, 16);
  std::vector<uint8_t> m(12);
  for (char c : {'a', 'b', 'c'}) {
    std::fill(m.begin(), m.end(), static_cast<uint8_t>(c));
    ASSERT_TRUE(q.push(m.data(), m.size(), OutQueue::Kind::control));
  }
  q.consume(24);
  std::fill(m.begin(), m.end(), static_cast<uint8_t>('d'));
  ASSERT_TRUE(q.push(m.data(), m.size(), OutQueue::Kind::control));
  EXPECT_EQ(gathered(q, 16), "ccccccccccccdddddddddddd");
  q.consume(18);
  EXPECT_EQ(gathered(q, 16), "dddddd");
}

TEST(OutQueue, StreamBudgetLeavesRoomForControlMessages) {
  OutQueue q(1000, 64);
  std::vector<uint8_t> frame(100, 1);
  int admitted = 0;
  while (q.admit_stream(frame.size(), 0) &&
         q.push(frame.data(), frame.size(), OutQueue::Kind::stream))
    ++admitted;
  EXPECT_EQ(admitted, 7);  // 3/4 of 1000 bytes
  std::vector<uint8_t> reply(200, 2);
  EXPECT_TRUE(q.push(reply.data(), reply.size(), OutQueue::Kind::control));
  // Refused until the backlog and the new frame fit in half the stream budget (375 bytes): one
  // GAP per stall, not one per frame at the edge.
  q.consume(300);  // 400 bytes of frames left
  EXPECT_FALSE(q.admit_stream(frame.size(), 0));
  q.consume(100);
  EXPECT_FALSE(q.admit_stream(frame.size(), 0));
  q.consume(100);  // 200 + 100 <= 375
  EXPECT_TRUE(q.admit_stream(frame.size(), 0));
}

}  // namespace
}  // namespace gk::service
