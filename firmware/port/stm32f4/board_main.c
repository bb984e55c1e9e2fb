/* SPDX-License-Identifier: Apache-2.0 */
/* The board image: STM32F405 at 168 MHz, six SPI strings of MPU9250s, USART1 to the
 * Bluetooth module and USB full-speed HID (OTG_FS, PA11/PA12). The device talks on the link
 * the host spoke on last (app/usb_link_mux.h): USART at boot (the hello goes there), USB from
 * the first OUT report on, USART again when USB is reset, suspended or unconfigured. */
#include "app/device.h"
#include "app/hid_link.h"
#include "app/usb_device.h"
#include "app/usb_link_mux.h"
#include "port/stm32f4/board_flash.h"
#include "port/stm32f4/board_spi.h"
#include "port/stm32f4/otg_fs.h"
#include "port/stm32f4/system.h"

/* The Bluetooth module's rate: raw frames at 100 Hz need 36.6 kB/s, so 460800 baud
 * (docs/protocol.md "Bandwidth"); the paper's 115200 suits only compact mode. */
#ifndef GK_FW_UART_BAUD
#define GK_FW_UART_BAUD 460800u
#endif

#define LINK_USART 0u
#define LINK_USB 1u
#define EP0_MPS 64u

static gk_fw_device g_device;
static gk_fw_hid_link g_hid;
static gk_fw_link_mux g_mux;
static gk_fw_usb_device g_usb;

static void host_spoke_usb(void *ctx) { gk_fw_link_mux_select((gk_fw_link_mux *)ctx, LINK_USB); }

int main(void) {
  gk_fw_link uart;
  gk_fw_link hid;
  gk_fw_link link;
  gk_fw_spi_bus bus;
  gk_fw_flash flash;
  gk_fw_usb_port usb_port;
  int usb_on;
  /* Serial and side come from the option bytes once production programs them. */
  const gk_fw_identity identity = {"GK-F405-0000", 0x47460001u, GK_PROTO_SIDE_RIGHT};
  uint8_t rx[64];
  /* Without the PLL there is no 48 MHz USB clock: the board then runs on USART alone. */
  const int clock_ok = gk_fw_clock_init() == 0;
  gk_fw_time_init();
  gk_fw_usart_init(GK_FW_UART_BAUD, GK_FW_APB2_HZ, 1, 0);
  gk_fw_usart_link(&uart);
  gk_fw_hid_link_init(&g_hid);
  hid = gk_fw_hid_link_as_link(&g_hid);
  gk_fw_link_mux_init(&g_mux, &uart, &hid);
  link = gk_fw_link_mux_as_link(&g_mux);
  gk_fw_board_spi_init();
  gk_fw_board_spi_bus(&bus);
  gk_fw_board_flash(&flash);
  gk_fw_device_init(&g_device, &identity, &link, &bus, &flash);
  gk_fw_otg_fs_port(&usb_port);
  gk_fw_usb_device_init(&g_usb, &usb_port, EP0_MPS, identity.serial, &g_hid, &g_device);
  g_usb.on_host_bytes = host_spoke_usb;
  g_usb.on_host_bytes_ctx = &g_mux;
  usb_on = clock_ok && gk_fw_otg_fs_init(EP0_MPS) == 0;
  for (;;) {
    uint64_t rx_us = 0;
    const size_t n = gk_fw_usart_read(rx, sizeof rx, &rx_us);
    if (n > 0) {
      gk_fw_link_mux_select(&g_mux, LINK_USART);
      gk_fw_device_rx(&g_device, rx, n, rx_us, gk_fw_now_us());
    }
    if (usb_on) {
      gk_fw_otg_fs_poll(&g_usb, gk_fw_now_us());
      if (!gk_fw_usb_device_ready(&g_usb)) gk_fw_link_mux_select(&g_mux, LINK_USART);
    }
    (void)gk_fw_device_poll(&g_device, gk_fw_now_us());
    if (usb_on) gk_fw_usb_device_poll(&g_usb, gk_fw_now_us());
    /* Reboot once the reply (the ACK) has left on the link it went to. */
    if (g_device.reboot_requested && gk_fw_usart_tx_idle() &&
        (!gk_fw_usb_device_ready(&g_usb) ||
         (gk_fw_hid_link_pending(&g_hid) == 0 && !g_usb.in_busy))) {
      gk_fw_reboot_to_bootloader();
    }
  }
}
