/* SPDX-License-Identifier: Apache-2.0 */
#include "port/stm32f4/system.h"

#include "port/stm32f4/regs.h"

/* ---- clock ------------------------------------------------------------------------------ */

/* Bounded waits: QEMU's RCC is a stub whose ready bits never rise, and a board without its
 * crystal must still boot far enough to report. About 50 ms at 16 MHz. */
#define READY_SPINS 200000u

int gk_fw_clock_init(void) {
  uint32_t i;
  RCC_CR |= RCC_CR_HSEON;
  for (i = 0; i < READY_SPINS && !(RCC_CR & RCC_CR_HSERDY); ++i) {
  }
  if (!(RCC_CR & RCC_CR_HSERDY)) return -1;
  /* 8 MHz / M 8 = 1 MHz; * N 336 = 336 MHz VCO; / P 2 = 168 MHz SYSCLK; / Q 7 = 48 MHz USB. */
  RCC_PLLCFGR = (RCC_PLLCFGR & RCC_PLLCFGR_RESERVED) | (8u << RCC_PLLCFGR_PLLM_SHIFT) |
                (336u << RCC_PLLCFGR_PLLN_SHIFT) | (0u << RCC_PLLCFGR_PLLP_SHIFT) |
                RCC_PLLCFGR_PLLSRC_HSE | (7u << RCC_PLLCFGR_PLLQ_SHIFT);
  RCC_CR |= RCC_CR_PLLON;
  for (i = 0; i < READY_SPINS && !(RCC_CR & RCC_CR_PLLRDY); ++i) {
  }
  if (!(RCC_CR & RCC_CR_PLLRDY)) return -1;
  /* Wait states before the clock goes up (RM0090 3.5.1: 5 WS at 168 MHz and 3.3 V). */
  FLASH_ACR = FLASH_ACR_LATENCY_5WS | FLASH_ACR_PRFTEN | FLASH_ACR_ICEN | FLASH_ACR_DCEN;
  RCC_CFGR = RCC_CFGR_PPRE1_DIV4 | RCC_CFGR_PPRE2_DIV2 | RCC_CFGR_SW_PLL;
  for (i = 0; i < READY_SPINS && (RCC_CFGR & RCC_CFGR_SWS_MASK) != RCC_CFGR_SWS_PLL; ++i) {
  }
  return (RCC_CFGR & RCC_CFGR_SWS_MASK) == RCC_CFGR_SWS_PLL ? 0 : -1;
}

/* ---- time base ---------------------------------------------------------------------------- */

#define TICKS_PER_MS (GK_FW_SYSCLK_HZ / 1000u)
#define TICKS_PER_US (GK_FW_SYSCLK_HZ / 1000000u)

static volatile uint64_t g_ms;

void SysTick_Handler(void) { g_ms = g_ms + 1u; }

void gk_fw_time_init(void) {
  SYST_CSR = 0;
  SYST_RVR = TICKS_PER_MS - 1u;
  SYST_CVR = 0;
  SYST_CSR = SYST_CSR_ENABLE | SYST_CSR_TICKINT | SYST_CSR_CLKSOURCE_CPU;
}

uint64_t gk_fw_now_us(void) {
  uint64_t ms1;
  uint64_t ms2;
  uint32_t val;
  /* Re-read until the millisecond count is stable around the counter read, so a tick between
   * the two reads cannot pair a new count with an old millisecond. */
  uint32_t pending;
  do {
    ms1 = g_ms;
    val = SYST_CVR;
    pending = SCB_ICSR & SCB_ICSR_PENDSTSET;
    ms2 = g_ms;
  } while (ms1 != ms2);
  /* Called from an interrupt that SysTick cannot preempt (the USART's, same priority), a tick
   * may be pending and not yet counted: the counter then reads just after its reload. */
  if (pending && val > TICKS_PER_MS / 2u) ms1 += 1u;
  return ms1 * 1000u + (uint64_t)((TICKS_PER_MS - 1u - val) / TICKS_PER_US);
}

void gk_fw_delay_us(uint32_t us) {
  const uint64_t end = gk_fw_now_us() + us;
  while (gk_fw_now_us() < end) {
  }
}

/* ---- reset and bootloader ------------------------------------------------------------------ */

#define BOOTLOADER_REQUEST 0xB00710ADu
/* Survives a system reset: .noinit is neither copied nor zeroed by Reset_Handler. */
__attribute__((section(".noinit"))) static volatile uint32_t g_boot_request;

void gk_fw_system_reset(void) {
  __asm volatile("dsb" ::: "memory");
  SCB_AIRCR = SCB_AIRCR_VECTKEY | SCB_AIRCR_SYSRESETREQ;
  for (;;) {
  }
}

void gk_fw_reboot_to_bootloader(void) {
  g_boot_request = BOOTLOADER_REQUEST;
  gk_fw_system_reset();
}

void gk_fw_early_boot(void) {
  if (g_boot_request == BOOTLOADER_REQUEST) {
    /* Straight after reset, with every peripheral at its reset state, as the system bootloader
     * expects (AN2606): its stack pointer and reset vector are the first two words. */
    const uint32_t sp = GK_REG(SYSTEM_MEMORY_BASE);
    const uint32_t entry = GK_REG(SYSTEM_MEMORY_BASE + 4u);
    g_boot_request = 0;
    __asm volatile("msr msp, %0\n bx %1" : : "r"(sp), "r"(entry) : "memory");
  }
}

/* ---- USART1 ---------------------------------------------------------------------------------- */

#define TX_RING 2048u /* five raw frames: rides out a slow link for 50 ms at 100 Hz */
#define RX_RING 1024u
static uint8_t g_tx[TX_RING];
static volatile uint32_t g_tx_head; /* written by thread code */
static volatile uint32_t g_tx_tail; /* written by the interrupt */
static uint8_t g_rx[RX_RING];
static volatile uint32_t g_rx_head; /* written by the interrupt */
static volatile uint32_t g_rx_tail;
static volatile uint32_t g_rx_lost;
/* Device clock of each received 0x00 (frame delimiter), in arrival order. */
#define DELIM_RING 16u
static volatile uint64_t g_delim_us[DELIM_RING];
static volatile uint32_t g_delim_head;
static volatile uint32_t g_delim_tail;
static int g_polled_tx;

void USART1_IRQHandler(void) {
  uint32_t sr = USART_SR(USART1_BASE);
  if (sr & (USART_SR_RXNE | USART_SR_ORE)) {
    const uint8_t b = (uint8_t)USART_DR(USART1_BASE); /* reading DR also clears ORE */
    const uint32_t next = (g_rx_head + 1u) % RX_RING;
    if (sr & USART_SR_ORE) g_rx_lost = g_rx_lost + 1u;
    if (next == g_rx_tail) {
      g_rx_lost = g_rx_lost + 1u;
    } else {
      g_rx[g_rx_head] = b;
      g_rx_head = next;
      if (b == 0) {
        const uint32_t dnext = (g_delim_head + 1u) % DELIM_RING;
        if (dnext != g_delim_tail) {
          g_delim_us[g_delim_head] = gk_fw_now_us();
          g_delim_head = dnext;
        }
      }
    }
  }
  if ((USART_CR1(USART1_BASE) & USART_CR1_TXEIE) && (sr & USART_SR_TXE)) {
    if (g_tx_tail == g_tx_head) {
      USART_CR1(USART1_BASE) &= ~USART_CR1_TXEIE;
    } else {
      USART_DR(USART1_BASE) = g_tx[g_tx_tail];
      g_tx_tail = (g_tx_tail + 1u) % TX_RING;
    }
  }
}

void gk_fw_usart_init(uint32_t baud, uint32_t pclk_hz, int configure_pins, int polled_tx) {
  g_polled_tx = polled_tx;
  RCC_APB2ENR |= RCC_APB2ENR_USART1EN;
  if (configure_pins) {
    RCC_AHB1ENR |= RCC_AHB1ENR_GPIOEN(GPIO_PORT_A);
    /* PA9, PA10: alternate function 7 (USART1), pull-up on RX so a loose cable reads idle. */
    GPIO_MODER(GPIO_PORT_A) = (GPIO_MODER(GPIO_PORT_A) & ~((3u << 18) | (3u << 20))) |
                              (GPIO_MODE_AF << 18) | (GPIO_MODE_AF << 20);
    GPIO_PUPDR(GPIO_PORT_A) = (GPIO_PUPDR(GPIO_PORT_A) & ~(3u << 20)) | (GPIO_PULL_UP << 20);
    GPIO_AFRH(GPIO_PORT_A) =
        (GPIO_AFRH(GPIO_PORT_A) & ~((0xFu << 4) | (0xFu << 8))) | (7u << 4) | (7u << 8);
  }
  /* 16x oversampling: BRR = f_PCLK / baud holds mantissa and 4-bit fraction (RM0090 30.3.4). */
  USART_BRR(USART1_BASE) = (pclk_hz + baud / 2u) / baud;
  USART_CR1(USART1_BASE) = USART_CR1_UE | USART_CR1_TE | USART_CR1_RE | USART_CR1_RXNEIE;
  NVIC_ISER(USART1_IRQn / 32) = 1u << (USART1_IRQn % 32);
}

static size_t usart_tx_space(void *ctx) {
  (void)ctx;
  return (TX_RING - 1u) - ((g_tx_head - g_tx_tail + TX_RING) % TX_RING);
}

static void usart_write(void *ctx, const uint8_t *bytes, size_t len) {
  size_t i;
  (void)ctx;
  for (i = 0; i < len; ++i) {
    g_tx[g_tx_head] = bytes[i];
    g_tx_head = (g_tx_head + 1u) % TX_RING;
  }
  if (g_polled_tx) {
    gk_fw_usart_service();
  } else {
    USART_CR1(USART1_BASE) |= USART_CR1_TXEIE;
  }
}

void gk_fw_usart_service(void) {
  uint32_t spins = 0;
  if (!g_polled_tx) return;
  /* Bounded: a TXE that never rises (a stub) costs at most this many reads per call. */
  while (g_tx_tail != g_tx_head && spins < 100000u) {
    if (USART_SR(USART1_BASE) & USART_SR_TXE) {
      USART_DR(USART1_BASE) = g_tx[g_tx_tail];
      g_tx_tail = (g_tx_tail + 1u) % TX_RING;
    } else {
      ++spins;
    }
  }
}

void gk_fw_usart_link(gk_fw_link *out) {
  out->tx_space = usart_tx_space;
  out->write = usart_write;
  out->ctx = 0;
}

size_t gk_fw_usart_read(uint8_t *out, size_t capacity, uint64_t *rx_us) {
  size_t n = 0;
  *rx_us = gk_fw_now_us();
  while (n < capacity && g_rx_tail != g_rx_head) {
    const uint8_t b = g_rx[g_rx_tail];
    out[n++] = b;
    g_rx_tail = (g_rx_tail + 1u) % RX_RING;
    if (b == 0) {
      /* Stop at a delimiter so the chunk's stamp is that frame's receive time. A stamp can be
       * missing only if more than 16 delimiters were pending: then "now" stands in. */
      if (g_delim_tail != g_delim_head) {
        *rx_us = g_delim_us[g_delim_tail];
        g_delim_tail = (g_delim_tail + 1u) % DELIM_RING;
      }
      break;
    }
  }
  return n;
}

int gk_fw_usart_tx_idle(void) {
  return g_tx_head == g_tx_tail && (USART_SR(USART1_BASE) & USART_SR_TC) != 0;
}

uint32_t gk_fw_usart_rx_lost(void) { return g_rx_lost; }
