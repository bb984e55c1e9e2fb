/* SPDX-License-Identifier: Apache-2.0 */
#include "app/usb_link_mux.h"

void gk_fw_link_mux_init(gk_fw_link_mux *mux, const gk_fw_link *first, const gk_fw_link *second) {
  mux->way[0] = *first;
  mux->way[1] = *second;
  mux->active = 0;
  mux->switches = 0;
}

void gk_fw_link_mux_select(gk_fw_link_mux *mux, unsigned way) {
  if (way >= GK_FW_LINK_MUX_WAYS || way == mux->active) return;
  mux->active = way;
  ++mux->switches;
}

static size_t mux_tx_space(void *ctx) {
  const gk_fw_link_mux *mux = (const gk_fw_link_mux *)ctx;
  const gk_fw_link *l = &mux->way[mux->active];
  return l->tx_space(l->ctx);
}

static void mux_write(void *ctx, const uint8_t *bytes, size_t len) {
  const gk_fw_link_mux *mux = (const gk_fw_link_mux *)ctx;
  const gk_fw_link *l = &mux->way[mux->active];
  l->write(l->ctx, bytes, len);
}

gk_fw_link gk_fw_link_mux_as_link(gk_fw_link_mux *mux) {
  gk_fw_link link;
  link.tx_space = mux_tx_space;
  link.write = mux_write;
  link.ctx = mux;
  return link;
}
