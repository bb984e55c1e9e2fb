/* SPDX-License-Identifier: Apache-2.0 */
/* End-to-end check against the QEMU image over its USART pty: opens the pty raw, sends
 * GET_INFO and START through the SDK's encoder, decodes what comes back with the SDK's decoder
 * and checks the hello, the GET_INFO reply, the ACK, a run of raw frames against the synthetic
 * motion (every count of every unit, port/sim/arm_motion.h), and a TIME_SYNC exchange. Usage:
 * gk_fw_pty_check PTY [frames]. Exit 0 on success. */
#define _DEFAULT_SOURCE
#include <errno.h>
#include <fcntl.h>
#include <poll.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <termios.h>
#include <time.h>
#include <unistd.h>

#include "port/sim/mpu9250_model.h"
#include "protocol/gk_protocol.h"

static int send_packet(int fd, const gk_proto_packet *p) {
  uint8_t frame[GK_PROTO_MAX_FRAME_BYTES];
  size_t n = 0;
  if (gk_proto_encode(frame, sizeof frame, &n, p) != GK_PROTO_OK) return -1;
  return write(fd, frame, n) == (ssize_t)n ? 0 : -1;
}

static double now_s(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double)ts.tv_sec + (double)ts.tv_nsec * 1e-9;
}

int main(int argc, char **argv) {
  struct termios tio;
  gk_proto_decoder dec;
  gk_proto_packet pkt;
  gk_proto_packet cmd;
  int fd;
  int want = argc > 2 ? atoi(argv[2]) : 20;
  int frames = 0;
  int infos = 0;
  int acked = 0;
  int bad = 0;
  uint32_t first_seq = 0;
  uint64_t first_t = 0;
  const double deadline = now_s() + 10.0;
  double next_send = 0.0;
  int sends = 0;
  uint16_t start_token = 0;
  int synced = 0;
  if (argc < 2) {
    fprintf(stderr, "usage: %s PTY [frames]\n", argv[0]);
    return 2;
  }
  fd = open(argv[1], O_RDWR | O_NOCTTY);
  if (fd < 0) {
    fprintf(stderr, "pty_check: cannot open %s: %s\n", argv[1], strerror(errno));
    return 2;
  }
  if (tcgetattr(fd, &tio) == 0) {
    cfmakeraw(&tio);
    tcsetattr(fd, TCSANOW, &tio);
  }
  gk_proto_decoder_init(&dec);
  memset(&cmd, 0, sizeof cmd);
  /* Commands go out once the hello proved the USART is up (QEMU drops bytes that arrive before
   * the guest enabled its receiver), and again every 0.5 s until acknowledged, as the host's
   * retry rule says (docs/protocol.md "Commands and replies"). */
  while (frames < want && now_s() < deadline) {
    if (infos > 0 && !acked && now_s() >= next_send) {
      cmd.type = GK_PROTO_PKT_CMD_GET_INFO;
      cmd.body.cmd.token = (uint16_t)(0x0100 + sends);
      send_packet(fd, &cmd);
      cmd.type = GK_PROTO_PKT_CMD_START;
      cmd.body.cmd.token = (uint16_t)(0x0200 + sends);
      send_packet(fd, &cmd);
      start_token = cmd.body.cmd.token;
      ++sends;
      next_send = now_s() + 0.5;
    }
    struct pollfd pfd = {fd, POLLIN, 0};
    uint8_t buf[4096];
    const uint8_t *p = buf;
    ssize_t got;
    size_t n;
    if (poll(&pfd, 1, 200) <= 0) continue;
    got = read(fd, buf, sizeof buf);
    if (got <= 0) continue;
    n = (size_t)got;
    while (gk_proto_decoder_next(&dec, &p, &n, &pkt)) {
      if (pkt.type == GK_PROTO_PKT_DEVICE_INFO) {
        const gk_proto_device_info *d = &pkt.body.device_info;
        ++infos;
        printf("DEVICE_INFO token=%u serial=%s units=%u rate=%u Hz\n", d->token, d->serial,
               d->unit_count, d->sample_rate_hz);
        if (d->unit_count != 18 || strcmp(d->serial, "GK-QEMU-0001") != 0) ++bad;
        /* Protocol 1.2: the image's own blob (qemu_main.c) is accepted and applied to every
         * unit, and every unit reports the fuse-ROM ASA its bring-up read. */
        if (d->protocol_minor != GK_PROTO_VERSION_MINOR || d->calib_problem.status != 0) ++bad;
        {
          uint8_t u;
          unsigned asa_valid = 0, applied = 0;
          for (u = 0; u < d->unit_count; ++u) {
            asa_valid += (d->unit_state[u].flags & GK_PROTO_UNIT_STATE_ASA_VALID) != 0;
            applied += d->unit_state[u].calib == GK_PROTO_UNIT_CALIB_APPLIED;
          }
          printf(
              "DEVICE_INFO protocol 1.%u: %u units with ASA (unit 0: %u %u %u), %u calibrated, "
              "blob status %u\n",
              d->protocol_minor, asa_valid, d->unit_state[0].mag_asa[0],
              d->unit_state[0].mag_asa[1], d->unit_state[0].mag_asa[2], applied,
              d->calib_problem.status);
          if (asa_valid != d->unit_count || applied != d->unit_count) ++bad;
        }
        if (infos == 1 && d->token != 0) ++bad; /* the first is the unsolicited hello */
      } else if (pkt.type == GK_PROTO_PKT_ACK) {
        if (pkt.body.ack.token == start_token) acked = 1;
      } else if (pkt.type == GK_PROTO_PKT_RAW_SAMPLES) {
        const gk_proto_raw_samples *s = &pkt.body.raw;
        int16_t a[3];
        int16_t g[3];
        int16_t b[3];
        gk_fw_arm_truth truth;
        uint8_t u;
        if (frames == 0) {
          first_seq = s->seq;
          first_t = s->t_us;
        }
        /* The synthetic source's motion at the frame's device time (port/sim/arm_motion.h, the
         * counts as port/sim/mpu9250_model.h makes them): every axis of every unit. */
        gk_fw_arm_motion_truth(s->t_us, &truth);
        for (u = 0; u < s->unit_count; ++u) {
          unsigned i;
          gk_fw_sim_arm_counts(u, &truth, a, g, b);
          for (i = 0; i < 3; ++i) {
            if (s->units[u].gyro_lsb[i] != g[i] || s->units[u].mag_lsb[i] != b[i] ||
                s->units[u].accel_lsb[i] != a[i]) {
              ++bad;
            }
          }
          if (s->units[u].status != 0) ++bad;
        }
        if (s->unit_count != 18 || s->seq != first_seq + (uint32_t)frames) ++bad;
        ++frames;
        if (frames == want) {
          printf("RAW_SAMPLES %d frames, seq %u..%u, %.1f ms of device time\n", frames, first_seq,
                 s->seq, (double)(s->t_us - first_t) / 1000.0);
        }
      }
    }
  }
  /* Time sync over the emulated link: the echo, and the receive stamp (taken in the RX
   * interrupt at the frame's delimiter) not after the reply stamp. */
  if (frames >= want) {
    const double sync_deadline = now_s() + 3.0;
    memset(&cmd, 0, sizeof cmd);
    cmd.type = GK_PROTO_PKT_CMD_TIME_SYNC;
    cmd.body.time_sync.token = 0x0303;
    cmd.body.time_sync.host_t_ns = -42;
    send_packet(fd, &cmd);
    while (!synced && now_s() < sync_deadline) {
      struct pollfd pfd = {fd, POLLIN, 0};
      uint8_t buf[4096];
      const uint8_t *p = buf;
      ssize_t got;
      size_t n;
      if (poll(&pfd, 1, 200) <= 0) continue;
      got = read(fd, buf, sizeof buf);
      if (got <= 0) continue;
      n = (size_t)got;
      while (gk_proto_decoder_next(&dec, &p, &n, &pkt)) {
        if (pkt.type == GK_PROTO_PKT_TIME_SYNC_REPLY && pkt.body.time_sync_reply.token == 0x0303) {
          const gk_proto_time_sync_reply *t = &pkt.body.time_sync_reply;
          synced = 1;
          printf("TIME_SYNC_REPLY rx=%llu us tx=%llu us (turnaround %llu us)\n",
                 (unsigned long long)t->device_rx_t_us, (unsigned long long)t->device_tx_t_us,
                 (unsigned long long)(t->device_tx_t_us - t->device_rx_t_us));
          if (t->host_t_ns != -42 || t->device_rx_t_us > t->device_tx_t_us ||
              t->device_rx_t_us < first_t) {
            ++bad;
          }
        }
      }
    }
  }
  printf("decoder: frames_ok=%llu crc_errors=%llu framing_errors=%llu seq_gaps=%llu\n",
         (unsigned long long)dec.stats.frames_ok, (unsigned long long)dec.stats.crc_errors,
         (unsigned long long)dec.stats.framing_errors, (unsigned long long)dec.stats.seq_gaps);
  close(fd);
  if (infos < 2 || !acked || frames < want || !synced || bad != 0 || dec.stats.crc_errors != 0) {
    fprintf(stderr, "pty_check: FAILED (infos=%d acked=%d frames=%d/%d synced=%d mismatches=%d)\n",
            infos, acked, frames, want, synced, bad);
    return 1;
  }
  printf("pty_check: OK\n");
  return 0;
}
