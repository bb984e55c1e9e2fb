/* The board image: STM32F405 at 168 MHz, six SPI strings of MPU9250s, USART1 to the
 * Bluetooth module. */
#include "app/device.h"
#include "port/stm32f4/board_flash.h"
#include "port/stm32f4/board_spi.h"
#include "port/stm32f4/system.h"

/* The Bluetooth module's rate: raw frames at 100 Hz need 36.6 kB/s, so 460800 baud
 * (docs/protocol.md "Bandwidth"); the paper's 115200 suits only compact mode. */
#ifndef GK_FW_UART_BAUD
#define GK_FW_UART_BAUD 460800u
#endif

static gk_fw_device g_device;

int main(void) {
  gk_fw_link link;
  gk_fw_spi_bus bus;
  gk_fw_flash flash;
  /* Serial and side come from the option bytes once production programs them. */
  const gk_fw_identity identity = {"GK-F405-0000", 0x47460001u, GK_PROTO_SIDE_RIGHT};
  uint8_t rx[64];
  (void)gk_fw_clock_init();
  gk_fw_time_init();
  gk_fw_usart_init(GK_FW_UART_BAUD, GK_FW_APB2_HZ, 1, 0);
  gk_fw_usart_link(&link);
  gk_fw_board_spi_init();
  gk_fw_board_spi_bus(&bus);
  gk_fw_board_flash(&flash);
  gk_fw_device_init(&g_device, &identity, &link, &bus, &flash);
  for (;;) {
    uint64_t rx_us = 0;
    const size_t n = gk_fw_usart_read(rx, sizeof rx, &rx_us);
    if (n > 0) gk_fw_device_rx(&g_device, rx, n, rx_us, gk_fw_now_us());
    (void)gk_fw_device_poll(&g_device, gk_fw_now_us());
    if (g_device.reboot_requested && gk_fw_usart_tx_idle()) gk_fw_reboot_to_bootloader();
  }
}
