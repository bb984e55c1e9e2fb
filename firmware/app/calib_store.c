/* SPDX-License-Identifier: Apache-2.0 */
#include "app/calib_store.h"

#include <string.h>

#include "protocol/gk_protocol.h"

static uint32_t get32(const uint8_t *p) {
  return (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) | ((uint32_t)p[3] << 24);
}

static void put32(uint8_t *p, uint32_t v) {
  p[0] = (uint8_t)v;
  p[1] = (uint8_t)(v >> 8);
  p[2] = (uint8_t)(v >> 16);
  p[3] = (uint8_t)(v >> 24);
}

static uint32_t slot_capacity(const gk_fw_flash *flash) {
  const uint32_t room =
      flash->slot_bytes > GK_FW_CALIB_DATA_OFFSET ? flash->slot_bytes - GK_FW_CALIB_DATA_OFFSET : 0;
  return room < GK_FW_CALIB_CAPACITY ? room : GK_FW_CALIB_CAPACITY;
}

/* CRC-32C of slot data read back in chunks (no RAM copy of the blob). */
static int data_crc(const gk_fw_flash *flash, uint32_t slot, uint32_t len, uint32_t *crc) {
  uint8_t chunk[64];
  uint32_t done = 0;
  uint32_t c = 0;
  while (done < len) {
    const uint32_t n = len - done < sizeof chunk ? len - done : (uint32_t)sizeof chunk;
    if (flash->read(flash->ctx, slot, GK_FW_CALIB_DATA_OFFSET + done, chunk, n) != GK_FW_FLASH_OK) {
      return -1;
    }
    c = gk_proto_crc32c(c, chunk, n);
    done += n;
  }
  *crc = c;
  return 0;
}

int gk_fw_calib_slot_valid(const gk_fw_flash *flash, uint32_t slot, uint32_t *seq,
                           uint32_t *length) {
  uint8_t h[GK_FW_CALIB_HEADER_BYTES];
  uint32_t len;
  uint32_t crc = 0;
  if (flash->read(flash->ctx, slot, 0, h, sizeof h) != GK_FW_FLASH_OK) return 0;
  if (get32(h) != GK_FW_CALIB_MAGIC) return 0;
  if (gk_proto_crc32c(0, h, 16) != get32(h + 16)) return 0;
  len = get32(h + 8);
  if (len > slot_capacity(flash)) return 0;
  if (data_crc(flash, slot, len, &crc) != 0 || crc != get32(h + 12)) return 0;
  *seq = get32(h + 4);
  *length = len;
  return 1;
}

void gk_fw_calib_store_open(gk_fw_calib_store *s, const gk_fw_flash *flash) {
  uint32_t seq[2] = {0, 0};
  uint32_t len[2] = {0, 0};
  int ok0;
  int ok1;
  s->flash = flash;
  s->capacity = slot_capacity(flash);
  ok0 = gk_fw_calib_slot_valid(flash, 0, &seq[0], &len[0]);
  ok1 = gk_fw_calib_slot_valid(flash, 1, &seq[1], &len[1]);
  if (ok0 && ok1) {
    /* Serial-number arithmetic: seq 0 written after 0xFFFFFFFF is newer. */
    s->active = (int32_t)(seq[1] - seq[0]) > 0 ? 1 : 0;
  } else {
    s->active = ok0 ? 0 : (ok1 ? 1 : -1);
  }
  s->seq = s->active >= 0 ? seq[s->active] : 0;
  s->length = s->active >= 0 ? len[s->active] : 0;
}

gk_fw_calib_result gk_fw_calib_store_read(const gk_fw_calib_store *s, uint32_t offset, void *out,
                                          size_t len) {
  if (s->active < 0 || offset > s->length || len > s->length - offset) {
    return GK_FW_CALIB_ERR_RANGE;
  }
  if (len == 0) return GK_FW_CALIB_OK;
  if (s->flash->read(s->flash->ctx, (uint32_t)s->active, GK_FW_CALIB_DATA_OFFSET + offset, out,
                     len) != GK_FW_FLASH_OK) {
    return GK_FW_CALIB_ERR_FLASH;
  }
  return GK_FW_CALIB_OK;
}

gk_fw_calib_result gk_fw_calib_store_write(gk_fw_calib_store *s, const uint8_t *data,
                                           uint32_t len) {
  const uint32_t target = s->active == 0 ? 1u : 0u;
  const uint32_t seq = s->active >= 0 ? s->seq + 1u : 1u;
  uint8_t h[GK_FW_CALIB_HEADER_BYTES];
  uint32_t got_seq = 0;
  uint32_t got_len = 0;
  if (len > s->capacity) return GK_FW_CALIB_ERR_TOO_LARGE;
  if (s->flash->erase(s->flash->ctx, target) != GK_FW_FLASH_OK) return GK_FW_CALIB_ERR_FLASH;
  if (len > 0 && s->flash->program(s->flash->ctx, target, GK_FW_CALIB_DATA_OFFSET, data, len) !=
                     GK_FW_FLASH_OK) {
    return GK_FW_CALIB_ERR_FLASH;
  }
  put32(h, GK_FW_CALIB_MAGIC);
  put32(h + 4, seq);
  put32(h + 8, len);
  put32(h + 12, gk_proto_crc32c(0, data, len));
  put32(h + 16, gk_proto_crc32c(0, h, 16));
  /* The header goes last: until its final byte is programmed the slot is invalid and the old
   * blob in the other slot stays the one that open() picks. */
  if (s->flash->program(s->flash->ctx, target, 0, h, sizeof h) != GK_FW_FLASH_OK) {
    return GK_FW_CALIB_ERR_FLASH;
  }
  if (!gk_fw_calib_slot_valid(s->flash, target, &got_seq, &got_len) || got_seq != seq ||
      got_len != len) {
    return GK_FW_CALIB_ERR_VERIFY;
  }
  s->active = (int)target;
  s->seq = seq;
  s->length = len;
  return GK_FW_CALIB_OK;
}
