// SPDX-License-Identifier: Apache-2.0
// The service protocol's shared-memory ring (sdk/src/protocol/gk_service_proto_ring.h,
// docs/service-protocol.md "The ring"): the writer and the reader on one memory, the wrap, a
// lapped reader's gap count, the futex wake, the mapping checks, and a hostile or corrupt ring
// (every field, then random bytes) giving a clear error, never an access outside the memory.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <linux/futex.h>
#include <sys/mman.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <time.h>

#include <atomic>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <memory>
#include <random>
#include <thread>
#include <vector>

#include "protocol/gk_service_proto.h"
#include "protocol/gk_service_proto_ring.h"

namespace {

constexpr uint32_t kData = GK_SVC_RING_MIN_DATA;  // 64 KiB: wraps after about 60 frames

struct Ring {
  std::vector<uint8_t> mem = std::vector<uint8_t>(gk_svc_ring_size(kData));
  gk_svc_ring_writer writer{};
  Ring() { EXPECT_EQ(gk_svc_ring_init(&writer, mem.data(), mem.size(), kData), GK_SVC_OK); }
  template <typename T>
  void poke(size_t offset, T value) {
    std::memcpy(mem.data() + offset, &value, sizeof value);
  }
};

std::vector<uint8_t> frame_wire(gk_side side, uint64_t index) {
  gk_frame f{};
  f.struct_size = sizeof f;
  f.side = side;
  f.index = index;
  f.received_ns = static_cast<int64_t>(index) * 5'000'000;
  f.unit_count = 1;
  f.units[0].accel_m_s2[0] = static_cast<float>(index);
  std::vector<uint8_t> wire(GK_SVC_MAX_FRAME_BYTES);
  size_t n = 0;
  EXPECT_EQ(gk_svc_encode_frame(wire.data(), wire.size(), &n, &f), GK_SVC_OK);
  wire.resize(n);
  return wire;
}

struct Read {
  int result = 0;
  std::vector<uint8_t> bytes;
  gk_svc_ring_record record{};
  gk_svc_error error{};
};

Read next(gk_svc_ring_reader &reader) {
  Read r;
  r.bytes.resize(GK_SVC_MAX_FRAME_BYTES);
  size_t len = 0;
  r.result = gk_svc_ring_next(&reader, r.bytes.data(), r.bytes.size(), &len, &r.record, &r.error);
  r.bytes.resize(len);
  return r;
}

TEST(ServiceRing, RecordsArriveAsWrittenAcrossTheWrap) {
  Ring ring;
  gk_svc_ring_reader reader{};
  ASSERT_EQ(gk_svc_ring_attach(&reader, ring.mem.data(), ring.mem.size(), nullptr), GK_SVC_OK);
  EXPECT_EQ(next(reader).result, GK_SVC_RING_EMPTY);
  // 300 frames of ~1 KiB through a 64 KiB ring, read as they come: about five wraps.
  for (uint64_t i = 1; i <= 300; ++i) {
    gk_side side = i % 2 == 0 ? GK_SIDE_RIGHT : GK_SIDE_LEFT;
    std::vector<uint8_t> wire = frame_wire(side, i);
    ASSERT_EQ(gk_svc_ring_write(&ring.writer, static_cast<uint8_t>(side), GK_SVC_STREAM_FRAMES,
                                (i + 1) / 2, wire.data(), wire.size()),
              GK_SVC_OK);
    Read r = next(reader);
    ASSERT_EQ(r.result, GK_SVC_RING_RECORD) << i;
    EXPECT_EQ(r.bytes, wire);
    EXPECT_EQ(r.record.side, side);
    EXPECT_EQ(r.record.stream, GK_SVC_STREAM_FRAMES);
    EXPECT_EQ(r.record.stream_seq, (i + 1) / 2);
    EXPECT_EQ(r.record.dropped, 0u);
    EXPECT_EQ(next(reader).result, GK_SVC_RING_EMPTY);
  }
  EXPECT_EQ(reader.lapped, 0u);
  EXPECT_GT(ring.writer.head, 4u * kData);
}

TEST(ServiceRing, ALappedReaderResumesAtTheHeadAndCountsWhatItMissed) {
  Ring ring;
  gk_svc_ring_reader reader{};
  ASSERT_EQ(gk_svc_ring_attach(&reader, ring.mem.data(), ring.mem.size(), nullptr), GK_SVC_OK);
  std::vector<uint8_t> wire = frame_wire(GK_SIDE_LEFT, 1);
  ASSERT_EQ(gk_svc_ring_write(&ring.writer, 0, GK_SVC_STREAM_FRAMES, 1, wire.data(), wire.size()),
            GK_SVC_OK);
  ASSERT_EQ(next(reader).result, GK_SVC_RING_RECORD);
  // The reader stalls while 200 more are written (three times what the ring holds).
  for (uint64_t seq = 2; seq <= 201; ++seq) {
    wire = frame_wire(GK_SIDE_LEFT, seq);
    ASSERT_EQ(
        gk_svc_ring_write(&ring.writer, 0, GK_SVC_STREAM_FRAMES, seq, wire.data(), wire.size()),
        GK_SVC_OK);
  }
  wire = frame_wire(GK_SIDE_LEFT, 202);
  // The writer never waited; the reader starts again at the head: the next record (202) says
  // what it missed, as a GAP would.
  Read r = next(reader);
  EXPECT_EQ(reader.lapped, 1u);
  EXPECT_EQ(r.result, GK_SVC_RING_EMPTY);
  ASSERT_EQ(gk_svc_ring_write(&ring.writer, 0, GK_SVC_STREAM_FRAMES, 202, wire.data(), wire.size()),
            GK_SVC_OK);
  r = next(reader);
  ASSERT_EQ(r.result, GK_SVC_RING_RECORD);
  EXPECT_EQ(r.record.stream_seq, 202u);
  EXPECT_EQ(r.record.dropped, 200u);
  EXPECT_EQ(r.bytes, wire);
}

TEST(ServiceRing, AReaderLappedBeforeItsFirstRecordStillCountsItsGap) {
  Ring ring;
  std::vector<uint8_t> wire = frame_wire(GK_SIDE_LEFT, 1);
  for (uint64_t seq = 1; seq <= 5; ++seq)
    ASSERT_EQ(
        gk_svc_ring_write(&ring.writer, 0, GK_SVC_STREAM_FRAMES, seq, wire.data(), wire.size()),
        GK_SVC_OK);
  gk_svc_ring_reader reader{};
  ASSERT_EQ(gk_svc_ring_attach(&reader, ring.mem.data(), ring.mem.size(), nullptr), GK_SVC_OK);
  for (uint64_t seq = 6; seq <= 206; ++seq)
    ASSERT_EQ(
        gk_svc_ring_write(&ring.writer, 0, GK_SVC_STREAM_FRAMES, seq, wire.data(), wire.size()),
        GK_SVC_OK);
  Read r = next(reader);  // lapped: starts again at the head
  ASSERT_EQ(r.result, GK_SVC_RING_EMPTY);
  ASSERT_EQ(gk_svc_ring_write(&ring.writer, 0, GK_SVC_STREAM_FRAMES, 207, wire.data(), wire.size()),
            GK_SVC_OK);
  r = next(reader);
  ASSERT_EQ(r.result, GK_SVC_RING_RECORD);
  EXPECT_EQ(r.record.dropped, 201u);  // 6..206
  // A write in flight for ever (reserve never back at head): attach gives up with the reason.
  ring.poke<uint64_t>(24, ring.writer.head + 64);
  gk_svc_error e{};
  EXPECT_NE(gk_svc_ring_attach(&reader, ring.mem.data(), ring.mem.size(), &e), GK_SVC_OK);
  EXPECT_STREQ(e.field, "RING.reserve");
}

TEST(ServiceRing, AWaitingReaderIsWokenByTheWriter) {
  Ring ring;
  gk_svc_ring_reader reader{};
  ASSERT_EQ(gk_svc_ring_attach(&reader, ring.mem.data(), ring.mem.size(), nullptr), GK_SVC_OK);
  std::atomic<bool> got{false};
  std::thread t([&] {
    for (int i = 0; i < 100 && !got; ++i) {
      uint32_t seen = gk_svc_ring_wake_word(&reader);
      if (next(reader).result == GK_SVC_RING_RECORD) {
        got = true;
        break;
      }
      gk_svc_ring_wait(&reader, seen, 100'000'000);
    }
  });
  std::vector<uint8_t> wire = frame_wire(GK_SIDE_RIGHT, 1);
  ASSERT_EQ(gk_svc_ring_write(&ring.writer, 1, GK_SVC_STREAM_FRAMES, 1, wire.data(), wire.size()),
            GK_SVC_OK);
  gk_svc_ring_wake(&ring.writer);
  t.join();
  EXPECT_TRUE(got);
}

// ---- waking: the writer wakes one reader, the readers pass it on ----------------------------

constexpr uint32_t kBigData = 1024u * 1024u;  // 1 MiB: holds every record of these tests

struct BigRing {
  std::vector<uint8_t> mem = std::vector<uint8_t>(gk_svc_ring_size(kBigData));
  gk_svc_ring_writer writer{};
  BigRing() { EXPECT_EQ(gk_svc_ring_init(&writer, mem.data(), mem.size(), kBigData), GK_SVC_OK); }
};

// A reader as the SDK's: look, read everything, wait (short after a record), which passes the
// wake on. Ends at the record with stream_seq @p last, or after 20 s (a hang fails the test).
struct Follower {
  gk_svc_ring_reader reader{};
  uint64_t records = 0, dropped = 0, in_order = 0;
  void run(uint64_t last) {
    uint64_t previous = 0;
    const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(20);
    while (previous < last && std::chrono::steady_clock::now() < until) {
      uint32_t seen = gk_svc_ring_wake_word(&reader);
      for (Read r = next(reader); r.result == GK_SVC_RING_RECORD; r = next(reader)) {
        ++records;
        dropped += r.record.dropped;
        if (r.record.stream_seq == previous + 1) ++in_order;
        previous = r.record.stream_seq;
      }
      if (previous < last) gk_svc_ring_wait(&reader, seen, GK_SVC_RING_BACKSTOP_NS);
    }
  }
};

// Writes @p count frames, waking once after each; paced so that the readers are mostly asleep
// when it writes (the case the wake chain is for).
void write_frames(gk_svc_ring_writer &writer, uint64_t count) {
  std::vector<uint8_t> wire = frame_wire(GK_SIDE_LEFT, 1);
  for (uint64_t seq = 1; seq <= count; ++seq) {
    ASSERT_EQ(gk_svc_ring_write(&writer, 0, GK_SVC_STREAM_FRAMES, seq, wire.data(), wire.size()),
              GK_SVC_OK);
    gk_svc_ring_wake(&writer);
    std::this_thread::sleep_for(std::chrono::microseconds(500));
  }
}

TEST(ServiceRing, OneWakePerRecordReachesEveryReaderThroughThePasses) {
  BigRing ring;
  constexpr int kReaders = 6;
  constexpr uint64_t kRecords = 300;
  std::vector<std::unique_ptr<Follower>> followers;
  std::vector<std::thread> threads;
  for (int i = 0; i < kReaders; ++i) {
    followers.push_back(std::make_unique<Follower>());
    ASSERT_EQ(
        gk_svc_ring_attach(&followers.back()->reader, ring.mem.data(), ring.mem.size(), nullptr),
        GK_SVC_OK);
    EXPECT_EQ(followers.back()->reader.pass_wakes, GK_SVC_RING_PASS_WAKES);
  }
  for (auto &f : followers) threads.emplace_back([&f] { f->run(kRecords); });
  write_frames(ring.writer, kRecords);
  for (auto &t : threads) t.join();
  uint64_t passes = 0;
  for (auto &f : followers) {
    EXPECT_EQ(f->records, kRecords);
    EXPECT_EQ(f->in_order, kRecords);
    EXPECT_EQ(f->dropped, 0u);
    passes += f->reader.passes;
  }
  // The writer woke one reader a record: the others were woken by the passes.
  EXPECT_GT(passes, 0u);
}

TEST(ServiceRing, AReaderThatSwallowsEveryWakeDelaysTheOthersButLosesThemNothing) {
  // The worst a stopped, killed or misbehaving reader can do: it is woken like the others and
  // never passes the wake on. The others still get every record, in order (the writer's next
  // wake or their own short wait takes over where the chain broke), and nobody hangs.
  BigRing ring;
  constexpr uint64_t kRecords = 200;
  Follower swallower;
  ASSERT_EQ(gk_svc_ring_attach(&swallower.reader, ring.mem.data(), ring.mem.size(), nullptr),
            GK_SVC_OK);
  swallower.reader.pass_wakes = 0;
  std::vector<std::unique_ptr<Follower>> followers;
  for (int i = 0; i < 4; ++i) {
    followers.push_back(std::make_unique<Follower>());
    ASSERT_EQ(
        gk_svc_ring_attach(&followers.back()->reader, ring.mem.data(), ring.mem.size(), nullptr),
        GK_SVC_OK);
  }
  std::vector<std::thread> threads;
  threads.emplace_back([&] { swallower.run(kRecords); });
  for (auto &f : followers) threads.emplace_back([&f] { f->run(kRecords); });
  write_frames(ring.writer, kRecords);
  for (auto &t : threads) t.join();
  EXPECT_EQ(swallower.reader.passes, 0u);
  for (auto &f : followers) {
    EXPECT_EQ(f->records, kRecords);
    EXPECT_EQ(f->in_order, kRecords);
  }
}

TEST(ServiceRing, ASpuriousWakeIsNotPassedOnAndCannotPingPong) {
  BigRing ring;
  constexpr int kReaders = 3;
  std::vector<std::unique_ptr<Follower>> readers;
  for (int i = 0; i < kReaders; ++i) {
    readers.push_back(std::make_unique<Follower>());
    ASSERT_EQ(
        gk_svc_ring_attach(&readers.back()->reader, ring.mem.data(), ring.mem.size(), nullptr),
        GK_SVC_OK);
  }
  std::atomic<bool> stop{false};
  std::atomic<int> returns{0}, with_news{0};
  std::vector<std::thread> threads;
  for (auto &r : readers) {
    threads.emplace_back([&, reader = &r->reader] {
      while (!stop) {
        const int got = gk_svc_ring_wait(reader, gk_svc_ring_wake_word(reader), 50'000'000);
        ++returns;
        if (got == 1) ++with_news;
      }
    });
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(20));
  // A wake with nothing new (anyone may call FUTEX_WAKE on a word it can read).
  const uint32_t *word = reinterpret_cast<const uint32_t *>(ring.mem.data() + 32);
  syscall(SYS_futex, word, FUTEX_WAKE, 1, nullptr, nullptr, 0);
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  stop = true;
  for (auto &t : threads) t.join();
  EXPECT_EQ(with_news.load(), 0);
  for (auto &r : readers) EXPECT_EQ(r->reader.passes, 0u);
  // Each reader returns at its 50 ms timeouts (about 8 in 320 ms) and once for the spurious
  // wake; a wake passed back and forth would return thousands of times.
  EXPECT_LT(returns.load(), kReaders * 12);
}

// ---- pacing: a reader that learnt the rhythm sleeps on its own timer ------------------------

int64_t monotonic_ns() {
  timespec ts{};
  ::clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

constexpr int64_t kPeriod = 10'000'000;     // 100 Hz
constexpr int64_t kT0 = 1'000'000'000'000;  // a time of CLOCK_MONOTONIC: 1000 s after boot

// Writes a FRAME of @p side with stream_seq @p seq committed at @p commit_ns (0: no stamp, as a
// writer before 0.12.2), reads what the reader has not read (it is up to date), and returns
// the reader's pace target 1 us after the commit (which takes the stamp in).
int64_t write_and_read(gk_svc_ring_writer &writer, gk_svc_ring_reader &reader, gk_side side,
                       uint64_t seq, int64_t commit_ns) {
  std::vector<uint8_t> wire = frame_wire(side, seq);
  EXPECT_EQ(gk_svc_ring_write_at(&writer, static_cast<uint8_t>(side), GK_SVC_STREAM_FRAMES, seq,
                                 wire.data(), wire.size(), commit_ns),
            GK_SVC_OK);
  while (next(reader).result == GK_SVC_RING_RECORD) {
  }
  return gk_svc_ring_pace_target(&reader, (commit_ns > 0 ? commit_ns : kT0) + 1000);
}

// The lag fixed at GK_SVC_RING_PACE_LAG_NS (as 0.12.1's readers), for the tests of the grid.
void fixed_lag(gk_svc_ring_reader &reader) { reader.pace_lag_min_ns = reader.pace_lag_ns; }

TEST(ServiceRingPace, AReaderPacesOnceTheStampsShowASteadyRhythm) {
  Ring ring;
  gk_svc_ring_reader reader{};
  ASSERT_EQ(gk_svc_ring_attach(&reader, ring.mem.data(), ring.mem.size(), nullptr), GK_SVC_OK);
  EXPECT_EQ(reader.pace_lag_min_ns, GK_SVC_RING_PACE_MIN_LAG_NS);
  fixed_lag(reader);  // the grid, not the learnt lag (ServiceRingPace.TheLag*)
  EXPECT_EQ(reader.pace_lag_ns, GK_SVC_RING_PACE_LAG_NS);
  EXPECT_EQ(gk_svc_ring_pace_target(&reader, kT0), 0);  // nothing stamped: the futex
  for (uint64_t seq = 1; seq <= 10; ++seq) {
    const int64_t commit = kT0 + static_cast<int64_t>(seq) * kPeriod;
    const int64_t target = write_and_read(ring.writer, reader, GK_SIDE_LEFT, seq, commit);
    // A first record, then intervals: no estimate until GK_SVC_RING_PACE_STEADY of them held.
    if (seq < 2 + GK_SVC_RING_PACE_STEADY) {
      EXPECT_EQ(target, 0) << seq;
    } else {
      EXPECT_EQ(target, commit + kPeriod + GK_SVC_RING_PACE_LAG_NS) << seq;
    }
  }
  EXPECT_EQ(reader.pace[0][0].period_ns, kPeriod);
}

// The lag each stream's records need, learnt from how late they come after their grid time.
// Commits exactly on time: the lag falls, a step a record, to the shortest. Then one record in
// four 30 us late: it rises until about 1 in GK_SVC_RING_PACE_LAG_MISS come later, i.e. just
// above 30 us, and the reader's timer wakes it after those too. A jitter beyond the longest lag
// leaves it there.
TEST(ServiceRingPace, TheLagIsLearntFromHowLateTheRecordsCome) {
  Ring ring;
  gk_svc_ring_reader reader{};
  ASSERT_EQ(gk_svc_ring_attach(&reader, ring.mem.data(), ring.mem.size(), nullptr), GK_SVC_OK);
  uint64_t seq = 0;
  int64_t grid = kT0;
  auto write_at = [&](int64_t late_ns) {
    grid += kPeriod;
    return write_and_read(ring.writer, reader, GK_SIDE_LEFT, ++seq, grid + late_ns);
  };
  const int64_t steps =
      (GK_SVC_RING_PACE_LAG_NS - GK_SVC_RING_PACE_MIN_LAG_NS) / GK_SVC_RING_PACE_LAG_STEP_NS;
  for (int64_t i = 0; i < 8 + steps; ++i) write_at(0);
  const gk_svc_ring_pace &pace = reader.pace[0][0];
  EXPECT_LT(pace.lag_ns, GK_SVC_RING_PACE_MIN_LAG_NS);
  int64_t target = write_at(0);
  EXPECT_EQ(target, grid + kPeriod + GK_SVC_RING_PACE_MIN_LAG_NS);  // at the shortest
  // (The jitter below moves the period's estimate a little: the due time is the reader's.)
  constexpr int64_t kLate = 30'000;
  for (int i = 0; i <= 400; ++i) target = write_at(i % 4 == 3 ? kLate : 0);
  EXPECT_GE(pace.lag_ns, kLate - 4 * GK_SVC_RING_PACE_LAG_STEP_NS);
  EXPECT_LE(pace.lag_ns, kLate + GK_SVC_RING_PACE_LAG_MISS * GK_SVC_RING_PACE_LAG_STEP_NS);
  EXPECT_EQ(target, pace.grid_ns + pace.period_ns + pace.lag_ns);
  // Later than the longest lag, one in four: the lag stops there (a step below after the
  // record on time), and falls again after.
  for (int i = 0; i <= 100; ++i) target = write_at(i % 4 == 3 ? 2 * GK_SVC_RING_PACE_LAG_NS : 0);
  EXPECT_EQ(pace.lag_ns, GK_SVC_RING_PACE_LAG_NS - GK_SVC_RING_PACE_LAG_STEP_NS);
  for (int i = 0; i < 10; ++i) target = write_at(0);
  EXPECT_EQ(pace.lag_ns, GK_SVC_RING_PACE_LAG_NS - 11 * GK_SVC_RING_PACE_LAG_STEP_NS);
  EXPECT_EQ(target, pace.grid_ns + pace.period_ns + pace.lag_ns);
  // Never above the reader's longest, nor below its shortest: a fixed lag when they meet.
  reader.pace_lag_ns = 20'000;
  target = write_at(0);
  EXPECT_EQ(target, pace.grid_ns + pace.period_ns + 20'000);
  reader.pace_lag_ns = GK_SVC_RING_PACE_LAG_NS;
  fixed_lag(reader);
  target = write_at(0);
  EXPECT_EQ(target, pace.grid_ns + pace.period_ns + GK_SVC_RING_PACE_LAG_NS);
}

TEST(ServiceRingPace, TheGridFollowsTheEarliestCommitsNotALateOne) {
  Ring ring;
  gk_svc_ring_reader reader{};
  ASSERT_EQ(gk_svc_ring_attach(&reader, ring.mem.data(), ring.mem.size(), nullptr), GK_SVC_OK);
  fixed_lag(reader);  // the grid, not the learnt lag (ServiceRingPace.TheLag*)
  uint64_t seq = 0;
  for (; seq < 8; ++seq) {
    write_and_read(ring.writer, reader, GK_SIDE_RIGHT, seq + 1,
                   kT0 + static_cast<int64_t>(seq) * kPeriod);
  }
  const int64_t on_time = kT0 + static_cast<int64_t>(seq) * kPeriod;
  ASSERT_EQ(gk_svc_ring_pace_target(&reader, on_time - kPeriod + 1000),
            on_time + GK_SVC_RING_PACE_LAG_NS);
  // One record 400 us late (the writer's thread scheduled late): the next is still expected
  // near its grid time (1/8 of the lateness, and 1/16 in the period), not 400 us late.
  write_and_read(ring.writer, reader, GK_SIDE_RIGHT, ++seq, on_time + 400'000);
  const int64_t next_due = on_time + kPeriod;
  const int64_t target = gk_svc_ring_pace_target(&reader, on_time + 500'000);
  EXPECT_GT(target, next_due + GK_SVC_RING_PACE_LAG_NS);
  EXPECT_LT(target, next_due + GK_SVC_RING_PACE_LAG_NS + 100'000);
}

TEST(ServiceRingPace, IrregularRecordsOrAStreamWithoutRhythmKeepTheReaderOnTheFutex) {
  Ring ring;
  gk_svc_ring_reader reader{};
  ASSERT_EQ(gk_svc_ring_attach(&reader, ring.mem.data(), ring.mem.size(), nullptr), GK_SVC_OK);
  fixed_lag(reader);  // the grid, not the learnt lag (ServiceRingPace.TheLag*)
  // Intervals of 10 and 17 ms by turns: never steady.
  int64_t t = kT0;
  for (uint64_t seq = 1; seq <= 20; ++seq) {
    t += seq % 2 == 0 ? 10'000'000 : 17'000'000;
    EXPECT_EQ(write_and_read(ring.writer, reader, GK_SIDE_LEFT, seq, t), 0) << seq;
  }
  // The right glove steady, the left one still flowing without rhythm: the left one's records
  // would wait for the right one's timer, so the reader stays on the futex.
  int64_t r = t;
  for (uint64_t seq = 1; seq <= 8; ++seq) {
    r = t + static_cast<int64_t>(seq) * kPeriod;
    write_and_read(ring.writer, reader, GK_SIDE_RIGHT, seq, r);
  }
  EXPECT_EQ(gk_svc_ring_pace_target(&reader, r + 1'000'000), 0);
  // The left one quiet for longer than GK_SVC_RING_PACE_IDLE_NS: taken for stopped, the right
  // one paces alone.
  const int64_t later = t + GK_SVC_RING_PACE_IDLE_NS + 1;
  for (uint64_t seq = 9; r < later; ++seq) {
    r += kPeriod;
    write_and_read(ring.writer, reader, GK_SIDE_RIGHT, seq, r);
  }
  EXPECT_EQ(gk_svc_ring_pace_target(&reader, r + 1'000'000), r + kPeriod + GK_SVC_RING_PACE_LAG_NS);
}

TEST(ServiceRingPace, AnOverdueRecordIsLeftToTheFutexAStoppedStreamToTheOthers) {
  Ring ring;
  gk_svc_ring_reader reader{};
  ASSERT_EQ(gk_svc_ring_attach(&reader, ring.mem.data(), ring.mem.size(), nullptr), GK_SVC_OK);
  fixed_lag(reader);  // the grid, not the learnt lag (ServiceRingPace.TheLag*)
  // Two gloves at unrelated phases: left at 0, right 3.3 ms later.
  const int64_t phase = 3'300'000;
  int64_t left = 0, right = 0;
  for (uint64_t seq = 1; seq <= 8; ++seq) {
    left = kT0 + static_cast<int64_t>(seq) * kPeriod;
    right = left + phase;
    write_and_read(ring.writer, reader, GK_SIDE_LEFT, seq, left);
    write_and_read(ring.writer, reader, GK_SIDE_RIGHT, seq, right);
  }
  const int64_t lag = GK_SVC_RING_PACE_LAG_NS;
  // Just after the right one: the left one is due next.
  EXPECT_EQ(gk_svc_ring_pace_target(&reader, right + 1000), left + kPeriod + lag);
  // The left one overdue (past its time and the lag): wait for the writer's wake.
  EXPECT_EQ(gk_svc_ring_pace_target(&reader, left + kPeriod + lag + 1000), 0);
  // The left glove stops, the right one goes on: while the left one is less than a period
  // overdue the reader stays on the futex; a whole period overdue, it is taken for stopped and
  // the right one paces on its own.
  EXPECT_EQ(write_and_read(ring.writer, reader, GK_SIDE_RIGHT, 9, right + kPeriod), 0);
  EXPECT_EQ(write_and_read(ring.writer, reader, GK_SIDE_RIGHT, 10, right + 2 * kPeriod),
            right + 3 * kPeriod + lag);
}

TEST(ServiceRingPace, ARecordStampedButNotReadYetKeepsTheReaderOnTheFutex) {
  Ring ring;
  gk_svc_ring_reader reader{};
  ASSERT_EQ(gk_svc_ring_attach(&reader, ring.mem.data(), ring.mem.size(), nullptr), GK_SVC_OK);
  int64_t t = 0, target = 0;
  for (uint64_t seq = 1; seq <= 8; ++seq) {
    t = kT0 + static_cast<int64_t>(seq) * kPeriod;
    target = write_and_read(ring.writer, reader, GK_SIDE_LEFT, seq, t);
  }
  ASSERT_NE(target, 0);
  // The writer published one more as the reader looked: sleeping a period on it would delay it.
  std::vector<uint8_t> wire = frame_wire(GK_SIDE_LEFT, 9);
  ASSERT_EQ(gk_svc_ring_write_at(&ring.writer, 0, GK_SVC_STREAM_FRAMES, 9, wire.data(), wire.size(),
                                 t + kPeriod),
            GK_SVC_OK);
  EXPECT_EQ(gk_svc_ring_pace_target(&reader, t + kPeriod + 1000), 0);
}

TEST(ServiceRingPace, AWriterThatDoesNotStampOrAReaderThatDoesNotPaceWaitsAsBefore) {
  // A writer before 0.12.2 leaves the stamps zero: the reader never paces.
  Ring ring;
  gk_svc_ring_reader reader{};
  ASSERT_EQ(gk_svc_ring_attach(&reader, ring.mem.data(), ring.mem.size(), nullptr), GK_SVC_OK);
  for (uint64_t seq = 1; seq <= 20; ++seq) {
    write_and_read(ring.writer, reader, GK_SIDE_LEFT, seq, 0);
    EXPECT_EQ(gk_svc_ring_pace_target(&reader, kT0 + static_cast<int64_t>(seq) * kPeriod), 0);
  }
  EXPECT_EQ(reader.pace[0][0].stamp, 0u);
  EXPECT_EQ(reader.pace[0][0].steady, 0u);
  // A reader with pacing off (as one before 0.12.2) does not pace on a stamping writer's ring.
  Ring stamped;
  gk_svc_ring_reader old{};
  ASSERT_EQ(gk_svc_ring_attach(&old, stamped.mem.data(), stamped.mem.size(), nullptr), GK_SVC_OK);
  old.pace_lag_ns = -1;
  int64_t t = 0;
  for (uint64_t seq = 1; seq <= 20; ++seq) {
    t = kT0 + static_cast<int64_t>(seq) * kPeriod;
    EXPECT_EQ(write_and_read(stamped.writer, old, GK_SIDE_LEFT, seq, t), 0);
  }
}

// A ring whose left stream has a steady 100 ms rhythm (real times) ending at about now, read up
// to date by @p reader: its next record is due 100 ms from now. Returns the reader's target.
int64_t steady_until_now(BigRing &ring, gk_svc_ring_reader &reader) {
  EXPECT_EQ(gk_svc_ring_attach(&reader, ring.mem.data(), ring.mem.size(), nullptr), GK_SVC_OK);
  constexpr int64_t kSlow = 100'000'000;
  const int64_t now = monotonic_ns();
  int64_t target = 0;
  for (uint64_t seq = 1; seq <= 8; ++seq)
    target = write_and_read(ring.writer, reader, GK_SIDE_LEFT, seq,
                            now - static_cast<int64_t>(8 - seq) * kSlow);
  return target;
}

void sleep_until(int64_t t_ns) {
  timespec ts{static_cast<time_t>(t_ns / 1'000'000'000), static_cast<long>(t_ns % 1'000'000'000)};
  while (::clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
  }
}

// The threaded cases depend on the scheduler only for which path they take: a try where a
// thread ran too late for the path under test is tried again, and every try must deliver.
constexpr int kTries = 5;

TEST(ServiceRingPace, APacedReaderFindsTheRecordByItsOwnTimerWithoutTheWritersWake) {
  int found_by_timer = 0;
  for (int attempt = 0; attempt < kTries && found_by_timer == 0; ++attempt) {
    BigRing ring;
    gk_svc_ring_reader reader{};
    const int64_t target = steady_until_now(ring, reader);
    ASSERT_GT(target, 0);
    const uint32_t seen = gk_svc_ring_wake_word(&reader);
    // The record comes 60 ms before the reader's timer, and the writer wakes nobody: only the
    // reader's own timer can find it before the 10 s timeout.
    std::thread writer([&] {
      sleep_until(target - 60'000'000);
      std::vector<uint8_t> wire = frame_wire(GK_SIDE_LEFT, 9);
      ASSERT_EQ(
          gk_svc_ring_write(&ring.writer, 0, GK_SVC_STREAM_FRAMES, 9, wire.data(), wire.size()),
          GK_SVC_OK);
    });
    const int got = gk_svc_ring_wait(&reader, seen, 10'000'000'000);
    writer.join();
    EXPECT_EQ(got, 1);
    EXPECT_EQ(next(reader).record.stream_seq, 9u);
    EXPECT_EQ(reader.futex_woken, 0u);
    found_by_timer += static_cast<int>(reader.paced);
  }
  EXPECT_EQ(found_by_timer, 1);
}

TEST(ServiceRingPace, ALateRecordFindsThePacedReaderOnTheFutexAndTheWritersWakeIt) {
  int fell_back = 0;
  for (int attempt = 0; attempt < kTries && fell_back == 0; ++attempt) {
    BigRing ring;
    gk_svc_ring_reader reader{};
    const int64_t target = steady_until_now(ring, reader);
    ASSERT_GT(target, 0);
    const uint32_t seen = gk_svc_ring_wake_word(&reader);
    // 50 ms after the reader's timer: the reader has found nothing and waits on the futex.
    std::thread writer([&] {
      sleep_until(target + 50'000'000);
      std::vector<uint8_t> wire = frame_wire(GK_SIDE_LEFT, 9);
      ASSERT_EQ(
          gk_svc_ring_write(&ring.writer, 0, GK_SVC_STREAM_FRAMES, 9, wire.data(), wire.size()),
          GK_SVC_OK);
      gk_svc_ring_wake(&ring.writer);
    });
    const int got = gk_svc_ring_wait(&reader, seen, 10'000'000'000);
    writer.join();
    EXPECT_EQ(got, 1);
    EXPECT_EQ(next(reader).record.stream_seq, 9u);
    // Its timer found nothing, the futex wait that followed was ended by the writer's wake.
    if (reader.paced_late == 1 && reader.futex_woken == 1) ++fell_back;
  }
  EXPECT_EQ(fell_back, 1);
}

TEST(ServiceRingPace, AReaderWithoutAnEstimateWaitsOnTheFutexAsBefore) {
  int woken = 0;
  for (int attempt = 0; attempt < kTries && woken == 0; ++attempt) {
    BigRing ring;
    gk_svc_ring_reader reader{};
    ASSERT_EQ(gk_svc_ring_attach(&reader, ring.mem.data(), ring.mem.size(), nullptr), GK_SVC_OK);
    write_and_read(ring.writer, reader, GK_SIDE_LEFT, 1, monotonic_ns());  // one record: no rhythm
    const uint32_t seen = gk_svc_ring_wake_word(&reader);
    std::thread writer([&] {
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
      std::vector<uint8_t> wire = frame_wire(GK_SIDE_LEFT, 2);
      ASSERT_EQ(
          gk_svc_ring_write(&ring.writer, 0, GK_SVC_STREAM_FRAMES, 2, wire.data(), wire.size()),
          GK_SVC_OK);
      gk_svc_ring_wake(&ring.writer);
    });
    const int got = gk_svc_ring_wait(&reader, seen, 10'000'000'000);
    writer.join();
    EXPECT_EQ(got, 1);
    EXPECT_EQ(reader.paced + reader.paced_late, 0u);  // no timer without a rhythm
    woken += static_cast<int>(reader.futex_woken);
  }
  EXPECT_EQ(woken, 1);
}

TEST(ServiceRingPace, PacedReadersReadersThatDoNotPaceAndMinorOnesGetEveryRecord) {
  // A writer at a steady 200 Hz of real time (the two gloves' frames), waking once a record as
  // the service does: paced readers, readers that do not pace (before 0.12.2) and one that
  // neither paces nor passes (minor 1, with the service's wake-all) all get every record.
  for (bool wake_all : {false, true}) {
    BigRing ring;
    constexpr uint64_t kRecords = 300;
    std::vector<std::unique_ptr<Follower>> followers;
    for (int i = 0; i < 5; ++i) {
      followers.push_back(std::make_unique<Follower>());
      ASSERT_EQ(
          gk_svc_ring_attach(&followers.back()->reader, ring.mem.data(), ring.mem.size(), nullptr),
          GK_SVC_OK);
    }
    followers[3]->reader.pace_lag_ns = -1;
    if (wake_all) {
      followers[4]->reader.pace_lag_ns = -1;
      followers[4]->reader.pass_wakes = 0;
    }
    std::vector<std::thread> threads;
    for (auto &f : followers) threads.emplace_back([&f] { f->run(kRecords); });
    std::vector<uint8_t> wire = frame_wire(GK_SIDE_LEFT, 1);
    int64_t due = monotonic_ns();
    for (uint64_t seq = 1; seq <= kRecords; ++seq) {
      due += 5'000'000;
      sleep_until(due);
      ASSERT_EQ(
          gk_svc_ring_write(&ring.writer, 0, GK_SVC_STREAM_FRAMES, seq, wire.data(), wire.size()),
          GK_SVC_OK);
      if (wake_all) {
        gk_svc_ring_wake_all(&ring.writer);
      } else {
        gk_svc_ring_wake(&ring.writer);
      }
    }
    for (auto &t : threads) t.join();
    for (auto &f : followers) {
      EXPECT_EQ(f->records, kRecords);
      EXPECT_EQ(f->in_order, kRecords);
      EXPECT_EQ(f->dropped, 0u);
    }
    EXPECT_EQ(followers[3]->reader.paced + followers[3]->reader.paced_late, 0u);
  }
}

TEST(ServiceRing, TheWriterRefusesWhatNoReaderCouldRead) {
  Ring ring;
  std::vector<uint8_t> wire = frame_wire(GK_SIDE_LEFT, 1);
  EXPECT_EQ(gk_svc_ring_write(&ring.writer, 2, 0, 1, wire.data(), wire.size()),
            GK_SVC_ERR_INVALID_ARGUMENT);
  EXPECT_EQ(gk_svc_ring_write(&ring.writer, 0, 2, 1, wire.data(), wire.size()),
            GK_SVC_ERR_INVALID_ARGUMENT);
  EXPECT_EQ(gk_svc_ring_write(&ring.writer, 0, 0, 0, wire.data(), wire.size()),
            GK_SVC_ERR_INVALID_ARGUMENT);
  EXPECT_EQ(gk_svc_ring_write(&ring.writer, 0, 0, 1, wire.data(), GK_SVC_MAX_FRAME_BYTES + 1),
            GK_SVC_ERR_INVALID_ARGUMENT);
  gk_svc_ring_writer w{};
  std::vector<uint8_t> mem(gk_svc_ring_size(kData));
  EXPECT_EQ(gk_svc_ring_init(&w, mem.data(), mem.size(), kData + 8), GK_SVC_ERR_INVALID_ARGUMENT);
  EXPECT_EQ(gk_svc_ring_init(&w, mem.data(), mem.size() - 1, kData), GK_SVC_ERR_INVALID_ARGUMENT);
  EXPECT_EQ(gk_svc_ring_init(&w, mem.data(), mem.size(), 4096), GK_SVC_ERR_INVALID_ARGUMENT);
}

// ---- hostile or corrupt memory: the header -------------------------------------------------

gk_svc_error attach_error(Ring &ring, size_t len) {
  gk_svc_ring_reader reader{};
  gk_svc_error e{};
  EXPECT_NE(gk_svc_ring_attach(&reader, ring.mem.data(), len, &e), GK_SVC_OK);
  EXPECT_EQ(reader.mem, nullptr);
  return e;
}

TEST(ServiceRingHostile, AHeaderThatIsNoRingOfThisSizeIsRefusedNamingTheField) {
  {
    Ring ring;
    ring.poke<uint32_t>(0, 0x12345678);
    EXPECT_STREQ(attach_error(ring, ring.mem.size()).field, "RING.magic");
  }
  {
    Ring ring;
    ring.poke<uint32_t>(4, 2);
    gk_svc_error e = attach_error(ring, ring.mem.size());
    EXPECT_STREQ(e.field, "RING.layout");
    EXPECT_EQ(e.result, GK_SVC_ERR_VERSION);
  }
  {
    Ring ring;
    ring.poke<uint32_t>(8, 64);
    EXPECT_STREQ(attach_error(ring, ring.mem.size()).field, "RING.header_bytes");
  }
  for (uint32_t bad : {0u, kData + 1, kData * 2, 0xFFFFFFFFu, 1024u}) {
    Ring ring;
    ring.poke<uint32_t>(12, bad);  // not a power of two, or larger than the memory
    EXPECT_STREQ(attach_error(ring, ring.mem.size()).field, "RING.data_bytes") << bad;
  }
  {
    Ring ring;  // shorter memory than the header says
    EXPECT_STREQ(attach_error(ring, ring.mem.size() - 8).field, "RING.data_bytes");
    EXPECT_STREQ(attach_error(ring, 100).field, "RING.size");
  }
}

// ---- hostile or corrupt memory: the records --------------------------------------------------

// A ring with one good record at position 0 and a reader attached before it.
struct OneRecord {
  Ring ring;
  gk_svc_ring_reader reader{};
  std::vector<uint8_t> wire = frame_wire(GK_SIDE_LEFT, 1);
  OneRecord() {
    EXPECT_EQ(gk_svc_ring_attach(&reader, ring.mem.data(), ring.mem.size(), nullptr), GK_SVC_OK);
    EXPECT_EQ(gk_svc_ring_write(&ring.writer, 0, 0, 1, wire.data(), wire.size()), GK_SVC_OK);
  }
  size_t record(size_t offset) const { return GK_SVC_RING_HEADER_BYTES + offset; }
};

TEST(ServiceRingHostile, EveryRecordFieldThatCannotBeIsRefusedNamingIt) {
  struct Case {
    const char *field;
    void (*corrupt)(OneRecord &);
  };
  const Case cases[] = {
      {"RING.record.wire_len", [](OneRecord &o) { o.ring.poke<uint32_t>(o.record(0), 0); }},
      {"RING.record.wire_len",
       [](OneRecord &o) { o.ring.poke<uint32_t>(o.record(0), 0xFFFFFFF0u); }},
      {"RING.record.wire_len",  // longer than what head says was written
       [](OneRecord &o) { o.ring.poke<uint32_t>(o.record(0), 4000); }},
      {"RING.record.side", [](OneRecord &o) { o.ring.mem[o.record(4)] = 7; }},
      {"RING.record.stream", [](OneRecord &o) { o.ring.mem[o.record(5)] = 2; }},
      {"RING.record.reserved", [](OneRecord &o) { o.ring.mem[o.record(6)] = 1; }},
      {"RING.record.stream_seq", [](OneRecord &o) { o.ring.poke<uint64_t>(o.record(8), 0); }},
      {"RING.head", [](OneRecord &o) { o.reader.tail = 1 << 20; }},  // head behind the reader
      {"RING.reserve", [](OneRecord &o) { o.ring.poke<uint64_t>(24, 0); }},
  };
  for (const Case &c : cases) {
    OneRecord o;
    c.corrupt(o);
    Read r = next(o.reader);
    EXPECT_LT(r.result, 0) << c.field;
    EXPECT_STREQ(r.error.field, c.field);
    EXPECT_TRUE(r.bytes.empty());
  }
  // A stream_seq that goes backwards.
  OneRecord o;
  ASSERT_EQ(next(o.reader).result, GK_SVC_RING_RECORD);
  ASSERT_EQ(gk_svc_ring_write(&o.ring.writer, 0, 0, 2, o.wire.data(), o.wire.size()), GK_SVC_OK);
  o.ring.poke<uint64_t>(o.record(o.ring.writer.head / 2 + 8), 1);
  EXPECT_STREQ(next(o.reader).error.field, "RING.record.stream_seq");
}

TEST(ServiceRingHostile, ABufferTooSmallForTheRecordIsRefusedNotOverrun) {
  OneRecord o;
  std::vector<uint8_t> small(100);
  size_t len = 0;
  gk_svc_ring_record rec{};
  gk_svc_error e{};
  EXPECT_LT(gk_svc_ring_next(&o.reader, small.data(), small.size(), &len, &rec, &e), 0);
  EXPECT_STREQ(e.field, "RING.record.wire_len");
  EXPECT_EQ(len, 0u);
}

// Random memory behind a valid header, random head and reserve: every call ends with a record
// inside the buffer, empty, or an error; never outside the memory (ASan builds check that).
TEST(ServiceRingHostile, RandomBytesNeverLeadOutsideTheMemory) {
  std::mt19937_64 rng(22);
  std::vector<uint8_t> out(GK_SVC_MAX_FRAME_BYTES);
  int records = 0, errors = 0;
  for (int round = 0; round < 200; ++round) {
    Ring ring;
    for (size_t i = GK_SVC_RING_HEADER_BYTES; i < ring.mem.size(); ++i)
      ring.mem[i] = static_cast<uint8_t>(rng() % 4 == 0 ? rng() : 0);
    gk_svc_ring_reader reader{};
    ASSERT_EQ(gk_svc_ring_attach(&reader, ring.mem.data(), ring.mem.size(), nullptr), GK_SVC_OK);
    reader.tail = rng() % (1ull << 40);
    const uint64_t head = reader.tail + 1 + rng() % (kData - 1);  // not lapped
    ring.poke<uint64_t>(16, head);
    ring.poke<uint64_t>(24, head + rng() % 64);
    for (int i = 0; i < 50; ++i) {
      size_t len = 0;
      gk_svc_ring_record rec{};
      gk_svc_error e{};
      int got = gk_svc_ring_next(&reader, out.data(), out.size(), &len, &rec, &e);
      if (got < 0) {
        ++errors;
        EXPECT_NE(e.field, nullptr);
        EXPECT_EQ(std::strncmp(e.field, "RING.", 5), 0);
        break;
      }
      if (got == GK_SVC_RING_EMPTY) break;
      ++records;
      EXPECT_LE(len, out.size());
      EXPECT_LE(rec.side, 1);
      EXPECT_LE(rec.stream, 1);
    }
  }
  EXPECT_GT(errors, 150);  // the random records are nearly all refused
  (void)records;
}

// ---- the descriptor ------------------------------------------------------------------------

int ring_memfd(uint32_t data_bytes, unsigned seals, bool init = true) {
  int fd = ::memfd_create("ring-test", MFD_CLOEXEC | MFD_ALLOW_SEALING);
  EXPECT_GE(fd, 0);
  size_t len = gk_svc_ring_size(data_bytes);
  EXPECT_EQ(::ftruncate(fd, static_cast<off_t>(len)), 0);
  if (init) {
    void *mem = ::mmap(nullptr, len, PROT_READ | PROT_WRITE, MAP_SHARED, fd, 0);
    gk_svc_ring_writer w{};
    EXPECT_EQ(gk_svc_ring_init(&w, mem, len, data_bytes), GK_SVC_OK);
    ::munmap(mem, len);
  }
  if (seals != 0) {
    EXPECT_EQ(::fcntl(fd, F_ADD_SEALS, static_cast<int>(seals)), 0);
  }
  return fd;
}

TEST(ServiceRingHostile, RandomStampsGiveATimeAheadOrTheFutexNeverAnythingElse) {
  // The stamps are trusted for timing only: whatever the header holds there, a pace target is
  // 0 (wait on the futex) or a time after now (a sleep bounded by the caller's deadline).
  Ring ring;
  gk_svc_ring_reader reader{};
  ASSERT_EQ(gk_svc_ring_attach(&reader, ring.mem.data(), ring.mem.size(), nullptr), GK_SVC_OK);
  std::mt19937_64 rng(22);
  int64_t now = kT0;
  for (int i = 0; i < 20000; ++i) {
    const size_t k = rng() % 4;
    uint64_t word = rng();
    if (i % 2 == 0) {
      // Near-regular stamps too, so that the grid and period paths run, with seq matching what
      // the reader read (it read nothing: its counts are 0) half of the time.
      const uint64_t us = static_cast<uint64_t>(now / 1000) + rng() % 20000;
      word = (us << 16) | (rng() % 2 == 0 ? 0u : rng() % 0x10000);
    }
    ring.poke<uint64_t>(72 + 8 * k, word);
    now += static_cast<int64_t>(rng() % 20'000'000);
    const int64_t t = gk_svc_ring_pace_target(&reader, now);
    EXPECT_TRUE(t == 0 || t > now) << i;
  }
}

TEST(ServiceRingHostile, OnlyASealedMemfdOfARingsSizeIsMapped) {
  gk_svc_ring_reader reader{};
  gk_svc_error e{};
  // Unsealed: the service could shrink it under the mapping (SIGBUS).
  int fd = ring_memfd(kData, 0);
  EXPECT_NE(gk_svc_ring_map(&reader, fd, &e), GK_SVC_OK);
  EXPECT_STREQ(e.field, "RING.seals");
  ::close(fd);
  // Not a file.
  int pipe_fds[2];
  ASSERT_EQ(::pipe(pipe_fds), 0);
  EXPECT_NE(gk_svc_ring_map(&reader, pipe_fds[0], &e), GK_SVC_OK);
  EXPECT_STREQ(e.field, "RING.fd");
  ::close(pipe_fds[0]);
  ::close(pipe_fds[1]);
  // Too small for any ring.
  fd = ::memfd_create("ring-test", MFD_CLOEXEC);
  ASSERT_EQ(::ftruncate(fd, 4096), 0);
  EXPECT_NE(gk_svc_ring_map(&reader, fd, &e), GK_SVC_OK);
  EXPECT_STREQ(e.field, "RING.size");
  ::close(fd);
  // Sealed, of a ring's size, but not laid out.
  fd = ring_memfd(kData, F_SEAL_SHRINK | F_SEAL_GROW, false);
  EXPECT_NE(gk_svc_ring_map(&reader, fd, &e), GK_SVC_OK);
  EXPECT_STREQ(e.field, "RING.magic");
  ::close(fd);
  // As the service makes it: mapped, and read-only for the reader.
  fd = ring_memfd(kData, F_SEAL_SHRINK | F_SEAL_GROW | F_SEAL_FUTURE_WRITE);
  ASSERT_EQ(gk_svc_ring_map(&reader, fd, &e), GK_SVC_OK);
  EXPECT_EQ(reader.data_bytes, kData);
  EXPECT_EQ(::mmap(nullptr, reader.mem_len, PROT_READ | PROT_WRITE, MAP_SHARED, fd, 0),
            MAP_FAILED);  // F_SEAL_FUTURE_WRITE: no client can map it for writing
  ::close(fd);
  EXPECT_EQ(next(reader).result, GK_SVC_RING_EMPTY);
  gk_svc_ring_unmap(&reader);
  EXPECT_EQ(reader.mem, nullptr);
}

// ---- minor 3: readers announce their futex waits; the writer wakes only when one waits ------

// A waiter page as the service lays it out, in memory the test owns.
struct WaiterPage {
  alignas(64) uint8_t mem[GK_SVC_RING_WAITERS_BYTES] = {};
  WaiterPage() { EXPECT_EQ(gk_svc_ring_waiters_init(mem, sizeof mem), GK_SVC_OK); }
  uint32_t *waiting() { return reinterpret_cast<uint32_t *>(mem + 16); }
};

// The service's writer (samples/service/server.cpp ring_publish()): after each record, a wake
// only when some reader's page says it waits.
struct GatedWriter {
  gk_svc_ring_writer &writer;
  std::vector<const void *> pages;
  uint64_t woke = 0, skipped = 0;
  void publish(uint64_t seq, const std::vector<uint8_t> &wire) {
    ASSERT_EQ(gk_svc_ring_write(&writer, 0, GK_SVC_STREAM_FRAMES, seq, wire.data(), wire.size()),
              GK_SVC_OK);
    bool wake = false;
    for (size_t i = 0; !wake && i < pages.size(); ++i)
      wake = gk_svc_ring_waiters_count(pages[i]) != 0;
    if (wake) {
      gk_svc_ring_wake(&writer);
      ++woke;
    } else {
      ++skipped;
    }
  }
};

TEST(ServiceRingWaiters, AReaderAnnouncesItsFutexWaitAndTheGatedWakeReachesIt) {
  BigRing ring;
  WaiterPage page;
  gk_svc_ring_reader reader{};
  ASSERT_EQ(gk_svc_ring_attach(&reader, ring.mem.data(), ring.mem.size(), nullptr), GK_SVC_OK);
  ASSERT_EQ(gk_svc_ring_waiters_attach(&reader, page.mem, sizeof page.mem, nullptr), GK_SVC_OK);
  reader.pace_lag_ns = -1;  // on the futex
  GatedWriter gated{ring.writer, {page.mem}};
  std::vector<uint8_t> wire = frame_wire(GK_SIDE_LEFT, 1);
  // Nobody waits: the record goes without a wake.
  gated.publish(1, wire);
  EXPECT_EQ(gated.skipped, 1u);
  EXPECT_EQ(next(reader).result, GK_SVC_RING_RECORD);
  std::atomic<int> got{-1};
  const uint32_t seen = gk_svc_ring_wake_word(&reader);
  std::thread t([&] { got = gk_svc_ring_wait(&reader, seen, 20'000'000'000); });
  // Until it announces itself the reader may not be asleep yet; once it has, a record must wake
  // it (it is asleep, or it sees the record when it looks again).
  while (gk_svc_ring_waiters_count(page.mem) == 0) std::this_thread::yield();
  gated.publish(2, wire);
  t.join();
  EXPECT_EQ(got.load(), 1);
  EXPECT_EQ(gated.woke, 1u);
  EXPECT_EQ(reader.announced, 1u);
  EXPECT_EQ(reader.futex_timed_out, 0u);
  EXPECT_EQ(gk_svc_ring_waiters_count(page.mem), 0u);  // lowered after the wait
  EXPECT_EQ(next(reader).result, GK_SVC_RING_RECORD);
}

// A reader as Follower, on the futex at every wait (no pacing), with the wait's deadline far
// beyond the test's length: a wake the gate lost would show as a wait that timed out.
struct GatedFollower {
  gk_svc_ring_reader reader{};
  WaiterPage page;
  uint64_t records = 0, in_order = 0, dropped = 0;
  int64_t timeout_ns = 5'000'000'000;
  void run(uint64_t last) {
    uint64_t previous = 0;
    const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(60);
    while (previous < last && std::chrono::steady_clock::now() < until) {
      uint32_t seen = gk_svc_ring_wake_word(&reader);
      for (Read r = next(reader); r.result == GK_SVC_RING_RECORD; r = next(reader)) {
        ++records;
        dropped += r.record.dropped;
        if (r.record.stream_seq == previous + 1) ++in_order;
        previous = r.record.stream_seq;
      }
      if (previous < last) gk_svc_ring_wait(&reader, seen, timeout_ns);
    }
  }
};

// Writes @p count records through @p gated at random short intervals (none at all a third of
// the time, so that records land while readers are between announcing and sleeping).
void write_gated(GatedWriter &gated, uint64_t count, uint32_t seed) {
  std::vector<uint8_t> wire = frame_wire(GK_SIDE_LEFT, 1);
  std::mt19937 random(seed);
  for (uint64_t seq = 1; seq <= count; ++seq) {
    gated.publish(seq, wire);
    const auto pause_us = random() % 3 == 0 ? 0u : random() % 300u;
    if (pause_us > 0) std::this_thread::sleep_for(std::chrono::microseconds(pause_us));
  }
}

TEST(ServiceRingWaiters, AWriterThatWakesOnlyAnnouncedWaitersLosesNoWake) {
  // Dekker's pattern (docs/service-protocol.md "Waking", 8.): the writer raises `wake` then
  // reads the pages, a reader raises its page then reads `wake`. Thousands of records against
  // readers that wait on the futex each time: no wait may end at its deadline (5 s, beyond the
  // test) and every reader gets every record, while the writer skips the wakes nobody needed.
  BigRing ring;
  constexpr int kReaders = 3;
  constexpr uint64_t kRecords = 3000;
  std::vector<std::unique_ptr<GatedFollower>> readers;
  GatedWriter gated{ring.writer, {}};
  for (int i = 0; i < kReaders; ++i) {
    readers.push_back(std::make_unique<GatedFollower>());
    GatedFollower &f = *readers.back();
    ASSERT_EQ(gk_svc_ring_attach(&f.reader, ring.mem.data(), ring.mem.size(), nullptr), GK_SVC_OK);
    ASSERT_EQ(gk_svc_ring_waiters_attach(&f.reader, f.page.mem, sizeof f.page.mem, nullptr),
              GK_SVC_OK);
    f.reader.pace_lag_ns = -1;
    gated.pages.push_back(f.page.mem);
  }
  std::vector<std::thread> threads;
  for (auto &f : readers) threads.emplace_back([&f] { f->run(kRecords); });
  write_gated(gated, kRecords, 22);
  for (auto &t : threads) t.join();
  for (auto &f : readers) {
    EXPECT_EQ(f->records, kRecords);
    EXPECT_EQ(f->in_order, kRecords);
    EXPECT_EQ(f->dropped, 0u);
    EXPECT_EQ(f->reader.futex_timed_out, 0u);
    EXPECT_GT(f->reader.announced, 0u);
    EXPECT_EQ(gk_svc_ring_waiters_count(f->page.mem), 0u);
  }
  EXPECT_EQ(gated.woke + gated.skipped, kRecords);
  EXPECT_GT(gated.woke, 0u);
}

TEST(ServiceRingWaiters, InLockStepEveryRecordWakesTheReaderThatAnnouncedItself) {
  // The race at its narrowest: each record is written when the one reader has just read the
  // last and is on its way to the futex (announcing, looking again, falling asleep), a random
  // few microseconds later. No other reader passes a wake to cover a lost one, and its deadline
  // (1 s) is far beyond a wake's latency: a wake the gate lost is a wait that timed out.
  BigRing ring;
  constexpr uint64_t kRecords = 2000;
  GatedFollower f;
  ASSERT_EQ(gk_svc_ring_attach(&f.reader, ring.mem.data(), ring.mem.size(), nullptr), GK_SVC_OK);
  ASSERT_EQ(gk_svc_ring_waiters_attach(&f.reader, f.page.mem, sizeof f.page.mem, nullptr),
            GK_SVC_OK);
  f.reader.pace_lag_ns = -1;
  f.timeout_ns = 1'000'000'000;
  GatedWriter gated{ring.writer, {f.page.mem}};
  std::atomic<uint64_t> read_up_to{0};
  std::thread reader([&] {
    uint64_t previous = 0;
    while (previous < kRecords) {
      const uint32_t seen = gk_svc_ring_wake_word(&f.reader);
      for (Read r = next(f.reader); r.result == GK_SVC_RING_RECORD; r = next(f.reader)) {
        ++f.records;
        if (r.record.stream_seq == previous + 1) ++f.in_order;
        previous = r.record.stream_seq;
        read_up_to = previous;
      }
      if (previous < kRecords) gk_svc_ring_wait(&f.reader, seen, f.timeout_ns);
    }
  });
  std::vector<uint8_t> wire = frame_wire(GK_SIDE_LEFT, 1);
  std::mt19937 random(24);
  for (uint64_t seq = 1; seq <= kRecords; ++seq) {
    gated.publish(seq, wire);
    while (read_up_to.load() < seq) std::this_thread::yield();
    const auto pause_ns = random() % 40'000u;
    const auto until = std::chrono::steady_clock::now() + std::chrono::nanoseconds(pause_ns);
    while (std::chrono::steady_clock::now() < until) {
    }
  }
  reader.join();
  EXPECT_EQ(f.records, kRecords);
  EXPECT_EQ(f.in_order, kRecords);
  EXPECT_EQ(f.reader.futex_timed_out, 0u);
  EXPECT_GT(f.reader.announced, 0u);
  EXPECT_GT(gated.woke, 0u);
}

TEST(ServiceRingWaiters, GarbageInOneReadersPageCostsTheOthersNoWakeAndNoRecord) {
  // A hostile client writes anything into its own page, all the time: zero while it waits (the
  // writer then may skip the wake it needed: its own loss, until its deadline) or any count
  // (a wake every record: the writer's cost as before minor 3). The honest readers' pages are
  // theirs alone: they lose no wake (no wait times out) and no record, and neither does the
  // hostile one lose a record (it reads late at worst, at its 10 ms backstop).
  BigRing ring;
  constexpr uint64_t kRecords = 2000;
  GatedWriter gated{ring.writer, {}};
  std::vector<std::unique_ptr<GatedFollower>> readers;
  for (int i = 0; i < 3; ++i) {
    readers.push_back(std::make_unique<GatedFollower>());
    GatedFollower &f = *readers.back();
    ASSERT_EQ(gk_svc_ring_attach(&f.reader, ring.mem.data(), ring.mem.size(), nullptr), GK_SVC_OK);
    ASSERT_EQ(gk_svc_ring_waiters_attach(&f.reader, f.page.mem, sizeof f.page.mem, nullptr),
              GK_SVC_OK);
    f.reader.pace_lag_ns = -1;
    gated.pages.push_back(f.page.mem);
  }
  GatedFollower &hostile = *readers[0];
  hostile.timeout_ns = GK_SVC_RING_BACKSTOP_NS;
  std::atomic<bool> done{false};
  std::thread scribbler([&] {
    std::mt19937 random(7);
    auto *word = reinterpret_cast<std::atomic<uint32_t> *>(hostile.page.waiting());
    while (!done) {
      const uint32_t v = random() % 4 == 0 ? static_cast<uint32_t>(random()) : 0u;
      word->store(v, std::memory_order_relaxed);
      if (random() % 8 == 0) std::this_thread::sleep_for(std::chrono::microseconds(50));
    }
  });
  std::vector<std::thread> threads;
  for (auto &f : readers) threads.emplace_back([&f] { f->run(kRecords); });
  write_gated(gated, kRecords, 23);
  for (auto &t : threads) t.join();
  done = true;
  scribbler.join();
  for (auto &f : readers) {
    EXPECT_EQ(f->records, kRecords);
    EXPECT_EQ(f->in_order, kRecords);
    EXPECT_EQ(f->dropped, 0u);
  }
  for (size_t i = 1; i < readers.size(); ++i) {
    EXPECT_EQ(readers[i]->reader.futex_timed_out, 0u) << "honest reader " << i;
  }
}

TEST(ServiceRingWaiters, AReaderWithoutAPageDoesNotAnnounceAndOnlyAPageIsTaken) {
  BigRing ring;
  gk_svc_ring_reader reader{};
  ASSERT_EQ(gk_svc_ring_attach(&reader, ring.mem.data(), ring.mem.size(), nullptr), GK_SVC_OK);
  EXPECT_EQ(reader.waiters_mem, nullptr);  // minor 1 and 2: no page, no announcement
  EXPECT_EQ(gk_svc_ring_wait(&reader, gk_svc_ring_wake_word(&reader), 1'000'000), 0);
  EXPECT_EQ(reader.announced, 0u);
  EXPECT_EQ(reader.futex_timed_out, 1u);
  // Pages that are not a waiter page of this layout, named by their field.
  std::vector<uint8_t> mem(GK_SVC_RING_WAITERS_BYTES);
  gk_svc_error e{};
  EXPECT_EQ(gk_svc_ring_waiters_attach(&reader, mem.data(), mem.size(), &e), GK_SVC_ERR_FIELD);
  EXPECT_STREQ(e.field, "WAITERS.magic");
  ASSERT_EQ(gk_svc_ring_waiters_init(mem.data(), mem.size()), GK_SVC_OK);
  EXPECT_EQ(gk_svc_ring_waiters_attach(&reader, mem.data(), mem.size() - 8, &e), GK_SVC_ERR_LENGTH);
  EXPECT_STREQ(e.field, "WAITERS.size");
  mem[4] = 2;
  EXPECT_EQ(gk_svc_ring_waiters_attach(&reader, mem.data(), mem.size(), &e), GK_SVC_ERR_VERSION);
  EXPECT_STREQ(e.field, "WAITERS.layout");
  mem[4] = 1;
  mem[9] = 0;  // page_bytes 4096 -> 0
  EXPECT_EQ(gk_svc_ring_waiters_attach(&reader, mem.data(), mem.size(), &e), GK_SVC_ERR_FIELD);
  EXPECT_STREQ(e.field, "WAITERS.page_bytes");
  EXPECT_EQ(reader.waiters_mem, nullptr);
  // The count is trusted for nothing: any value there is a page the reader takes.
  ASSERT_EQ(gk_svc_ring_waiters_init(mem.data(), mem.size()), GK_SVC_OK);
  const uint32_t garbage = 0xFFFFFFFFu;
  std::memcpy(mem.data() + 16, &garbage, 4);
  EXPECT_EQ(gk_svc_ring_waiters_attach(&reader, mem.data(), mem.size(), &e), GK_SVC_OK);
  EXPECT_EQ(gk_svc_ring_waiters_count(mem.data()), garbage);
}

TEST(ServiceRingWaiters, OnlyASealedMemfdOfOnePageIsMappedWritable) {
  BigRing ring;
  gk_svc_ring_reader reader{};
  ASSERT_EQ(gk_svc_ring_attach(&reader, ring.mem.data(), ring.mem.size(), nullptr), GK_SVC_OK);
  gk_svc_error e{};
  const auto page_fd = [](off_t size, int seals, bool laid_out) {
    int fd = ::memfd_create("waiters-test", MFD_CLOEXEC | MFD_ALLOW_SEALING);
    EXPECT_GE(fd, 0);
    EXPECT_EQ(::ftruncate(fd, size), 0);
    if (laid_out && size >= static_cast<off_t>(GK_SVC_RING_WAITERS_BYTES)) {
      void *m =
          ::mmap(nullptr, GK_SVC_RING_WAITERS_BYTES, PROT_READ | PROT_WRITE, MAP_SHARED, fd, 0);
      EXPECT_NE(m, MAP_FAILED);
      EXPECT_EQ(gk_svc_ring_waiters_init(m, GK_SVC_RING_WAITERS_BYTES), GK_SVC_OK);
      ::munmap(m, GK_SVC_RING_WAITERS_BYTES);
    }
    if (seals != 0) {
      EXPECT_EQ(::fcntl(fd, F_ADD_SEALS, seals), 0);
    }
    return fd;
  };
  int fd = page_fd(GK_SVC_RING_WAITERS_BYTES, 0, true);  // unsealed: could be cut (SIGBUS)
  EXPECT_NE(gk_svc_ring_waiters_map(&reader, fd, &e), GK_SVC_OK);
  EXPECT_STREQ(e.field, "WAITERS.seals");
  ::close(fd);
  fd = page_fd(2 * GK_SVC_RING_WAITERS_BYTES, F_SEAL_SHRINK | F_SEAL_GROW, true);
  EXPECT_NE(gk_svc_ring_waiters_map(&reader, fd, &e), GK_SVC_OK);
  EXPECT_STREQ(e.field, "WAITERS.size");
  ::close(fd);
  fd = page_fd(GK_SVC_RING_WAITERS_BYTES, F_SEAL_SHRINK | F_SEAL_GROW, false);
  EXPECT_NE(gk_svc_ring_waiters_map(&reader, fd, &e), GK_SVC_OK);
  EXPECT_STREQ(e.field, "WAITERS.magic");
  ::close(fd);
  int pipe_fds[2];
  ASSERT_EQ(::pipe(pipe_fds), 0);
  EXPECT_NE(gk_svc_ring_waiters_map(&reader, pipe_fds[0], &e), GK_SVC_OK);
  EXPECT_STREQ(e.field, "WAITERS.fd");
  ::close(pipe_fds[0]);
  ::close(pipe_fds[1]);
  EXPECT_EQ(reader.waiters_mem, nullptr);
  // As the service makes it: mapped writable, and what the reader writes the service sees.
  fd = page_fd(GK_SVC_RING_WAITERS_BYTES, F_SEAL_SHRINK | F_SEAL_GROW | F_SEAL_SEAL, true);
  void *service_view =
      ::mmap(nullptr, GK_SVC_RING_WAITERS_BYTES, PROT_READ | PROT_WRITE, MAP_SHARED, fd, 0);
  ASSERT_NE(service_view, MAP_FAILED);
  ASSERT_EQ(gk_svc_ring_waiters_map(&reader, fd, &e), GK_SVC_OK);
  ::close(fd);
  EXPECT_EQ(gk_svc_ring_wait(&reader, gk_svc_ring_wake_word(&reader), 1'000'000), 0);
  EXPECT_EQ(reader.announced, 1u);
  EXPECT_EQ(gk_svc_ring_waiters_count(service_view), 0u);  // raised, then lowered
  reader.waiters_mem[16] = 5;
  EXPECT_EQ(gk_svc_ring_waiters_count(service_view), 5u);
  ::munmap(service_view, GK_SVC_RING_WAITERS_BYTES);
  // The ring is not unmapped here (it is the test's vector): only the page.
  reader.mem = nullptr;
  gk_svc_ring_unmap(&reader);
  EXPECT_EQ(reader.waiters_mem, nullptr);
}

}  // namespace
