/* SPDX-License-Identifier: Apache-2.0 */
/* The shared-memory ring of the service protocol (gk_service_proto_ring.h, docs/service-protocol.md
 * "The ring"). */
#if defined(__linux__) && !defined(_GNU_SOURCE)
#define _GNU_SOURCE /* syscall() */
#endif
#include "protocol/gk_service_proto_ring.h"

#include <string.h>

#if defined(__linux__)
#include <errno.h>
#include <fcntl.h>
#include <limits.h>
#include <linux/futex.h>
#include <sys/mman.h>
#include <sys/prctl.h>
#include <sys/stat.h>
#include <sys/syscall.h>
#include <time.h>
#include <unistd.h>
#endif

/* Header field offsets (the header's comment). */
#define RING_OFF_MAGIC 0u
#define RING_OFF_LAYOUT 4u
#define RING_OFF_HEADER_BYTES 8u
#define RING_OFF_DATA_BYTES 12u
#define RING_OFF_HEAD 16u
#define RING_OFF_RESERVE 24u
#define RING_OFF_WAKE 32u
#define RING_OFF_SEQ 40u   /* u64 [side][stream]: the last stream_seq committed */
#define RING_OFF_STAMP 72u /* u64 [side][stream]: commit_us << 16 | stream_seq & 0xFFFF */

/* Waiter page field offsets (the header's comment; minor 3). */
#define WAITERS_OFF_MAGIC 0u
#define WAITERS_OFF_LAYOUT 4u
#define WAITERS_OFF_PAGE_BYTES 8u
#define WAITERS_OFF_WAITING 16u

/* The stamp's commit time: microseconds modulo 2^48 (8.9 years of uptime). */
#define RING_STAMP_US_MASK ((UINT64_C(1) << 48) - 1u)
/* The longest run of records of one stream between two looks that still measures its period
 * (a reader that looked less often learns nothing from the interval). */
#define RING_PACE_MAX_RUN 8u

/* The shared words are read and written with the compiler's atomics: head and reserve are the
 * seqlock's sequence (acquire/release), the data between them is copied with memcpy and checked
 * against reserve afterwards (a fence orders the copy before that check). The wake word's
 * increment and the waiter page's `waiting` are sequentially consistent: the writer raises
 * `wake` then reads `waiting`, a reader raises `waiting` then reads `wake` (Dekker's pattern:
 * in the one order of these four, one of the two sees the other's write). */
#if defined(__GNUC__) || defined(__clang__)
#define RING_LOAD64_ACQ(p) __atomic_load_n((const uint64_t *)(p), __ATOMIC_ACQUIRE)
#define RING_LOAD64(p) __atomic_load_n((const uint64_t *)(p), __ATOMIC_RELAXED)
#define RING_STORE64(p, v) __atomic_store_n((uint64_t *)(p), (v), __ATOMIC_RELAXED)
#define RING_STORE64_REL(p, v) __atomic_store_n((uint64_t *)(p), (v), __ATOMIC_RELEASE)
#define RING_LOAD32_ACQ(p) __atomic_load_n((const uint32_t *)(p), __ATOMIC_ACQUIRE)
#define RING_ADD32(p) (__atomic_fetch_add((uint32_t *)(p), 1u, __ATOMIC_SEQ_CST) + 1u)
#define RING_LOAD32_SC(p) __atomic_load_n((const uint32_t *)(p), __ATOMIC_SEQ_CST)
#define RING_RAISE32_SC(p) ((void)__atomic_fetch_add((uint32_t *)(p), 1u, __ATOMIC_SEQ_CST))
#define RING_LOWER32(p) ((void)__atomic_fetch_sub((uint32_t *)(p), 1u, __ATOMIC_RELEASE))
#if defined(__SANITIZE_THREAD__)
/* GCC's ThreadSanitizer refuses fences (-Wtsan): there a sequentially consistent read-modify-
 * write of a word of our own orders as much on the machines it runs on (x86-64, arm64). */
static uint32_t ring_fence_word;
#define RING_FENCE_ACQ() ((void)__atomic_fetch_add(&ring_fence_word, 0u, __ATOMIC_SEQ_CST))
#define RING_FENCE_REL() ((void)__atomic_fetch_add(&ring_fence_word, 0u, __ATOMIC_SEQ_CST))
#else
#define RING_FENCE_ACQ() __atomic_thread_fence(__ATOMIC_ACQUIRE)
#define RING_FENCE_REL() __atomic_thread_fence(__ATOMIC_RELEASE)
#endif
#else
#define RING_LOAD64_ACQ(p) (*(const volatile uint64_t *)(p))
#define RING_LOAD64(p) (*(const volatile uint64_t *)(p))
#define RING_STORE64(p, v) (*(volatile uint64_t *)(p) = (v))
#define RING_STORE64_REL(p, v) (*(volatile uint64_t *)(p) = (v))
#define RING_LOAD32_ACQ(p) (*(const volatile uint32_t *)(p))
#define RING_ADD32(p) (++*(volatile uint32_t *)(p))
#define RING_LOAD32_SC(p) (*(const volatile uint32_t *)(p))
#define RING_RAISE32_SC(p) ((void)++*(volatile uint32_t *)(p))
#define RING_LOWER32(p) ((void)--*(volatile uint32_t *)(p))
#define RING_FENCE_ACQ() ((void)0)
#define RING_FENCE_REL() ((void)0)
#endif

static int is_power_of_two(uint32_t v) { return v != 0 && (v & (v - 1u)) == 0; }

static uint32_t round8(uint32_t v) { return (v + 7u) & ~7u; }

size_t gk_svc_ring_size(uint32_t data_bytes) {
  return (size_t)GK_SVC_RING_HEADER_BYTES + (size_t)data_bytes;
}

gk_svc_result gk_svc_ring_init(gk_svc_ring_writer *writer, void *mem, size_t mem_len,
                               uint32_t data_bytes) {
  uint8_t *m = (uint8_t *)mem;
  uint32_t v;
  if (writer == NULL || m == NULL || !is_power_of_two(data_bytes) ||
      data_bytes < GK_SVC_RING_MIN_DATA || data_bytes > GK_SVC_RING_MAX_DATA ||
      mem_len < gk_svc_ring_size(data_bytes)) {
    return GK_SVC_ERR_INVALID_ARGUMENT;
  }
  memset(m, 0, GK_SVC_RING_HEADER_BYTES);
  v = GK_SVC_RING_MAGIC;
  memcpy(m + RING_OFF_MAGIC, &v, 4);
  v = GK_SVC_RING_LAYOUT;
  memcpy(m + RING_OFF_LAYOUT, &v, 4);
  v = GK_SVC_RING_HEADER_BYTES;
  memcpy(m + RING_OFF_HEADER_BYTES, &v, 4);
  memcpy(m + RING_OFF_DATA_BYTES, &data_bytes, 4);
  writer->mem = m;
  writer->data_bytes = data_bytes;
  writer->head = 0;
  writer->wake = 0;
  return GK_SVC_OK;
}

/* Copies @p n bytes to absolute position @p pos of the data, across its end if need be. */
static void ring_put(uint8_t *data, uint32_t size, uint64_t pos, const void *src, size_t n) {
  uint32_t at = (uint32_t)(pos & (uint64_t)(size - 1u));
  size_t first = n < (size_t)(size - at) ? n : (size_t)(size - at);
  memcpy(data + at, src, first);
  if (first < n) memcpy(data, (const uint8_t *)src + first, n - first);
}

static void ring_get(const uint8_t *data, uint32_t size, uint64_t pos, void *dst, size_t n) {
  uint32_t at = (uint32_t)(pos & (uint64_t)(size - 1u));
  size_t first = n < (size_t)(size - at) ? n : (size_t)(size - at);
  memcpy(dst, data + at, first);
  if (first < n) memcpy((uint8_t *)dst + first, data, n - first);
}

/* CLOCK_MONOTONIC in nanoseconds (0 where there is none: no stamp, no pacing). */
static int64_t ring_now_ns(void) {
#if defined(__linux__)
  struct timespec now;
  clock_gettime(CLOCK_MONOTONIC, &now);
  return (int64_t)now.tv_sec * 1000000000 + (int64_t)now.tv_nsec;
#else
  return 0;
#endif
}

gk_svc_result gk_svc_ring_write(gk_svc_ring_writer *writer, uint8_t side, uint8_t stream,
                                uint64_t stream_seq, const uint8_t *wire, size_t wire_len) {
  return gk_svc_ring_write_at(writer, side, stream, stream_seq, wire, wire_len, ring_now_ns());
}

gk_svc_result gk_svc_ring_write_at(gk_svc_ring_writer *writer, uint8_t side, uint8_t stream,
                                   uint64_t stream_seq, const uint8_t *wire, size_t wire_len,
                                   int64_t commit_ns) {
  uint8_t head[GK_SVC_RING_RECORD_HEADER];
  uint8_t pad[8] = {0};
  uint32_t len32, record;
  uint8_t *data;
  if (writer == NULL || writer->mem == NULL || wire == NULL || wire_len == 0 ||
      wire_len > GK_SVC_MAX_FRAME_BYTES || side > 1 || stream > 1 || stream_seq == 0) {
    return GK_SVC_ERR_INVALID_ARGUMENT;
  }
  len32 = (uint32_t)wire_len;
  record = round8(GK_SVC_RING_RECORD_HEADER + len32);
  memset(head, 0, sizeof head);
  memcpy(head, &len32, 4);
  head[4] = side;
  head[5] = stream;
  memcpy(head + 8, &stream_seq, 8);
  data = writer->mem + GK_SVC_RING_HEADER_BYTES;
  /* Announce the bytes about to be overwritten before touching them: a reader that copied any of
   * them sees reserve past its record and drops the copy. */
  RING_STORE64(writer->mem + RING_OFF_RESERVE, writer->head + record);
  RING_FENCE_REL();
  ring_put(data, writer->data_bytes, writer->head, head, sizeof head);
  ring_put(data, writer->data_bytes, writer->head + GK_SVC_RING_RECORD_HEADER, wire, wire_len);
  if (record > GK_SVC_RING_RECORD_HEADER + len32) {
    ring_put(data, writer->data_bytes, writer->head + GK_SVC_RING_RECORD_HEADER + len32, pad,
             record - GK_SVC_RING_RECORD_HEADER - len32);
  }
  RING_STORE64(writer->mem + RING_OFF_SEQ + 8u * (2u * side + stream), stream_seq);
  if (commit_ns > 0) {
    /* Time and sequence in one word, so that a reader never pairs one record's time with
     * another's number. */
    const uint64_t commit_us = ((uint64_t)commit_ns / 1000u) & RING_STAMP_US_MASK;
    RING_STORE64(writer->mem + RING_OFF_STAMP + 8u * (2u * side + stream),
                 (commit_us << 16) | (stream_seq & 0xFFFFu));
  }
  writer->head += record;
  RING_STORE64_REL(writer->mem + RING_OFF_HEAD, writer->head);
  writer->wake = RING_ADD32(writer->mem + RING_OFF_WAKE);
  return GK_SVC_OK;
}

static gk_svc_result ring_fail(gk_svc_error *error, gk_svc_result result, const char *field,
                               uint32_t offset) {
  if (error != NULL) {
    memset(error, 0, sizeof *error);
    error->result = result;
    error->field = field;
    error->offset = offset;
  }
  return result;
}

/* gk_svc_ring_attach()'s patience with a write in flight: spins, then pauses of 100 us. */
#define RING_ATTACH_SPINS 1000
#define RING_ATTACH_SLEEPS 2500

static void ring_pause(void) {
#if defined(__linux__)
  struct timespec pause_time = {0, 100000};
  (void)nanosleep(&pause_time, NULL);
#endif
}

gk_svc_result gk_svc_ring_attach(gk_svc_ring_reader *reader, const void *mem, size_t mem_len,
                                 gk_svc_error *error) {
  const uint8_t *m = (const uint8_t *)mem;
  uint32_t magic, layout, header_bytes, data_bytes;
  int i;
  if (reader == NULL || m == NULL) {
    return ring_fail(error, GK_SVC_ERR_INVALID_ARGUMENT, "", 0);
  }
  memset(reader, 0, sizeof *reader);
  if (mem_len < GK_SVC_RING_HEADER_BYTES) {
    return ring_fail(error, GK_SVC_ERR_LENGTH, "RING.size", 0);
  }
  memcpy(&magic, m + RING_OFF_MAGIC, 4);
  memcpy(&layout, m + RING_OFF_LAYOUT, 4);
  memcpy(&header_bytes, m + RING_OFF_HEADER_BYTES, 4);
  memcpy(&data_bytes, m + RING_OFF_DATA_BYTES, 4);
  if (magic != GK_SVC_RING_MAGIC) return ring_fail(error, GK_SVC_ERR_FIELD, "RING.magic", 0);
  if (layout != GK_SVC_RING_LAYOUT) {
    return ring_fail(error, GK_SVC_ERR_VERSION, "RING.layout", RING_OFF_LAYOUT);
  }
  if (header_bytes != GK_SVC_RING_HEADER_BYTES) {
    return ring_fail(error, GK_SVC_ERR_FIELD, "RING.header_bytes", RING_OFF_HEADER_BYTES);
  }
  if (!is_power_of_two(data_bytes) || data_bytes < GK_SVC_RING_MIN_DATA ||
      data_bytes > GK_SVC_RING_MAX_DATA || mem_len != gk_svc_ring_size(data_bytes)) {
    return ring_fail(error, GK_SVC_ERR_FIELD, "RING.data_bytes", RING_OFF_DATA_BYTES);
  }
  reader->mem = m;
  reader->mem_len = mem_len;
  reader->data_bytes = data_bytes;
  /* Start at the head with the stream counts as of it, so that a reader overtaken before its
   * first record still counts what it missed. The counts are consistent with the head when no
   * write began meanwhile (reserve still equal to it): the writer raises reserve, writes, sets
   * the count, then raises head. A writer preempted in the middle of a record (a loaded machine)
   * keeps them apart for as long as it is off the CPU: after a short spin the reader sleeps
   * between looks, for up to about 250 ms, before it takes the ring for stuck. */
  for (i = 0; i < RING_ATTACH_SPINS + RING_ATTACH_SLEEPS; ++i) {
    if (i >= RING_ATTACH_SPINS) ring_pause();
    uint64_t head = RING_LOAD64_ACQ(m + RING_OFF_HEAD);
    int k;
    for (k = 0; k < 4; ++k) reader->last_seq[k / 2][k % 2] = RING_LOAD64(m + RING_OFF_SEQ + 8u * k);
    RING_FENCE_ACQ();
    if (RING_LOAD64(m + RING_OFF_RESERVE) == head) {
      reader->tail = head;
      reader->pass_wakes = GK_SVC_RING_PASS_WAKES;
      reader->pace_lag_ns = GK_SVC_RING_PACE_LAG_NS;
      reader->pace_lag_min_ns = GK_SVC_RING_PACE_MIN_LAG_NS;
      for (k = 0; k < 4; ++k) reader->pace[k / 2][k % 2].lag_ns = GK_SVC_RING_PACE_LAG_NS;
      return GK_SVC_OK;
    }
  }
  memset(reader, 0, sizeof *reader);
  return ring_fail(error, GK_SVC_ERR_FIELD, "RING.reserve", RING_OFF_RESERVE);
}

int gk_svc_ring_next(gk_svc_ring_reader *reader, uint8_t *out, size_t capacity, size_t *out_len,
                     gk_svc_ring_record *record, gk_svc_error *error) {
  const uint8_t *data;
  uint64_t head, reserve, seq, last;
  uint8_t rh[GK_SVC_RING_RECORD_HEADER];
  uint32_t wire_len, size;
  uint16_t zero;
  if (reader == NULL || reader->mem == NULL || out == NULL || out_len == NULL || record == NULL) {
    return ring_fail(error, GK_SVC_ERR_INVALID_ARGUMENT, "", 0);
  }
  *out_len = 0;
  memset(record, 0, sizeof *record);
  data = reader->mem + GK_SVC_RING_HEADER_BYTES;
  for (;;) {
    head = RING_LOAD64_ACQ(reader->mem + RING_OFF_HEAD);
    if (head == reader->tail) return GK_SVC_RING_EMPTY;
    if (head < reader->tail) return ring_fail(error, GK_SVC_ERR_FIELD, "RING.head", RING_OFF_HEAD);
    if (head - reader->tail > reader->data_bytes) {
      /* Lapped: what is at tail is gone. Start again at the head (a record boundary). */
      reader->tail = head;
      ++reader->lapped;
      continue;
    }
    ring_get(data, reader->data_bytes, reader->tail, rh, sizeof rh);
    memcpy(&wire_len, rh, 4);
    memcpy(&zero, rh + 6, 2);
    memcpy(&seq, rh + 8, 8);
    if (wire_len == 0 || wire_len > GK_SVC_MAX_FRAME_BYTES || wire_len > capacity ||
        (uint64_t)round8(GK_SVC_RING_RECORD_HEADER + wire_len) > head - reader->tail) {
      /* A torn header reads as anything: only a record that is still intact is refused. */
      RING_FENCE_ACQ();
      reserve = RING_LOAD64(reader->mem + RING_OFF_RESERVE);
      if (reserve - reader->tail > reader->data_bytes) {
        reader->tail = RING_LOAD64_ACQ(reader->mem + RING_OFF_HEAD);
        ++reader->lapped;
        continue;
      }
      return ring_fail(error, GK_SVC_ERR_LENGTH, "RING.record.wire_len", 0);
    }
    ring_get(data, reader->data_bytes, reader->tail + GK_SVC_RING_RECORD_HEADER, out, wire_len);
    RING_FENCE_ACQ();
    reserve = RING_LOAD64(reader->mem + RING_OFF_RESERVE);
    if (reserve < head) return ring_fail(error, GK_SVC_ERR_FIELD, "RING.reserve", RING_OFF_RESERVE);
    if (reserve - reader->tail > reader->data_bytes) {
      /* The writer reached these bytes while they were copied: the copy may be torn. */
      reader->tail = RING_LOAD64_ACQ(reader->mem + RING_OFF_HEAD);
      ++reader->lapped;
      continue;
    }
    /* Intact: now its fields can be judged. */
    if (rh[4] > 1) return ring_fail(error, GK_SVC_ERR_ENUM, "RING.record.side", 4);
    if (rh[5] > 1) return ring_fail(error, GK_SVC_ERR_ENUM, "RING.record.stream", 5);
    if (zero != 0) return ring_fail(error, GK_SVC_ERR_FIELD, "RING.record.reserved", 6);
    last = reader->last_seq[rh[4]][rh[5]];
    if (seq == 0 || seq <= last) {
      return ring_fail(error, GK_SVC_ERR_FIELD, "RING.record.stream_seq", 8);
    }
    size = round8(GK_SVC_RING_RECORD_HEADER + wire_len);
    reader->tail += size;
    reader->last_seq[rh[4]][rh[5]] = seq;
    record->side = rh[4];
    record->stream = rh[5];
    record->stream_seq = seq;
    record->dropped = seq - last - 1; /* last: as of attach when none was read yet */
    *out_len = wire_len;
    return GK_SVC_RING_RECORD;
  }
}

gk_svc_result gk_svc_ring_map(gk_svc_ring_reader *reader, int fd, gk_svc_error *error) {
#if defined(__linux__)
  struct stat st;
  int seals;
  size_t len;
  void *mem;
  gk_svc_result r;
  if (reader == NULL || fd < 0) return ring_fail(error, GK_SVC_ERR_INVALID_ARGUMENT, "", 0);
  memset(reader, 0, sizeof *reader);
  if (fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
    return ring_fail(error, GK_SVC_ERR_FIELD, "RING.fd", 0);
  }
  if (st.st_size < (off_t)gk_svc_ring_size(GK_SVC_RING_MIN_DATA) ||
      st.st_size > (off_t)gk_svc_ring_size(GK_SVC_RING_MAX_DATA)) {
    return ring_fail(error, GK_SVC_ERR_LENGTH, "RING.size", 0);
  }
  seals = fcntl(fd, F_GET_SEALS);
  if (seals < 0 || (seals & F_SEAL_SHRINK) == 0) {
    return ring_fail(error, GK_SVC_ERR_FIELD, "RING.seals", 0);
  }
  len = (size_t)st.st_size;
  /* Mapped in full now: else each page's first read, on the first pass over the ring, is a
   * fault in the reading thread, on the frame's path. */
  mem = mmap(NULL, len, PROT_READ, MAP_SHARED | MAP_POPULATE, fd, 0);
  if (mem == MAP_FAILED) return ring_fail(error, GK_SVC_ERR_FIELD, "RING.mmap", 0);
  r = gk_svc_ring_attach(reader, mem, len, error);
  if (r != GK_SVC_OK) {
    munmap(mem, len);
    memset(reader, 0, sizeof *reader);
  }
  return r;
#else
  (void)reader;
  (void)fd;
  return ring_fail(error, GK_SVC_ERR_INVALID_ARGUMENT, "RING.fd", 0);
#endif
}

void gk_svc_ring_unmap(gk_svc_ring_reader *reader) {
#if defined(__linux__)
  if (reader == NULL) return;
  if (reader->waiters_mem != NULL && reader->waiters_mapped) {
    munmap(reader->waiters_mem, GK_SVC_RING_WAITERS_BYTES);
  }
  reader->waiters_mem = NULL;
  reader->waiters_mapped = 0;
  if (reader->mem == NULL) return;
  munmap((void *)(uintptr_t)reader->mem, reader->mem_len);
  memset(reader, 0, sizeof *reader);
#else
  (void)reader;
#endif
}

gk_svc_result gk_svc_ring_waiters_init(void *mem, size_t mem_len) {
  uint8_t *m = (uint8_t *)mem;
  uint32_t v;
  if (m == NULL || mem_len < GK_SVC_RING_WAITERS_BYTES) return GK_SVC_ERR_INVALID_ARGUMENT;
  memset(m, 0, GK_SVC_RING_WAITERS_BYTES);
  v = GK_SVC_RING_WAITERS_MAGIC;
  memcpy(m + WAITERS_OFF_MAGIC, &v, 4);
  v = GK_SVC_RING_WAITERS_LAYOUT;
  memcpy(m + WAITERS_OFF_LAYOUT, &v, 4);
  v = GK_SVC_RING_WAITERS_BYTES;
  memcpy(m + WAITERS_OFF_PAGE_BYTES, &v, 4);
  return GK_SVC_OK;
}

uint32_t gk_svc_ring_waiters_count(const void *mem) {
  if (mem == NULL) return 0;
  return RING_LOAD32_SC((const uint8_t *)mem + WAITERS_OFF_WAITING);
}

gk_svc_result gk_svc_ring_waiters_attach(gk_svc_ring_reader *reader, void *mem, size_t mem_len,
                                         gk_svc_error *error) {
  const uint8_t *m = (const uint8_t *)mem;
  uint32_t magic, layout, page_bytes;
  if (reader == NULL || reader->mem == NULL || m == NULL) {
    return ring_fail(error, GK_SVC_ERR_INVALID_ARGUMENT, "", 0);
  }
  if (mem_len != GK_SVC_RING_WAITERS_BYTES) {
    return ring_fail(error, GK_SVC_ERR_LENGTH, "WAITERS.size", 0);
  }
  memcpy(&magic, m + WAITERS_OFF_MAGIC, 4);
  memcpy(&layout, m + WAITERS_OFF_LAYOUT, 4);
  memcpy(&page_bytes, m + WAITERS_OFF_PAGE_BYTES, 4);
  if (magic != GK_SVC_RING_WAITERS_MAGIC) {
    return ring_fail(error, GK_SVC_ERR_FIELD, "WAITERS.magic", WAITERS_OFF_MAGIC);
  }
  if (layout != GK_SVC_RING_WAITERS_LAYOUT) {
    return ring_fail(error, GK_SVC_ERR_VERSION, "WAITERS.layout", WAITERS_OFF_LAYOUT);
  }
  if (page_bytes != GK_SVC_RING_WAITERS_BYTES) {
    return ring_fail(error, GK_SVC_ERR_FIELD, "WAITERS.page_bytes", WAITERS_OFF_PAGE_BYTES);
  }
  reader->waiters_mem = (uint8_t *)mem;
  reader->waiters_mapped = 0;
  return GK_SVC_OK;
}

gk_svc_result gk_svc_ring_waiters_map(gk_svc_ring_reader *reader, int fd, gk_svc_error *error) {
#if defined(__linux__)
  struct stat st;
  int seals;
  void *mem;
  gk_svc_result r;
  if (reader == NULL || reader->mem == NULL || fd < 0) {
    return ring_fail(error, GK_SVC_ERR_INVALID_ARGUMENT, "", 0);
  }
  if (fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
    return ring_fail(error, GK_SVC_ERR_FIELD, "WAITERS.fd", 0);
  }
  if (st.st_size != (off_t)GK_SVC_RING_WAITERS_BYTES) {
    return ring_fail(error, GK_SVC_ERR_LENGTH, "WAITERS.size", 0);
  }
  /* Sealed against shrinking, as the ring: else the service could cut the page under the
   * mapping (a SIGBUS in the reader's next announcement). */
  seals = fcntl(fd, F_GET_SEALS);
  if (seals < 0 || (seals & F_SEAL_SHRINK) == 0) {
    return ring_fail(error, GK_SVC_ERR_FIELD, "WAITERS.seals", 0);
  }
  mem = mmap(NULL, GK_SVC_RING_WAITERS_BYTES, PROT_READ | PROT_WRITE, MAP_SHARED | MAP_POPULATE, fd,
             0);
  if (mem == MAP_FAILED) return ring_fail(error, GK_SVC_ERR_FIELD, "WAITERS.mmap", 0);
  r = gk_svc_ring_waiters_attach(reader, mem, GK_SVC_RING_WAITERS_BYTES, error);
  if (r != GK_SVC_OK) {
    munmap(mem, GK_SVC_RING_WAITERS_BYTES);
    return r;
  }
  reader->waiters_mapped = 1;
  return GK_SVC_OK;
#else
  (void)reader;
  (void)fd;
  return ring_fail(error, GK_SVC_ERR_INVALID_ARGUMENT, "WAITERS.fd", 0);
#endif
}

/* Takes in the stamp @p word of one stream, read at @p now_ns: its commit time, the interval
 * since the last one taken in (the period), and where the record fell on the stream's grid.
 * A record on the grid (from 1/8 of a period early to 1/4 late) counts towards steady; the grid
 * follows the commit times' lower envelope there: an earlier record moves it at once, a later
 * one by 1/8 of its lateness, so that a slow drift of the device's clock is followed and the
 * writer's usual jitter does not push the next due time late. A record later than that (the
 * writer's thread scheduled late) leaves the grid where it was: three in a row, or one earlier
 * than the grid, and the rhythm is learnt again. The period is the running mean (gain 1/16) of
 * the intervals within 1/8 of it. The lag (the reader's margin after the due time) follows the
 * lateness of the records on the grid: the level 1 in GK_SVC_RING_PACE_LAG_MISS of them exceed,
 * at most @p max_lag_ns. */
static void pace_learn_again(gk_svc_ring_pace *p, int64_t commit_ns, int64_t interval_ns) {
  p->period_ns =
      interval_ns >= GK_SVC_RING_PACE_MIN_PERIOD_NS && interval_ns <= GK_SVC_RING_PACE_MAX_PERIOD_NS
          ? interval_ns
          : 0;
  p->steady = 0;
  p->late_run = 0;
  p->grid_ns = commit_ns;
}

static void pace_take(gk_svc_ring_pace *p, uint64_t word, int64_t now_ns, int64_t max_lag_ns) {
  uint64_t age_us;
  int64_t commit_ns, interval_ns = 0, predicted_ns, late_ns, off_ns;
  uint32_t run;
  if (word == 0 || word == p->stamp) return;
  /* The commit's age in the stamp's 48-bit microseconds, signed (a commit just after now_ns
   * was read is a little negative). */
  age_us = ((((uint64_t)now_ns / 1000u) & RING_STAMP_US_MASK) - (word >> 16)) & RING_STAMP_US_MASK;
  if (age_us >= (UINT64_C(1) << 47)) {
    commit_ns = now_ns + (int64_t)(((UINT64_C(1) << 48) - age_us) * 1000u);
  } else {
    commit_ns = now_ns - (int64_t)(age_us * 1000u);
  }
  run = (uint32_t)((word - p->stamp) & 0xFFFFu);
  if (p->stamp == 0 || run < 1u || run > RING_PACE_MAX_RUN || commit_ns <= p->commit_ns) {
    pace_learn_again(p, commit_ns, 0); /* a first record, or not seen for too long */
  } else {
    interval_ns = (commit_ns - p->commit_ns) / (int64_t)run;
    if (p->period_ns == 0) {
      pace_learn_again(p, commit_ns, interval_ns);
    } else {
      predicted_ns = p->grid_ns + (int64_t)run * p->period_ns;
      late_ns = commit_ns - predicted_ns;
      off_ns = interval_ns > p->period_ns ? interval_ns - p->period_ns : p->period_ns - interval_ns;
      if (late_ns * GK_SVC_RING_PACE_TOLERANCE < -p->period_ns) {
        pace_learn_again(p, commit_ns, interval_ns); /* early: the rhythm changed */
      } else if (late_ns * 4 > p->period_ns) {
        p->grid_ns = predicted_ns; /* late: the grid stays */
        if (++p->late_run >= 3u) pace_learn_again(p, commit_ns, interval_ns);
      } else {
        if (off_ns * GK_SVC_RING_PACE_TOLERANCE <= p->period_ns) {
          p->period_ns += (interval_ns - p->period_ns) / 16;
        }
        /* The lag, learnt from the lateness of the records on the grid (one later than that is
         * the writer scheduled late: no lag short of a period would cover it). Not above the
         * most the reader uses, so that it comes down as soon as the jitter does. */
        if (late_ns > p->lag_ns) {
          p->lag_ns += (int64_t)(GK_SVC_RING_PACE_LAG_MISS - 1) * GK_SVC_RING_PACE_LAG_STEP_NS;
          if (p->lag_ns > max_lag_ns) p->lag_ns = max_lag_ns;
        } else if (p->lag_ns > 0) {
          p->lag_ns -= GK_SVC_RING_PACE_LAG_STEP_NS;
        }
        p->grid_ns = late_ns < 0 ? commit_ns : predicted_ns + late_ns / 8;
        p->late_run = 0;
        if (p->steady < GK_SVC_RING_PACE_STEADY) ++p->steady;
      }
    }
  }
  p->stamp = word;
  p->commit_ns = commit_ns;
}

int64_t gk_svc_ring_pace_target(gk_svc_ring_reader *reader, int64_t now_ns) {
  int64_t target_ns = 0;
  int k;
  if (reader == NULL || reader->mem == NULL || reader->pace_lag_ns < 0) return 0;
  /* Every stream's stamp first: a decision on one must not leave another's interval unseen. */
  for (k = 0; k < 4; ++k) {
    pace_take(&reader->pace[k / 2][k % 2],
              RING_LOAD64(reader->mem + RING_OFF_STAMP + 8u * (uint32_t)k), now_ns,
              reader->pace_lag_ns);
  }
  for (k = 0; k < 4; ++k) {
    const gk_svc_ring_pace *p = &reader->pace[k / 2][k % 2];
    int64_t due_ns, lag_ns;
    if (p->stamp == 0) continue; /* never stamped: a stream that does not flow, an old writer */
    /* A record stamped that this reader has not read (one being published as it looked):
     * the writer's wake is on its way, the futex takes it. */
    if ((p->stamp & 0xFFFFu) != (reader->last_seq[k / 2][k % 2] & 0xFFFFu)) return 0;
    if (p->period_ns == 0 || p->steady < GK_SVC_RING_PACE_STEADY) {
      if (now_ns - p->commit_ns < GK_SVC_RING_PACE_IDLE_NS) return 0; /* flows, no rhythm */
      continue;
    }
    due_ns = p->grid_ns + p->period_ns;
    lag_ns = p->lag_ns < reader->pace_lag_min_ns ? reader->pace_lag_min_ns : p->lag_ns;
    if (lag_ns > reader->pace_lag_ns) lag_ns = reader->pace_lag_ns;
    if (due_ns + lag_ns > now_ns) {
      if (target_ns == 0 || due_ns + lag_ns < target_ns) target_ns = due_ns + lag_ns;
    } else if (now_ns - due_ns < p->period_ns) {
      return 0; /* overdue: it comes with the writer's wake */
    }
    /* else a whole period overdue: stopped, or dropping; it paces again once steady */
  }
  return target_ns;
}

uint32_t gk_svc_ring_wake_word(const gk_svc_ring_reader *reader) {
  if (reader == NULL || reader->mem == NULL) return 0;
  return RING_LOAD32_ACQ(reader->mem + RING_OFF_WAKE);
}

#if defined(__linux__)
/* The tag of a waiter that saw @p word: one of 32 bits (FUTEX_WAIT_BITSET). */
static uint32_t ring_tag(uint32_t word) { return 1u << (word % 32u); }

/* Wakes up to @p count waiters that have not seen @p word (every tag but its own). Shared, not
 * FUTEX_PRIVATE: the readers are other processes. A wake needs only read access to the word. */
static void ring_wake_behind(const uint8_t *mem, uint32_t word, uint32_t count) {
  (void)syscall(SYS_futex, (const uint32_t *)(mem + RING_OFF_WAKE), FUTEX_WAKE_BITSET, (int)count,
                NULL, NULL, ~ring_tag(word));
}
#endif

void gk_svc_ring_wake(gk_svc_ring_writer *writer) {
#if defined(__linux__)
  if (writer == NULL || writer->mem == NULL) return;
  /* One waiter, whatever their number: the readers pass it on (the header's comment). */
  ring_wake_behind(writer->mem, writer->wake, 1u);
#else
  (void)writer;
#endif
}

void gk_svc_ring_wake_all(gk_svc_ring_writer *writer) {
#if defined(__linux__)
  if (writer == NULL || writer->mem == NULL) return;
  /* Every waiter, whatever its tag: also minor-1 readers, which wait untagged and pass nothing. */
  (void)syscall(SYS_futex, (uint32_t *)(writer->mem + RING_OFF_WAKE), FUTEX_WAKE_BITSET, INT_MAX,
                NULL, NULL, FUTEX_BITSET_MATCH_ANY);
#else
  (void)writer;
#endif
}

#if defined(__linux__)
static struct timespec ring_timespec(int64_t t_ns) {
  struct timespec ts;
  ts.tv_sec = (time_t)(t_ns / 1000000000);
  ts.tv_nsec = (long)(t_ns % 1000000000);
  return ts;
}
#endif

int gk_svc_ring_wait(gk_svc_ring_reader *reader, uint32_t seen, int64_t timeout_ns) {
#if defined(__linux__)
  struct timespec deadline;
  uint32_t now_word;
  int64_t now_ns, deadline_ns, target_ns;
  if (reader == NULL || reader->mem == NULL) return -1;
  if (timeout_ns < 0) timeout_ns = 0;
  now_ns = ring_now_ns();
  deadline_ns = now_ns + timeout_ns;
  now_word = RING_LOAD32_ACQ(reader->mem + RING_OFF_WAKE);
  if (now_word != seen) goto news; /* what FUTEX_WAIT would say at once, without the call */
  /* Paced: the next record is due soon; sleep on this thread's own timer until just after it
   * (no futex wait, so the writer's wake finds nobody to wake) and look. */
  target_ns = gk_svc_ring_pace_target(reader, now_ns);
  if (target_ns > 0) {
    /* Not past the deadline: a record due just after it is then looked for there, and the
     * caller's next wait paces on it. */
    struct timespec target = ring_timespec(target_ns < deadline_ns ? target_ns : deadline_ns);
    (void)clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &target, NULL); /* EINTR: look now */
    now_word = RING_LOAD32_ACQ(reader->mem + RING_OFF_WAKE);
    if (now_word != seen) {
      /* Found by its own timer: this reader was not on the futex, so it has no wake to pass.
       * Whoever is (a reader whose record was late) had the writer's wake for this record and
       * passes it on; a pass from here would be one system call per reader and record that
       * wakes nobody (docs/service-protocol.md "Waking", 6.). */
      ++reader->paced;
      return 1;
    }
    if (target_ns >= deadline_ns) return 0; /* timed out on the timer */
    ++reader->paced_late; /* late, or not coming: the futex, as an unpaced reader */
  }
  /* FUTEX_WAIT_BITSET takes an absolute CLOCK_MONOTONIC deadline. Tagged with what this reader
   * saw, so that a pass from a reader that saw the same newest value never wakes it (no
   * spurious wake from a pass, no ping-pong). */
  deadline = ring_timespec(deadline_ns);
  if (reader->waiters_mem != NULL) {
    /* Announced first, then `wake` looked at again (both sequentially consistent): a writer that
     * raised `wake` before this raise is seen here (no wait: the news), one after it reads the
     * raised count and wakes (docs/service-protocol.md "Waking", 8.). */
    RING_RAISE32_SC(reader->waiters_mem + WAITERS_OFF_WAITING);
    ++reader->announced;
    now_word = RING_LOAD32_SC(reader->mem + RING_OFF_WAKE);
    if (now_word != seen) {
      RING_LOWER32(reader->waiters_mem + WAITERS_OFF_WAITING);
      goto news;
    }
  }
  if (syscall(SYS_futex, (const uint32_t *)(reader->mem + RING_OFF_WAKE), FUTEX_WAIT_BITSET, seen,
              &deadline, NULL, ring_tag(seen)) == 0) {
    ++reader->futex_woken;
  } else if (errno == ETIMEDOUT) {
    ++reader->futex_timed_out;
  }
  if (reader->waiters_mem != NULL) RING_LOWER32(reader->waiters_mem + WAITERS_OFF_WAITING);
  now_word = RING_LOAD32_ACQ(reader->mem + RING_OFF_WAKE);
  if (now_word == seen) return 0; /* spurious, timed out or interrupted: pass nothing */
news:
  /* New records: wake the next readers before reading, so that they read in parallel. Also when
   * this reader was not woken (it timed out, or never slept): it then repairs a chain that a
   * stopped reader broke, and a reader already woken is not in the queue any more. */
  if (reader->pass_wakes > 0) {
    ring_wake_behind(reader->mem, now_word, reader->pass_wakes);
    ++reader->passes;
  }
  return 1;
#else
  (void)reader;
  (void)seen;
  (void)timeout_ns;
  return -1;
#endif
}

void gk_svc_ring_set_timer_slack(void) {
#if defined(__linux__)
  (void)prctl(PR_SET_TIMERSLACK, (unsigned long)GK_SVC_RING_TIMER_SLACK_NS, 0UL, 0UL, 0UL);
#endif
}
