/* SPDX-License-Identifier: Apache-2.0 */
/**
 * @file gk_service_proto_ring.h
 * @brief The service protocol's shared-memory ring (minor 1, capability ::GK_SVC_CAP_RING).
 *
 * For clients on the Unix socket the service can write every FRAME and POSE once into a ring in
 * a memfd, instead of one send() per client (docs/service-protocol.md "The ring"). The ring holds
 * the same wire bytes the socket carries (COBS frames with their CRC-32C: one wire format), each
 * in a record:
 *
 *     u32 wire_len, u8 side, u8 stream, u16 zero, u64 stream_seq, wire_len bytes, zeros to 8
 *
 * `stream_seq` counts the messages of that side and stream from 1: a reader that finds a jump
 * was lapped and reports the difference as a gap, exactly as the socket's GAP. The memory:
 *
 *     offset 0   u32 magic ::GK_SVC_RING_MAGIC     offset 16  u64 head (bytes committed)
 *     offset 4   u32 layout ::GK_SVC_RING_LAYOUT   offset 24  u64 reserve (bytes being written)
 *     offset 8   u32 header_bytes                  offset 32  u32 wake (futex word, +1 a commit)
 *     offset 12  u32 data_bytes (a power of two)   offset 40  u64 seq[side][stream] (last written)
 *     offset 72  u64 stamp[side][stream]: (commit_us << 16) | (stream_seq & 0xFFFF) of the last
 *                record written, commit_us its commit time in microseconds of CLOCK_MONOTONIC
 *                modulo 2^48 (0: not stamped, as by a writer before 0.12.2)
 *     header_bytes.. the data, a record at each position modulo data_bytes
 *
 * Fields are in the host's byte order (writer and readers share one machine). One writer (the
 * service; callers serialise its threads), any number of readers that map it read-only. The writer
 * never waits for a reader: it raises `reserve`, writes, raises `head`, raises `wake` and wakes one
 * waiting reader. A reader copies a record out, then checks that `reserve` has not passed its start
 * by more than the data size (seqlock-style): if it has, the copy may be torn and the reader starts
 * again at `head`, counting what it missed by stream_seq.
 *
 * The wake is passed on from reader to reader (docs/service-protocol.md "Waking"), so that the
 * writer's cost per record does not grow with the number of readers: a reader waits on `wake` with
 * the value it saw, tagged with the bit `1 << (seen % 32)` (FUTEX_WAIT_BITSET); the writer, having
 * raised `wake` to `c`, wakes one waiter whose tag is not `1 << (c % 32)` (one that has not seen
 * `c`); every reader that returns from its wait and finds `wake` no longer what it saw wakes up to
 * ::GK_SVC_RING_PASS_WAKES more such waiters before it reads. A reader that finds `wake` unchanged
 * (a spurious wake, a timeout) passes nothing, and a pass never wakes a reader that has seen the
 * newest value, so wakes cannot ping-pong. A reader stopped or killed between its wake and its pass
 * delays the waiters behind it until the writer's next wake (which goes to one of them) or their
 * own timeout (::GK_SVC_RING_BACKSTOP_NS): never a lost record, never a hang.
 *
 * A reader that has learnt the streams' rhythm from the stamps does not wait on the futex at all
 * while they keep it (pacing, docs/service-protocol.md "Waking"): it sleeps on its own timer until
 * a lag after the next record is due (learnt from the records' lateness, at most
 * ::GK_SVC_RING_PACE_LAG_NS), finds it there, reads it without passing a wake on (it was not on
 * the futex), and the writer's wake finds nobody to wake (a system call, no wake-up of another
 * process). Only a record that is late finds it on the futex, as every reader waits today. Pacing
 * is the reader's own business: the stamps are fields of the header's zeros that earlier readers
 * never read, and a reader whose writer does not stamp, or whose streams are irregular, waits as
 * before.
 *
 * The reader trusts nothing in the memory: every length, position and field is bounds-checked
 * against the geometry it validated once when it attached (and keeps), so a hostile or corrupt
 * ring gives a ::gk_svc_result, never an access outside the mapping. The wire bytes then go
 * through the ordinary decoder (CRC, fields).
 *
 * The writer's wake costs a system call per record even when nobody waits (1.1 us; with paced
 * readers most records find nobody on the futex). So since minor 3 a reader announces that it
 * waits, in a memory it may write: its own waiter page (below), a second small memfd the service
 * makes for that client alone and sends with the ring. A reader raises the page's `waiting`
 * before its futex wait and lowers it after; the writer, having raised `wake`, wakes only when
 * some reader's page says it waits, or while any ring reader of minor < 3 (which does not
 * announce) is attached (docs/service-protocol.md "Waking", 8.). The waiter page:
 *
 *     offset 0   u32 magic ::GK_SVC_RING_WAITERS_MAGIC   offset 8   u32 page_bytes (4096)
 *     offset 4   u32 layout ::GK_SVC_RING_WAITERS_LAYOUT offset 12  u32 zero
 *     offset 16  u32 waiting: this client's readers announced on the futex (or about to be)
 *     offset 20.. zeros
 *
 * Each page is one client's: what a hostile client writes in it costs at most a wake per record
 * (a nonzero count) or its own wakes (a zero one), never another client's record.
 *
 * Pure C99 like gk_service_proto.h, with exceptions kept here so that the service, the SDK's
 * client and the tests share them: gk_svc_ring_map() and gk_svc_ring_waiters_map() (fstat,
 * seals, mmap), gk_svc_ring_wake() and gk_svc_ring_wait() (the futex system calls). Linux;
 * elsewhere they report unsupported.
 */
#ifndef GK_PROTOCOL_GK_SERVICE_PROTO_RING_H
#define GK_PROTOCOL_GK_SERVICE_PROTO_RING_H

#include <stddef.h>
#include <stdint.h>

#include "protocol/gk_service_proto.h"

#ifdef __cplusplus
extern "C" {
#endif

/** "GKRG" as a u32 little-endian: the ring's first field. */
#define GK_SVC_RING_MAGIC 0x47524B47u
/** Layout version of the ring memory (this header's). */
#define GK_SVC_RING_LAYOUT 1u
/** Bytes before the data (the header fields, then zeros): one page. */
#define GK_SVC_RING_HEADER_BYTES 4096u
/** Bytes of a record's header (before the wire bytes). */
#define GK_SVC_RING_RECORD_HEADER 16u
/** Smallest and largest data size a reader accepts. */
#define GK_SVC_RING_MIN_DATA (64u * 1024u)
#define GK_SVC_RING_MAX_DATA (64u * 1024u * 1024u)

/** "GKRW" as a u32 little-endian: the waiter page's first field (minor 3). */
#define GK_SVC_RING_WAITERS_MAGIC 0x57524B47u
/** Layout version of the waiter page (this header's). */
#define GK_SVC_RING_WAITERS_LAYOUT 1u
/** Bytes of a waiter page (one page: a memfd of exactly this size). */
#define GK_SVC_RING_WAITERS_BYTES 4096u

/** How many waiters a reader that saw a new record wakes (gk_svc_ring_wait()): a tree of fan-out
 *  4, two levels below the first reader for up to 20 others (gk_service_bench --pass N measures
 *  1, a chain, to all; docs/service.md "Figures"). */
#define GK_SVC_RING_PASS_WAKES 4u
/** The longest a reader should wait on the futex right after a record, so that a reader that
 *  swallowed a wake (stopped or killed between its wake and its pass) delays the others by at
 *  most this when the writer writes nothing more; while records flow, the writer's next wake
 *  repairs the chain sooner. */
#define GK_SVC_RING_BACKSTOP_NS 10000000

/** How long after a record is due a pacing reader's timer wakes it (gk_svc_ring_wait()), at
 *  most: the margin for the writer's jitter (its stream thread's own timer, the engine's work),
 *  traded against the latency it adds when the record is on time (docs/service.md "Pacing").
 *  Within [::GK_SVC_RING_PACE_MIN_LAG_NS, this] each stream's lag is learnt from how late its
 *  records come after their grid time (gk_svc_ring_pace::lag_ns). */
#define GK_SVC_RING_PACE_LAG_NS 50000
/** The shortest lag a reader learns (below it the timer's own wake-up is the margin). */
#define GK_SVC_RING_PACE_MIN_LAG_NS 10000
/** The learnt lag is the level that 1 in ::GK_SVC_RING_PACE_LAG_MISS of a stream's records on
 *  its grid come later than: it falls by ::GK_SVC_RING_PACE_LAG_STEP_NS with each record that
 *  came before it and rises by (::GK_SVC_RING_PACE_LAG_MISS - 1) steps with each one after
 *  (a quantile tracked by steps: at rest the two balance at that share). */
#define GK_SVC_RING_PACE_LAG_MISS 16
#define GK_SVC_RING_PACE_LAG_STEP_NS 1000
/** A reader paces on a stream once this many of its records, since its period was learnt, fell
 *  on its grid (from 1/::GK_SVC_RING_PACE_TOLERANCE of a period early to 1/4 late); one earlier,
 *  or three in a row later, and the period is learnt again (gk_svc_ring_pace_target()). */
#define GK_SVC_RING_PACE_STEADY 4u
#define GK_SVC_RING_PACE_TOLERANCE 8
/** The periods a reader paces on: 0.5 ms (2 kHz) to 200 ms (5 Hz). */
#define GK_SVC_RING_PACE_MIN_PERIOD_NS 500000
#define GK_SVC_RING_PACE_MAX_PERIOD_NS 200000000
/** A stream whose last record is older than this, and which cannot be paced, is taken for
 *  stopped: it no longer keeps the reader on the futex. */
#define GK_SVC_RING_PACE_IDLE_NS 1000000000
/** The timer slack gk_svc_ring_set_timer_slack() gives a reader's thread (Linux's default, 50 us,
 *  would add up to that to each paced wake). */
#define GK_SVC_RING_TIMER_SLACK_NS 1000

/** @brief What a reader learnt of one stream's rhythm from the writer's stamps. */
typedef struct gk_svc_ring_pace {
  uint64_t stamp;    /**< The last stamp word taken in (0: none yet). */
  int64_t commit_ns; /**< Its commit time (CLOCK_MONOTONIC). */
  int64_t grid_ns;   /**< Where that record fell on the stream's grid: the commit times' lower
                          envelope, rising by 1/8 of a late record's lateness. */
  int64_t period_ns; /**< The estimated period (0: none). */
  uint32_t steady;   /**< Records on the grid since it was last learnt (up to the need). */
  uint32_t late_run; /**< Records in a row later than the grid allows. */
  int64_t lag_ns;    /**< The learnt lag: the lateness after the grid time that 1 in
                          ::GK_SVC_RING_PACE_LAG_MISS of its records exceed (attach: the most,
                          ::GK_SVC_RING_PACE_LAG_NS); used within the reader's bounds. */
} gk_svc_ring_pace;

/** @brief What one record said (gk_svc_ring_next()). */
typedef struct gk_svc_ring_record {
  uint8_t side;        /**< A gk_side. */
  uint8_t stream;      /**< A ::gk_svc_stream. */
  uint64_t stream_seq; /**< From 1 per side and stream. */
  uint64_t dropped;    /**< Messages of this side and stream the reader missed before it. */
} gk_svc_ring_record;

/** @brief A reader's state: its copy of the geometry and where it is. Private fields. */
typedef struct gk_svc_ring_reader {
  const uint8_t *mem;          /**< The mapping (read-only). */
  size_t mem_len;              /**< Its length. */
  uint32_t data_bytes;         /**< Validated at attach, never re-read. */
  uint64_t tail;               /**< Next record's position. */
  uint64_t last_seq[2][2];     /**< [side][stream]: the last stream_seq read (0: none yet). */
  uint64_t lapped;             /**< Times the writer overtook this reader. */
  uint32_t pass_wakes;         /**< Waiters woken on when new records came (::GK_SVC_RING_PASS_WAKES
                                    set by attach; 0: pass nothing, only for tests of a reader that
                                    does not play its part). */
  uint64_t passes;             /**< Times gk_svc_ring_wait() passed the wake on. */
  int64_t pace_lag_ns;         /**< The longest lag, ::GK_SVC_RING_PACE_LAG_NS set by attach;
                                    negative: never pace (wait on the futex as a reader before
                                    0.12.2 did). */
  int64_t pace_lag_min_ns;     /**< The shortest, ::GK_SVC_RING_PACE_MIN_LAG_NS set by attach (at
                                    pace_lag_ns or above: a fixed lag of pace_lag_ns, as 0.12.1). */
  gk_svc_ring_pace pace[2][2]; /**< [side][stream]. */
  uint64_t paced;              /**< Waits whose own timer found new records (no futex wait). */
  uint64_t paced_late;      /**< Waits whose own timer found nothing: then waited on the futex. */
  uint64_t futex_woken;     /**< Futex waits ended by a wake (the writer's or a pass). */
  uint8_t *waiters_mem;     /**< This reader's waiter page (minor 3), mapped read-write; NULL: the
                                 reader does not announce its waits (minor 1 and 2). */
  int waiters_mapped;       /**< 1 when gk_svc_ring_waiters_map() mapped it (unmap unmaps it). */
  uint64_t announced;       /**< Futex waits announced in the waiter page. */
  uint64_t futex_timed_out; /**< Futex waits that ended at their deadline (no wake came). */
} gk_svc_ring_reader;

/** @brief What gk_svc_ring_next() found (or a negative ::gk_svc_result: the ring is corrupt). */
typedef enum gk_svc_ring_next_result {
  GK_SVC_RING_EMPTY = 0,  /**< Nothing new. */
  GK_SVC_RING_RECORD = 1, /**< A record: its wire bytes are in the buffer. */
  GK_SVC_RING_NEXT_MAX_ENUM = 0x7FFFFFFF
} gk_svc_ring_next_result;

/** @brief The writer's state: its own copy of the geometry and the head, so that nothing a
 *  reader could write into the memory steers the writer (offsets are taken modulo its size). */
typedef struct gk_svc_ring_writer {
  uint8_t *mem;        /**< The writable mapping. */
  uint32_t data_bytes; /**< A power of two. */
  uint64_t head;       /**< Bytes committed. */
  uint32_t wake;       /**< The wake word as the writer last set it. */
} gk_svc_ring_writer;

/** @brief Bytes of a ring whose data holds @p data_bytes (a power of two). */
size_t gk_svc_ring_size(uint32_t data_bytes);

/** @brief Lays out an empty ring in @p mem (::gk_svc_ring_size() bytes, zeroed) for @p writer.
 *  ::GK_SVC_ERR_INVALID_ARGUMENT for a size that is not a power of two in range, or short memory.
 */
gk_svc_result gk_svc_ring_init(gk_svc_ring_writer *writer, void *mem, size_t mem_len,
                               uint32_t data_bytes);

/** @brief Writes one record and publishes it (one thread at a time: the caller serialises).
 *  @p wire: the encoded message (gk_svc_encode_frame()...), at most ::GK_SVC_MAX_FRAME_BYTES.
 *  Stamps the stream with the commit time (CLOCK_MONOTONIC; Linux, elsewhere no stamp) for the
 *  readers that pace. Does not wake readers: gk_svc_ring_wake() after. */
gk_svc_result gk_svc_ring_write(gk_svc_ring_writer *writer, uint8_t side, uint8_t stream,
                                uint64_t stream_seq, const uint8_t *wire, size_t wire_len);

/** @brief gk_svc_ring_write() with the commit time given: @p commit_ns of CLOCK_MONOTONIC (what
 *  gk_svc_ring_write() reads), or 0 to leave the stream's stamp as it is (a writer that does not
 *  stamp, as before 0.12.2). For tests and tools. */
gk_svc_result gk_svc_ring_write_at(gk_svc_ring_writer *writer, uint8_t side, uint8_t stream,
                                   uint64_t stream_seq, const uint8_t *wire, size_t wire_len,
                                   int64_t commit_ns);

/** @brief Wakes one reader waiting on @p writer's ring that has not seen its last record (one
 *  FUTEX_WAKE_BITSET of 1, whatever the number of readers); that reader passes the wake on
 *  (gk_svc_ring_wait()). One call after any number of gk_svc_ring_write() suffices. */
void gk_svc_ring_wake(gk_svc_ring_writer *writer);

/** @brief Lays out an empty waiter page (minor 3) in @p mem (::GK_SVC_RING_WAITERS_BYTES,
 *  zeroed): the service, for each client it sends the ring with a minor-3 WELCOME.
 *  ::GK_SVC_ERR_INVALID_ARGUMENT for short memory. */
gk_svc_result gk_svc_ring_waiters_init(void *mem, size_t mem_len);

/** @brief The page's `waiting` as the writer reads it, after gk_svc_ring_write() (which raised
 *  `wake`; both sequentially consistent, so that a reader announcing itself meanwhile is seen
 *  here or sees the record: docs/service-protocol.md "Waking", 8.). Any value may come from a
 *  hostile client: nonzero means "wake", nothing else. */
uint32_t gk_svc_ring_waiters_count(const void *mem);

/** @brief Wakes every reader waiting on @p writer's ring (one FUTEX_WAKE_BITSET of INT_MAX, any
 *  tag), as minor 1's writer did: what the service does while any attached ring reader is of
 *  minor < 2, which waits without a tag and does not pass the wake on
 *  (docs/service-protocol.md "Waking"). */
void gk_svc_ring_wake_all(gk_svc_ring_writer *writer);

/** @brief Validates the header of a ring of @p mem_len bytes and starts reading at its head
 *  (what is written after now), with the stream counts as of the head (a reader lapped before its
 *  first record still counts its gap). It waits out a write in flight (a writer preempted in the
 *  middle of a record), up to about 250 ms on Linux; a reserve that never settles on the head:
 *  "RING.reserve".
 * ::GK_SVC_ERR_FIELD with @p error naming the field when the magic, layout, sizes or head do not
 * make a ring of this length. */
gk_svc_result gk_svc_ring_attach(gk_svc_ring_reader *reader, const void *mem, size_t mem_len,
                                 gk_svc_error *error);

/** @brief The next record: copies its wire bytes into @p out (capacity ::GK_SVC_MAX_FRAME_BYTES
 *  suffices) and fills @p record. A lapped reader skips to the head and the record after says how
 *  many it missed (`dropped`). Negative (with @p error): a record that cannot be (a length beyond
 *  the data or the buffer, an unknown side or stream, nonzero reserved bytes, a head that moved
 *  backwards or beyond what was reserved). */
int gk_svc_ring_next(gk_svc_ring_reader *reader, uint8_t *out, size_t capacity, size_t *out_len,
                     gk_svc_ring_record *record, gk_svc_error *error);

/** @brief Maps the ring that @p fd (received with WELCOME) holds, read-only, and attaches
 *  @p reader to it. Refused with a reason in @p error (`field`): not a regular file
 *  ("RING.fd"), a size no ring has ("RING.size"), a memfd not sealed against shrinking
 *  ("RING.seals": a service could otherwise cut the memory under the mapping), a failed mmap
 *  ("RING.mmap"), or what gk_svc_ring_attach() refuses. The caller may close @p fd afterwards.
 *  Linux only (elsewhere ::GK_SVC_ERR_INVALID_ARGUMENT). */
gk_svc_result gk_svc_ring_map(gk_svc_ring_reader *reader, int fd, gk_svc_error *error);

/** @brief Unmaps what gk_svc_ring_map() and gk_svc_ring_waiters_map() mapped (nothing if they
 *  did not). */
void gk_svc_ring_unmap(gk_svc_ring_reader *reader);

/** @brief Gives @p reader (attached) the waiter page at @p mem (::GK_SVC_RING_WAITERS_BYTES,
 *  writable) in which it announces its futex waits from now on (minor 3). Refused with the
 *  field in @p error: "WAITERS.size", "WAITERS.magic", "WAITERS.layout" (::GK_SVC_ERR_VERSION),
 *  "WAITERS.page_bytes". Only the header is checked: `waiting` may hold anything. */
gk_svc_result gk_svc_ring_waiters_attach(gk_svc_ring_reader *reader, void *mem, size_t mem_len,
                                         gk_svc_error *error);

/** @brief Maps the waiter page that @p fd (the second descriptor of a minor-3 WELCOME that
 *  grants the ring) holds, read-write, and gives it to @p reader (mapped already:
 *  gk_svc_ring_map()). Refused as gk_svc_ring_map() refuses ("WAITERS.fd", "WAITERS.size": not
 *  exactly ::GK_SVC_RING_WAITERS_BYTES, "WAITERS.seals", "WAITERS.mmap") or as
 *  gk_svc_ring_waiters_attach(). The caller may close @p fd afterwards. Linux only. */
gk_svc_result gk_svc_ring_waiters_map(gk_svc_ring_reader *reader, int fd, gk_svc_error *error);

/** @brief The wake word's current value: read it before checking for records, then wait on it. */
uint32_t gk_svc_ring_wake_word(const gk_svc_ring_reader *reader);

/** @brief When a pacing reader should look next: takes in the stamps the writer left since the
 *  last call, and returns the CLOCK_MONOTONIC time the stream's lag (its learnt `lag_ns`
 *  within [`pace_lag_min_ns`, `pace_lag_ns`]) after the earliest record due after @p now_ns, or 0
 * when the reader should wait on the futex instead: pacing off, nothing stamped, a stream that had
 * a record within ::GK_SVC_RING_PACE_IDLE_NS but no steady period yet, or a steady stream whose
 * record is overdue (it comes with the writer's wake). A stream one whole period overdue is taken
 * for stopped (it paces again once steady). gk_svc_ring_wait() calls it; the stamps are trusted for
 * nothing but timing (any value gives a time or 0). */
int64_t gk_svc_ring_pace_target(gk_svc_ring_reader *reader, int64_t now_ns);

/** @brief Waits until the wake word is no longer @p seen, or @p timeout_ns pass, then, if the word
 *  is no longer @p seen, passes the wake on before returning: wakes up to `pass_wakes` other
 *  readers that have not seen the new value (the protocol's contract for every reader: one that
 *  does not delays the others). The wait: when gk_svc_ring_pace_target() gives a time, first a
 *  sleep on the thread's own timer until then or the timeout (`paced` if the word moved
 *  meanwhile: new records, and nothing to pass, since this reader was not on the futex; else
 *  `paced_late` before the timeout); then, or else, a futex wait until the timeout, announced in
 *  the waiter page when the reader has one (raised, `wake` looked at again, lowered after; the
 *  ring may be mapped read-only; callers should wait at most ::GK_SVC_RING_BACKSTOP_NS right
 *  after a record). Give the thread a small timer slack first (gk_svc_ring_set_timer_slack()).
 *  Returns 1 (new records: passed on, unless found by the timer), 0 (nothing new: woken
 *  spuriously, timed out or interrupted; passed nothing), or -1 if futexes are not available
 *  here. */
int gk_svc_ring_wait(gk_svc_ring_reader *reader, uint32_t seen, int64_t timeout_ns);

/** @brief Sets the calling thread's timer slack to ::GK_SVC_RING_TIMER_SLACK_NS
 *  (PR_SET_TIMERSLACK), so that a paced wait wakes when it asked to; call it once on the thread
 *  that reads the ring. Linux; elsewhere it does nothing. */
void gk_svc_ring_set_timer_slack(void);

#ifdef __cplusplus
} /* extern "C" */
#endif

#endif /* GK_PROTOCOL_GK_SERVICE_PROTO_RING_H */
