/* SPDX-License-Identifier: Apache-2.0 */
/* OTG_FS device mode at register level, written from RM0090 chapter 35 (35.17.1 core
 * initialisation, 35.17.3 device initialisation, 35.17.5 device programming model) and the
 * register descriptions of 35.16. Endpoints used: 0 (control), 1 IN and 1 OUT (interrupt). */
#include "port/stm32f4/otg_fs.h"

#include <stddef.h>

#include "port/stm32f4/regs.h"
#include "port/stm32f4/system.h"

#define ENDPOINTS 2u /* 0 and 1; the core has 4 */
#define CORE_ENDPOINTS 4u
#define PACKET_MAX 64u
/* Bounded register waits: a core that never answers must not hang the loop (~1 ms each). */
#define SPINS 200000u

/* FIFO RAM is 1.25 KB = 320 words (RM0090 35.11). RX: RM0090 35.11.1 asks at least
 * (4 x control endpoints + 6) + (largest packet / 4 + 1) + (2 x OUT endpoints) + 1
 * = 10 + 17 + 4 + 1 = 32 words; 128 leaves room for several packets while the loop is busy.
 * TX0 and TX1 hold two 64-byte packets each (16 words is the minimum depth). */
#define RX_FIFO_WORDS 128u
#define TX0_FIFO_WORDS 32u
#define TX1_FIFO_WORDS 64u

static uint8_t g_ep0_mps = 64u;
static uint8_t g_setup[8];
static uint8_t g_setup_pending;
static uint8_t g_out[ENDPOINTS][PACKET_MAX];
static uint16_t g_out_len[ENDPOINTS]; /* as the core counted it, may exceed PACKET_MAX */
static uint8_t g_out_pending[ENDPOINTS];

static int wait_clear(volatile uint32_t *reg, uint32_t bits) {
  uint32_t i;
  for (i = 0; i < SPINS; ++i) {
    if ((*reg & bits) == 0) return 0;
  }
  return -1;
}

static int wait_set(volatile uint32_t *reg, uint32_t bits) {
  uint32_t i;
  for (i = 0; i < SPINS; ++i) {
    if ((*reg & bits) == bits) return 0;
  }
  return -1;
}

/* RM0090 35.16.3 GRSTCTL: a TX FIFO flush (fifo 0..3, or 0x10 for all) while the core is not
 * writing to it; the bit clears when done. */
static void flush_tx(uint32_t fifo) {
  OTG_GRSTCTL = OTG_GRSTCTL_TXFFLSH | (fifo << OTG_GRSTCTL_TXFNUM_SHIFT);
  (void)wait_clear(&OTG_GRSTCTL, OTG_GRSTCTL_TXFFLSH);
}

static void flush_rx(void) {
  OTG_GRSTCTL = OTG_GRSTCTL_RXFFLSH;
  (void)wait_clear(&OTG_GRSTCTL, OTG_GRSTCTL_RXFFLSH);
}

static uint32_t ep0_mpsiz(uint8_t mps) {
  switch (mps) {
    case 8:
      return OTG_DEPCTL0_MPSIZ_8;
    case 16:
      return OTG_DEPCTL0_MPSIZ_16;
    case 32:
      return OTG_DEPCTL0_MPSIZ_32;
    default:
      return OTG_DEPCTL0_MPSIZ_64;
  }
}

/* Disables an enabled IN endpoint (35.17.5 "IN endpoint disable"): NAK first, then EPDIS, and
 * wait for EPDISD before its FIFO is flushed. */
static void disable_in(uint8_t ep) {
  if (OTG_DIEPCTL(ep) & OTG_DEPCTL_EPENA) {
    OTG_DIEPCTL(ep) |= OTG_DEPCTL_SNAK;
    (void)wait_set(&OTG_DIEPCTL(ep), OTG_DEPCTL_NAKSTS);
    OTG_DIEPCTL(ep) |= OTG_DEPCTL_EPDIS;
    (void)wait_set(&OTG_DIEPINT(ep), OTG_DEPINT_EPDISD);
    OTG_DIEPINT(ep) = OTG_DEPINT_EPDISD;
  }
  flush_tx(ep);
}

/* ---- the port interface ---- */

static int port_ep_write(void *ctx, uint8_t ep, const uint8_t *data, size_t len) {
  const uint32_t words = (uint32_t)((len + 3u) / 4u);
  uint32_t i;
  (void)ctx;
  if (ep >= ENDPOINTS || len > PACKET_MAX) return -1;
  if (OTG_DIEPCTL(ep) & OTG_DEPCTL_EPENA) return -1; /* the last packet is not taken yet */
  if ((OTG_DTXFSTS(ep) & 0xFFFFu) < words) return -1;
  /* 35.17.5 "Non-periodic IN data transactions": size, then enable, then the data. */
  OTG_DIEPTSIZ(ep) = (1u << OTG_DEPTSIZ_PKTCNT_SHIFT) | (uint32_t)len;
  OTG_DIEPCTL(ep) |= OTG_DEPCTL_EPENA | OTG_DEPCTL_CNAK;
  for (i = 0; i < words; ++i) {
    uint32_t w = 0;
    uint32_t b;
    for (b = 0; b < 4u && i * 4u + b < len; ++b) w |= (uint32_t)data[i * 4u + b] << (8u * b);
    OTG_FIFO(ep) = w;
  }
  return 0;
}

static void port_ep_arm_out(void *ctx, uint8_t ep) {
  (void)ctx;
  if (ep >= ENDPOINTS) return;
  if (OTG_DOEPCTL(ep) & OTG_DEPCTL_EPENA) return; /* armed already */
  if (ep == 0) {
    /* STUPCNT 3: up to three back-to-back SETUPs land without the loop's help. */
    OTG_DOEPTSIZ(0) =
        (3u << OTG_DOEPTSIZ0_STUPCNT_SHIFT) | (1u << OTG_DEPTSIZ_PKTCNT_SHIFT) | g_ep0_mps;
  } else {
    OTG_DOEPTSIZ(ep) = (1u << OTG_DEPTSIZ_PKTCNT_SHIFT) | PACKET_MAX;
  }
  OTG_DOEPCTL(ep) |= OTG_DEPCTL_EPENA | OTG_DEPCTL_CNAK;
}

static void port_ep_cancel_in(void *ctx, uint8_t ep) {
  (void)ctx;
  if (ep < ENDPOINTS) disable_in(ep);
}

static void port_ep_stall(void *ctx, uint8_t ep_addr, int stalled) {
  const uint8_t n = ep_addr & 0x0Fu;
  (void)ctx;
  if (n >= ENDPOINTS) return;
  if (ep_addr & GK_FW_USB_DIR_IN) {
    if (stalled) {
      /* 35.17.5 "Stalling non-isochronous IN endpoints": disable when enabled, set STALL. */
      if (OTG_DIEPCTL(n) & OTG_DEPCTL_EPENA) {
        OTG_DIEPCTL(n) |= OTG_DEPCTL_STALL | OTG_DEPCTL_EPDIS;
        (void)wait_set(&OTG_DIEPINT(n), OTG_DEPINT_EPDISD);
        OTG_DIEPINT(n) = OTG_DEPINT_EPDISD;
        flush_tx(n);
      } else {
        OTG_DIEPCTL(n) |= OTG_DEPCTL_STALL;
      }
    } else {
      OTG_DIEPCTL(n) = (OTG_DIEPCTL(n) & ~(OTG_DEPCTL_STALL | OTG_DEPCTL_EPENA)) |
                       (n != 0 ? OTG_DEPCTL_SD0PID : 0u);
    }
  } else {
    if (stalled) {
      OTG_DOEPCTL(n) |= OTG_DEPCTL_STALL;
    } else {
      OTG_DOEPCTL(n) = (OTG_DOEPCTL(n) & ~(OTG_DEPCTL_STALL | OTG_DEPCTL_EPENA)) |
                       (n != 0 ? OTG_DEPCTL_SD0PID : 0u);
    }
  }
}

static void port_ep_configure(void *ctx, uint8_t ep_addr, uint16_t mps) {
  const uint8_t n = ep_addr & 0x0Fu;
  (void)ctx;
  if (n == 0 || n >= ENDPOINTS) return;
  if (ep_addr & GK_FW_USB_DIR_IN) {
    disable_in(n);
    if (mps != 0) {
      OTG_DIEPCTL(n) = (mps & OTG_DEPCTL_MPSIZ_MASK) | OTG_DEPCTL_EPTYP_INTERRUPT |
                       ((uint32_t)n << OTG_DEPCTL_TXFNUM_SHIFT) | OTG_DEPCTL_SD0PID |
                       OTG_DEPCTL_USBAEP | OTG_DEPCTL_SNAK;
      OTG_DAINTMSK |= OTG_DAINT_IN(n);
    } else {
      OTG_DIEPCTL(n) = OTG_DEPCTL_SNAK;
      OTG_DAINTMSK &= ~OTG_DAINT_IN(n);
    }
  } else {
    g_out_pending[n] = 0;
    if (mps != 0) {
      OTG_DOEPCTL(n) = (mps & OTG_DEPCTL_MPSIZ_MASK) | OTG_DEPCTL_EPTYP_INTERRUPT |
                       OTG_DEPCTL_SD0PID | OTG_DEPCTL_USBAEP | OTG_DEPCTL_SNAK;
      OTG_DAINTMSK |= OTG_DAINT_OUT(n);
    } else {
      /* Not disabled with EPDIS (that needs the global OUT NAK dance of 35.17.5); a NAKing,
       * deactivated endpoint receives nothing either. */
      OTG_DOEPCTL(n) = OTG_DEPCTL_SNAK;
      OTG_DAINTMSK &= ~OTG_DAINT_OUT(n);
    }
  }
}

static void port_set_address(void *ctx, uint8_t address) {
  (void)ctx;
  OTG_DCFG = (OTG_DCFG & ~OTG_DCFG_DAD_MASK) | ((uint32_t)(address & 0x7Fu) << OTG_DCFG_DAD_SHIFT);
}

void gk_fw_otg_fs_port(gk_fw_usb_port *out) {
  out->ep_write = port_ep_write;
  out->ep_arm_out = port_ep_arm_out;
  out->ep_cancel_in = port_ep_cancel_in;
  out->ep_stall = port_ep_stall;
  out->ep_configure = port_ep_configure;
  out->set_address = port_set_address;
  out->address_before_status = 1;
  out->ctx = NULL;
}

/* ---- bring-up ---- */

int gk_fw_otg_fs_init(uint8_t ep0_mps) {
  uint32_t n;
  g_ep0_mps = ep0_mps;
  /* PA11 (DM), PA12 (DP): alternate function 10, very high speed (RM0090 8.3.2, DS8626 table
   * of alternate functions). */
  RCC_AHB1ENR |= RCC_AHB1ENR_GPIOEN(GPIO_PORT_A);
  GPIO_MODER(GPIO_PORT_A) = (GPIO_MODER(GPIO_PORT_A) & ~((3u << 22) | (3u << 24))) |
                            (GPIO_MODE_AF << 22) | (GPIO_MODE_AF << 24);
  GPIO_OSPEEDR(GPIO_PORT_A) |= (GPIO_SPEED_VERY_HIGH << 22) | (GPIO_SPEED_VERY_HIGH << 24);
  GPIO_AFRH(GPIO_PORT_A) =
      (GPIO_AFRH(GPIO_PORT_A) & ~((0xFu << 12) | (0xFu << 16))) | (10u << 12) | (10u << 16);
  RCC_AHB2ENR |= RCC_AHB2ENR_OTGFSEN;

  /* Core soft reset once the AHB master is idle (GRSTCTL); then three PHY clocks. */
  if (wait_set(&OTG_GRSTCTL, OTG_GRSTCTL_AHBIDL) != 0) return -1;
  OTG_GRSTCTL |= OTG_GRSTCTL_CSRST;
  if (wait_clear(&OTG_GRSTCTL, OTG_GRSTCTL_CSRST) != 0) return -1;
  gk_fw_delay_us(3);

  /* Transceiver on; VBUS is not sensed (see otg_fs.h). */
  OTG_GCCFG = OTG_GCCFG_PWRDWN | OTG_GCCFG_NOVBUSSENS;
  /* Device mode forced, full-speed PHY, TRDT 6: the turnaround for an AHB clock of 32 MHz and
   * more (RM0090 GUSBCFG TRDT; the AHB runs at 168 MHz). The forced mode takes 25 ms. */
  OTG_GUSBCFG = (OTG_GUSBCFG & ~(OTG_GUSBCFG_TRDT_MASK | OTG_GUSBCFG_FHMOD | OTG_GUSBCFG_HNPCAP |
                                 OTG_GUSBCFG_SRPCAP)) |
                OTG_GUSBCFG_FDMOD | OTG_GUSBCFG_PHYSEL | (6u << OTG_GUSBCFG_TRDT_SHIFT);
  gk_fw_delay_us(25000);

  /* Device: full speed on the internal PHY, address 0, clocks not gated. Soft-disconnected
   * while the rest is set up. */
  OTG_DCTL |= OTG_DCTL_SDIS;
  OTG_DCFG = OTG_DCFG_DSPD_FS;
  OTG_PCGCCTL = 0;

  /* FIFOs: RX at 0, TX0 after it, TX1 after that (start and depth in words). */
  OTG_GRXFSIZ = RX_FIFO_WORDS;
  OTG_DIEPTXF0 = (TX0_FIFO_WORDS << OTG_FIFO_SIZE_SHIFT) | RX_FIFO_WORDS;
  OTG_DIEPTXF(1) = (TX1_FIFO_WORDS << OTG_FIFO_SIZE_SHIFT) | (RX_FIFO_WORDS + TX0_FIFO_WORDS);
  flush_tx(0x10u);
  flush_rx();

  OTG_DIEPMSK = 0;
  OTG_DOEPMSK = 0;
  OTG_DAINTMSK = 0;
  OTG_DIEPEMPMSK = 0;
  for (n = 0; n < CORE_ENDPOINTS; ++n) {
    OTG_DIEPCTL(n) =
        (OTG_DIEPCTL(n) & OTG_DEPCTL_EPENA) ? (OTG_DEPCTL_EPDIS | OTG_DEPCTL_SNAK) : 0u;
    OTG_DOEPCTL(n) =
        (OTG_DOEPCTL(n) & OTG_DEPCTL_EPENA) ? (OTG_DEPCTL_EPDIS | OTG_DEPCTL_SNAK) : 0u;
    OTG_DIEPTSIZ(n) = 0;
    OTG_DOEPTSIZ(n) = 0;
    OTG_DIEPINT(n) = 0xFFu;
    OTG_DOEPINT(n) = 0xFFu;
  }
  /* Polled: the status bits rise in GINTSTS whatever GINTMSK says; the mask and GAHBCFG's
   * global bit stay off so that no interrupt is raised. */
  OTG_GAHBCFG = 0;
  OTG_GINTMSK = 0;
  OTG_GINTSTS = 0xFFFFFFFFu;
  OTG_DCTL &= ~OTG_DCTL_SDIS; /* connect: D+ pull-up on */
  return 0;
}

/* ---- events ---- */

static void on_usb_reset(gk_fw_usb_device *usb) {
  uint32_t n;
  /* 35.17.5 "Initialization on USB reset": NAK all OUT endpoints, unmask endpoint 0, the
   * endpoint interrupts we use, address 0, endpoint 0 ready for three SETUPs. */
  OTG_DCTL &= ~OTG_DCTL_RWUSIG;
  for (n = 0; n < CORE_ENDPOINTS; ++n) {
    OTG_DOEPCTL(n) |= OTG_DEPCTL_SNAK;
    OTG_DIEPINT(n) = 0xFFu;
    OTG_DOEPINT(n) = 0xFFu;
  }
  for (n = 1; n < CORE_ENDPOINTS; ++n) {
    if (OTG_DIEPCTL(n) & OTG_DEPCTL_EPENA) OTG_DIEPCTL(n) |= OTG_DEPCTL_EPDIS | OTG_DEPCTL_SNAK;
    OTG_DIEPCTL(n) &= ~OTG_DEPCTL_USBAEP;
    OTG_DOEPCTL(n) &= ~OTG_DEPCTL_USBAEP;
  }
  flush_tx(0x10u);
  flush_rx();
  OTG_DAINTMSK = OTG_DAINT_IN(0) | OTG_DAINT_OUT(0);
  OTG_DOEPMSK = OTG_DOEPMSK_STUPM | OTG_DEPMSK_XFRCM;
  OTG_DIEPMSK = OTG_DEPMSK_XFRCM | OTG_DIEPMSK_TOM;
  OTG_DCFG &= ~OTG_DCFG_DAD_MASK;
  g_setup_pending = 0;
  for (n = 0; n < ENDPOINTS; ++n) g_out_pending[n] = 0;
  port_ep_arm_out(NULL, 0);
  gk_fw_usb_device_bus_reset(usb);
}

static void on_enumeration_done(void) {
  /* Full speed is the only speed this core enumerates at in device mode; the endpoint-0 size
   * goes into DIEPCTL0 (DOEPCTL0 follows it) and the global IN NAK is cleared. */
  OTG_DIEPCTL(0) = (OTG_DIEPCTL(0) & ~0x3u) | ep0_mpsiz(g_ep0_mps);
  OTG_DCTL |= OTG_DCTL_CGINAK;
  port_ep_arm_out(NULL, 0);
}

/* One RX FIFO status entry and its data (35.17.5 "Packet read from the RX FIFO"). */
static void read_rx_entry(void) {
  const uint32_t st = OTG_GRXSTSP;
  const uint32_t ep = st & OTG_GRXSTS_EPNUM_MASK;
  const uint32_t bcnt = (st & OTG_GRXSTS_BCNT_MASK) >> OTG_GRXSTS_BCNT_SHIFT;
  const uint32_t pktsts = (st & OTG_GRXSTS_PKTSTS_MASK) >> OTG_GRXSTS_PKTSTS_SHIFT;
  uint8_t *dst = NULL;
  uint32_t cap = 0;
  uint32_t i;
  if (pktsts == OTG_PKTSTS_SETUP_DATA && ep == 0) {
    dst = g_setup; /* back-to-back SETUPs: the last one wins, as USB 2.0 8.5.3 wants */
    cap = sizeof g_setup;
    g_setup_pending = 1;
  } else if (pktsts == OTG_PKTSTS_OUT_DATA && ep < ENDPOINTS) {
    dst = g_out[ep];
    cap = PACKET_MAX;
    g_out_len[ep] = (uint16_t)bcnt;
    g_out_pending[ep] = 1;
  }
  /* Every word of the entry is popped, kept or not, so the FIFO stays in step. */
  for (i = 0; i < (bcnt + 3u) / 4u; ++i) {
    const uint32_t w = OTG_FIFO(0);
    uint32_t b;
    for (b = 0; b < 4u; ++b) {
      const uint32_t at = i * 4u + b;
      if (dst != NULL && at < cap && at < bcnt) dst[at] = (uint8_t)(w >> (8u * b));
    }
  }
}

void gk_fw_otg_fs_poll(gk_fw_usb_device *usb, uint64_t now_us) {
  const uint32_t sts = OTG_GINTSTS;
  uint32_t i;
  if (sts & OTG_GINT_USBRST) {
    OTG_GINTSTS = OTG_GINT_USBRST;
    on_usb_reset(usb);
  }
  if (sts & OTG_GINT_ENUMDNE) {
    OTG_GINTSTS = OTG_GINT_ENUMDNE;
    on_enumeration_done();
  }
  if (sts & OTG_GINT_USBSUSP) {
    OTG_GINTSTS = OTG_GINT_USBSUSP;
    gk_fw_usb_device_suspend(usb);
  }
  if (sts & OTG_GINT_WKUPINT) {
    OTG_GINTSTS = OTG_GINT_WKUPINT;
    gk_fw_usb_device_resume(usb);
  }
  /* Bounded: at most a FIFO's worth of entries per call. */
  for (i = 0; i < 32u && (OTG_GINTSTS & OTG_GINT_RXFLVL); ++i) read_rx_entry();

  if (OTG_GINTSTS & OTG_GINT_OEPINT) {
    const uint32_t daint = OTG_DAINT;
    uint8_t n;
    for (n = 0; n < ENDPOINTS; ++n) {
      uint32_t epint;
      if (!(daint & OTG_DAINT_OUT(n))) continue;
      epint = OTG_DOEPINT(n);
      OTG_DOEPINT(n) = epint; /* write-one-to-clear */
      /* A transfer that completed before a new SETUP arrived is older: deliver it first. */
      if ((epint & OTG_DEPINT_XFRC) && g_out_pending[n]) {
        g_out_pending[n] = 0;
        gk_fw_usb_device_out(usb, n, g_out[n], g_out_len[n], now_us);
      }
      if (n == 0 && (epint & OTG_DOEPINT_STUP) && g_setup_pending) {
        g_setup_pending = 0;
        port_ep_arm_out(NULL, 0); /* the core disabled it; the next SETUP needs STUPCNT */
        gk_fw_usb_device_setup(usb, g_setup, now_us);
      }
    }
  }
  if (OTG_GINTSTS & OTG_GINT_IEPINT) {
    const uint32_t daint = OTG_DAINT;
    uint8_t n;
    for (n = 0; n < ENDPOINTS; ++n) {
      uint32_t epint;
      if (!(daint & OTG_DAINT_IN(n))) continue;
      epint = OTG_DIEPINT(n);
      OTG_DIEPINT(n) = epint;
      if (epint & OTG_DEPINT_XFRC) gk_fw_usb_device_in_done(usb, n);
    }
  }
}
