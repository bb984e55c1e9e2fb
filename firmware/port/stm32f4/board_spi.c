/* SPDX-License-Identifier: Apache-2.0 */
/* The six SPI strings of the board: strings 0-1 on SPI1 (PA5 SCK, PA6 MISO, PA7 MOSI, AF5),
 * 2-3 on SPI2 (PB13-15, AF5), 4-5 on SPI3 (PC10-12, AF6); each string has its own three
 * chip-select lines (PE0..PE15, PD8, PD9; active low). MPU9250: SPI mode 3, MSB first,
 * 1 MHz for configuration registers, 20 MHz for sensor registers (product spec. 7.5). There is
 * no schematic yet: this pin map is the firmware's proposal for the board. */
#include "port/stm32f4/board_spi.h"

#include "port/stm32f4/regs.h"
#include "port/stm32f4/system.h"

typedef struct cs_pin {
  uint8_t port;
  uint8_t pin;
} cs_pin;

static const cs_pin k_cs[GK_FW_SPI_STRINGS][GK_FW_UNITS_PER_STRING] = {
    {{GPIO_PORT_E, 0}, {GPIO_PORT_E, 1}, {GPIO_PORT_E, 2}},
    {{GPIO_PORT_E, 3}, {GPIO_PORT_E, 4}, {GPIO_PORT_E, 5}},
    {{GPIO_PORT_E, 6}, {GPIO_PORT_E, 7}, {GPIO_PORT_E, 8}},
    {{GPIO_PORT_E, 9}, {GPIO_PORT_E, 10}, {GPIO_PORT_E, 11}},
    {{GPIO_PORT_E, 12}, {GPIO_PORT_E, 13}, {GPIO_PORT_E, 14}},
    {{GPIO_PORT_E, 15}, {GPIO_PORT_D, 8}, {GPIO_PORT_D, 9}},
};

static uint32_t spi_base(uint8_t string) {
  return string < 2 ? SPI1_BASE : (string < 4 ? SPI2_BASE : SPI3_BASE);
}

/* Baud-rate divider exponents: f_PCLK / 2^(BR + 1). SPI1 on APB2 (84 MHz): BR 2 = 10.5 MHz,
 * BR 6 = 656 kHz. SPI2/3 on APB1 (42 MHz): BR 1 = 10.5 MHz, BR 5 = 656 kHz. */
static uint32_t br_bits(uint8_t string, int fast) {
  const uint32_t br = string < 2 ? (fast ? 2u : 6u) : (fast ? 1u : 5u);
  return br << SPI_CR1_BR_SHIFT;
}

static void pin_af(uint8_t port, uint8_t pin, uint32_t af) {
  GPIO_MODER(port) = (GPIO_MODER(port) & ~(3u << (2u * pin))) | (GPIO_MODE_AF << (2u * pin));
  GPIO_OSPEEDR(port) |= GPIO_SPEED_HIGH << (2u * pin);
  if (pin < 8) {
    GPIO_AFRL(port) = (GPIO_AFRL(port) & ~(0xFu << (4u * pin))) | (af << (4u * pin));
  } else {
    GPIO_AFRH(port) = (GPIO_AFRH(port) & ~(0xFu << (4u * (pin - 8u)))) | (af << (4u * (pin - 8u)));
  }
}

static void cs_high(const cs_pin *p) { GPIO_BSRR(p->port) = 1u << p->pin; }
static void cs_low(const cs_pin *p) { GPIO_BSRR(p->port) = 1u << (p->pin + 16u); }

void gk_fw_board_spi_init(void) {
  int s;
  int c;
  RCC_AHB1ENR |= RCC_AHB1ENR_GPIOEN(GPIO_PORT_A) | RCC_AHB1ENR_GPIOEN(GPIO_PORT_B) |
                 RCC_AHB1ENR_GPIOEN(GPIO_PORT_C) | RCC_AHB1ENR_GPIOEN(GPIO_PORT_D) |
                 RCC_AHB1ENR_GPIOEN(GPIO_PORT_E);
  RCC_APB2ENR |= RCC_APB2ENR_SPI1EN;
  RCC_APB1ENR |= RCC_APB1ENR_SPI2EN | RCC_APB1ENR_SPI3EN;
  for (s = 0; s < GK_FW_SPI_STRINGS; ++s) {
    for (c = 0; c < GK_FW_UNITS_PER_STRING; ++c) {
      const cs_pin *p = &k_cs[s][c];
      cs_high(p); /* deselected before the pin becomes an output */
      GPIO_MODER(p->port) =
          (GPIO_MODER(p->port) & ~(3u << (2u * p->pin))) | (GPIO_MODE_OUTPUT << (2u * p->pin));
    }
  }
  pin_af(GPIO_PORT_A, 5, 5);
  pin_af(GPIO_PORT_A, 6, 5);
  pin_af(GPIO_PORT_A, 7, 5);
  pin_af(GPIO_PORT_B, 13, 5);
  pin_af(GPIO_PORT_B, 14, 5);
  pin_af(GPIO_PORT_B, 15, 5);
  pin_af(GPIO_PORT_C, 10, 6);
  pin_af(GPIO_PORT_C, 11, 6);
  pin_af(GPIO_PORT_C, 12, 6);
}

/* Polled full duplex, one byte at a time: 22 bytes at 10.5 MHz take about 17 us, less than an
 * interrupt or DMA set-up per unit would save. Bounded waits: a dead peripheral never hangs. */
#define SPI_SPINS 10000u

static void spi_transfer(void *ctx, uint8_t string, uint8_t cs, const uint8_t *tx, uint8_t *rx,
                         size_t len, int fast) {
  const uint32_t base = spi_base(string);
  const cs_pin *p;
  size_t i;
  (void)ctx;
  if (string >= GK_FW_SPI_STRINGS || cs >= GK_FW_UNITS_PER_STRING) return;
  p = &k_cs[string][cs];
  SPI_CR1(base) = SPI_CR1_CPOL | SPI_CR1_CPHA | SPI_CR1_MSTR | SPI_CR1_SSM | SPI_CR1_SSI |
                  br_bits(string, fast) | SPI_CR1_SPE;
  cs_low(p);
  for (i = 0; i < len; ++i) {
    uint32_t n;
    uint8_t b;
    for (n = 0; n < SPI_SPINS && !(SPI_SR(base) & SPI_SR_TXE); ++n) {
    }
    SPI_DR(base) = tx[i];
    for (n = 0; n < SPI_SPINS && !(SPI_SR(base) & SPI_SR_RXNE); ++n) {
    }
    b = SPI_DR(base);
    if (rx != 0) rx[i] = b;
  }
  {
    uint32_t n;
    for (n = 0; n < SPI_SPINS && (SPI_SR(base) & SPI_SR_BSY); ++n) {
    }
  }
  cs_high(p);
}

static void spi_delay(void *ctx, uint32_t us) {
  (void)ctx;
  gk_fw_delay_us(us);
}

void gk_fw_board_spi_bus(gk_fw_spi_bus *out) {
  out->transfer = spi_transfer;
  out->delay_us = spi_delay;
  out->ctx = 0;
}
