/* SPDX-License-Identifier: Apache-2.0 */
/* STM32F405/407 and Cortex-M4 registers used by the board and QEMU ports, written from ST's
 * RM0090 (rev. 19: memory map 2.3, RCC 7.3, GPIO 8.4, SPI 28.5, USART 30.6, flash 3.9, OTG_FS
 * 35.16) and
 * ARM's Cortex-M4 Devices Generic User Guide (SysTick 4.4, SCB 4.3, NVIC 4.2). Only what the
 * ports touch is here. Registers are reached through volatile pointers built from base + offset,
 * so no layout struct has to match the silicon's padding. */
#ifndef GK_FW_STM32F4_REGS_H
#define GK_FW_STM32F4_REGS_H

#include <stdint.h>

#define GK_REG(addr) (*(volatile uint32_t *)(uintptr_t)(addr))
#define GK_REG8(addr) (*(volatile uint8_t *)(uintptr_t)(addr))

/* ---- memory map (RM0090 table 1) ---- */
#define FLASH_BASE 0x08000000u
#define SRAM1_BASE 0x20000000u
#define CCM_BASE 0x10000000u
#define SYSTEM_MEMORY_BASE 0x1FFF0000u /* ST's built-in USART/USB DFU bootloader */

#define TIM2_BASE 0x40000000u
#define SPI2_BASE 0x40003800u
#define SPI3_BASE 0x40003C00u
#define USART2_BASE 0x40004400u
#define USART1_BASE 0x40011000u
#define SPI1_BASE 0x40013000u
#define GPIOA_BASE 0x40020000u
#define GPIO_STRIDE 0x400u /* GPIOB = GPIOA + 0x400 ... GPIOI */
#define RCC_BASE 0x40023800u
#define FLASH_R_BASE 0x40023C00u
#define OTG_FS_BASE 0x50000000u /* AHB2 */

/* ---- RCC ---- */
#define RCC_CR GK_REG(RCC_BASE + 0x00u)
#define RCC_PLLCFGR GK_REG(RCC_BASE + 0x04u)
#define RCC_CFGR GK_REG(RCC_BASE + 0x08u)
#define RCC_AHB1ENR GK_REG(RCC_BASE + 0x30u)
#define RCC_AHB2ENR GK_REG(RCC_BASE + 0x34u)
#define RCC_APB1ENR GK_REG(RCC_BASE + 0x40u)
#define RCC_APB2ENR GK_REG(RCC_BASE + 0x44u)

#define RCC_CR_HSEON (1u << 16)
#define RCC_CR_HSERDY (1u << 17)
#define RCC_CR_PLLON (1u << 24)
#define RCC_CR_PLLRDY (1u << 25)
#define RCC_PLLCFGR_PLLSRC_HSE (1u << 22)
#define RCC_PLLCFGR_RESERVED 0xF0BC8000u /* bits 31:28, 23, 21:18, 15: keep at reset value */
#define RCC_PLLCFGR_PLLM_SHIFT 0
#define RCC_PLLCFGR_PLLN_SHIFT 6
#define RCC_PLLCFGR_PLLP_SHIFT 16 /* 0: /2, 1: /4, 2: /6, 3: /8 */
#define RCC_PLLCFGR_PLLQ_SHIFT 24
#define RCC_CFGR_SW_PLL 0x2u
#define RCC_CFGR_SWS_MASK (0x3u << 2)
#define RCC_CFGR_SWS_PLL (0x2u << 2)
#define RCC_CFGR_PPRE1_DIV4 (0x5u << 10) /* APB1 at most 42 MHz */
#define RCC_CFGR_PPRE2_DIV2 (0x4u << 13) /* APB2 at most 84 MHz */

#define RCC_AHB1ENR_GPIOEN(port) (1u << (port)) /* port 0 = A ... 8 = I */
#define RCC_AHB2ENR_OTGFSEN (1u << 7)
#define RCC_APB1ENR_SPI2EN (1u << 14)
#define RCC_APB1ENR_SPI3EN (1u << 15)
#define RCC_APB2ENR_USART1EN (1u << 4)
#define RCC_APB2ENR_SPI1EN (1u << 12)

/* ---- GPIO (port p: 0 = A ... 8 = I) ---- */
#define GPIO_BASE(p) (GPIOA_BASE + (uint32_t)(p)*GPIO_STRIDE)
#define GPIO_MODER(p) GK_REG(GPIO_BASE(p) + 0x00u)
#define GPIO_OTYPER(p) GK_REG(GPIO_BASE(p) + 0x04u)
#define GPIO_OSPEEDR(p) GK_REG(GPIO_BASE(p) + 0x08u)
#define GPIO_PUPDR(p) GK_REG(GPIO_BASE(p) + 0x0Cu)
#define GPIO_IDR(p) GK_REG(GPIO_BASE(p) + 0x10u)
#define GPIO_ODR(p) GK_REG(GPIO_BASE(p) + 0x14u)
#define GPIO_BSRR(p) GK_REG(GPIO_BASE(p) + 0x18u) /* low half sets, high half resets */
#define GPIO_AFRL(p) GK_REG(GPIO_BASE(p) + 0x20u)
#define GPIO_AFRH(p) GK_REG(GPIO_BASE(p) + 0x24u)
#define GPIO_MODE_OUTPUT 0x1u
#define GPIO_MODE_AF 0x2u
#define GPIO_SPEED_HIGH 0x2u
#define GPIO_SPEED_VERY_HIGH 0x3u
#define GPIO_PULL_UP 0x1u
#define GPIO_PORT_A 0
#define GPIO_PORT_B 1
#define GPIO_PORT_C 2
#define GPIO_PORT_D 3
#define GPIO_PORT_E 4

/* ---- SPI ---- */
#define SPI_CR1(base) GK_REG((base) + 0x00u)
#define SPI_CR2(base) GK_REG((base) + 0x04u)
#define SPI_SR(base) GK_REG((base) + 0x08u)
#define SPI_DR(base) GK_REG8((base) + 0x0Cu) /* byte access: 8-bit frames */
#define SPI_CR1_CPHA (1u << 0)
#define SPI_CR1_CPOL (1u << 1)
#define SPI_CR1_MSTR (1u << 2)
#define SPI_CR1_BR_SHIFT 3 /* f_PCLK / 2^(BR + 1) */
#define SPI_CR1_SPE (1u << 6)
#define SPI_CR1_SSI (1u << 8)
#define SPI_CR1_SSM (1u << 9)
#define SPI_SR_RXNE (1u << 0)
#define SPI_SR_TXE (1u << 1)
#define SPI_SR_BSY (1u << 7)

/* ---- USART ---- */
#define USART_SR(base) GK_REG((base) + 0x00u)
#define USART_DR(base) GK_REG((base) + 0x04u)
#define USART_BRR(base) GK_REG((base) + 0x08u)
#define USART_CR1(base) GK_REG((base) + 0x0Cu)
#define USART_CR2(base) GK_REG((base) + 0x10u)
#define USART_CR3(base) GK_REG((base) + 0x14u)
#define USART_SR_ORE (1u << 3)
#define USART_SR_RXNE (1u << 5)
#define USART_SR_TC (1u << 6)
#define USART_SR_TXE (1u << 7)
#define USART_CR1_RE (1u << 2)
#define USART_CR1_TE (1u << 3)
#define USART_CR1_RXNEIE (1u << 5)
#define USART_CR1_TXEIE (1u << 7)
#define USART_CR1_UE (1u << 13)
#define USART1_IRQn 37

/* ---- flash interface ---- */
#define FLASH_ACR GK_REG(FLASH_R_BASE + 0x00u)
#define FLASH_KEYR GK_REG(FLASH_R_BASE + 0x04u)
#define FLASH_SR GK_REG(FLASH_R_BASE + 0x0Cu)
#define FLASH_CR GK_REG(FLASH_R_BASE + 0x10u)
#define FLASH_ACR_LATENCY_5WS 0x5u /* 150-168 MHz at 2.7-3.6 V */
#define FLASH_ACR_PRFTEN (1u << 8)
#define FLASH_ACR_ICEN (1u << 9)
#define FLASH_ACR_DCEN (1u << 10)
#define FLASH_KEY1 0x45670123u
#define FLASH_KEY2 0xCDEF89ABu
#define FLASH_SR_EOP (1u << 0)
#define FLASH_SR_OPERR (1u << 1)
#define FLASH_SR_WRPERR (1u << 4)
#define FLASH_SR_PGAERR (1u << 5)
#define FLASH_SR_PGPERR (1u << 6)
#define FLASH_SR_PGSERR (1u << 7)
#define FLASH_SR_BSY (1u << 16)
#define FLASH_SR_ERRORS \
  (FLASH_SR_OPERR | FLASH_SR_WRPERR | FLASH_SR_PGAERR | FLASH_SR_PGPERR | FLASH_SR_PGSERR)
#define FLASH_CR_PG (1u << 0)
#define FLASH_CR_SER (1u << 1)
#define FLASH_CR_SNB_SHIFT 3
#define FLASH_CR_PSIZE_X8 (0x0u << 8)
#define FLASH_CR_PSIZE_X32 (0x2u << 8)
#define FLASH_CR_STRT (1u << 16)
#define FLASH_CR_LOCK (1u << 31)

/* ---- USB OTG full-speed core, device mode (RM0090 35.16; offsets from OTG_FS_BASE) ---- */
/* Core global registers */
#define OTG_GOTGCTL GK_REG(OTG_FS_BASE + 0x000u)
#define OTG_GAHBCFG GK_REG(OTG_FS_BASE + 0x008u)
#define OTG_GUSBCFG GK_REG(OTG_FS_BASE + 0x00Cu)
#define OTG_GRSTCTL GK_REG(OTG_FS_BASE + 0x010u)
#define OTG_GINTSTS GK_REG(OTG_FS_BASE + 0x014u)
#define OTG_GINTMSK GK_REG(OTG_FS_BASE + 0x018u)
#define OTG_GRXSTSP GK_REG(OTG_FS_BASE + 0x020u) /* read pops the RX FIFO status entry */
#define OTG_GRXFSIZ GK_REG(OTG_FS_BASE + 0x024u)
#define OTG_DIEPTXF0 GK_REG(OTG_FS_BASE + 0x028u) /* device mode name of HNPTXFSIZ */
#define OTG_GCCFG GK_REG(OTG_FS_BASE + 0x038u)
#define OTG_CID GK_REG(OTG_FS_BASE + 0x03Cu)
#define OTG_DIEPTXF(n) GK_REG(OTG_FS_BASE + 0x104u + 4u * ((uint32_t)(n)-1u)) /* n = 1..3 */

#define OTG_GAHBCFG_GINTMSK (1u << 0)
#define OTG_GUSBCFG_PHYSEL (1u << 6) /* full-speed serial transceiver (the internal PHY) */
#define OTG_GUSBCFG_TRDT_SHIFT 10
#define OTG_GUSBCFG_TRDT_MASK (0xFu << 10)
#define OTG_GUSBCFG_FDMOD (1u << 30) /* force device mode */
#define OTG_GUSBCFG_FHMOD (1u << 29)
#define OTG_GUSBCFG_HNPCAP (1u << 9)
#define OTG_GUSBCFG_SRPCAP (1u << 8)
#define OTG_GRSTCTL_CSRST (1u << 0)
#define OTG_GRSTCTL_RXFFLSH (1u << 4)
#define OTG_GRSTCTL_TXFFLSH (1u << 5)
#define OTG_GRSTCTL_TXFNUM_SHIFT 6
#define OTG_GRSTCTL_TXFNUM_ALL (0x10u << 6)
#define OTG_GRSTCTL_AHBIDL (1u << 31)
#define OTG_GINT_MMIS (1u << 1)
#define OTG_GINT_OTGINT (1u << 2)
#define OTG_GINT_SOF (1u << 3)
#define OTG_GINT_RXFLVL (1u << 4)
#define OTG_GINT_ESUSP (1u << 10)
#define OTG_GINT_USBSUSP (1u << 11)
#define OTG_GINT_USBRST (1u << 12)
#define OTG_GINT_ENUMDNE (1u << 13)
#define OTG_GINT_IEPINT (1u << 18)
#define OTG_GINT_OEPINT (1u << 19)
#define OTG_GINT_SRQINT (1u << 30)
#define OTG_GINT_WKUPINT (1u << 31)
#define OTG_GRXSTS_EPNUM_MASK 0xFu
#define OTG_GRXSTS_BCNT_SHIFT 4
#define OTG_GRXSTS_BCNT_MASK (0x7FFu << 4)
#define OTG_GRXSTS_PKTSTS_SHIFT 17
#define OTG_GRXSTS_PKTSTS_MASK (0xFu << 17)
#define OTG_PKTSTS_GLOBAL_OUT_NAK 1u
#define OTG_PKTSTS_OUT_DATA 2u
#define OTG_PKTSTS_OUT_DONE 3u
#define OTG_PKTSTS_SETUP_DONE 4u
#define OTG_PKTSTS_SETUP_DATA 6u
#define OTG_GCCFG_PWRDWN (1u << 16) /* 1: transceiver on */
#define OTG_GCCFG_VBUSASEN (1u << 18)
#define OTG_GCCFG_VBUSBSEN (1u << 19)
#define OTG_GCCFG_NOVBUSSENS (1u << 21)
#define OTG_FIFO_SIZE_SHIFT 16 /* GRXFSIZ / DIEPTXFx: depth in words above, start below */

/* Device-mode registers */
#define OTG_DCFG GK_REG(OTG_FS_BASE + 0x800u)
#define OTG_DCTL GK_REG(OTG_FS_BASE + 0x804u)
#define OTG_DSTS GK_REG(OTG_FS_BASE + 0x808u)
#define OTG_DIEPMSK GK_REG(OTG_FS_BASE + 0x810u)
#define OTG_DOEPMSK GK_REG(OTG_FS_BASE + 0x814u)
#define OTG_DAINT GK_REG(OTG_FS_BASE + 0x818u)
#define OTG_DAINTMSK GK_REG(OTG_FS_BASE + 0x81Cu)
#define OTG_DIEPEMPMSK GK_REG(OTG_FS_BASE + 0x834u)
#define OTG_DIEPCTL(n) GK_REG(OTG_FS_BASE + 0x900u + 0x20u * (uint32_t)(n))
#define OTG_DIEPINT(n) GK_REG(OTG_FS_BASE + 0x908u + 0x20u * (uint32_t)(n))
#define OTG_DIEPTSIZ(n) GK_REG(OTG_FS_BASE + 0x910u + 0x20u * (uint32_t)(n))
#define OTG_DTXFSTS(n) GK_REG(OTG_FS_BASE + 0x918u + 0x20u * (uint32_t)(n))
#define OTG_DOEPCTL(n) GK_REG(OTG_FS_BASE + 0xB00u + 0x20u * (uint32_t)(n))
#define OTG_DOEPINT(n) GK_REG(OTG_FS_BASE + 0xB08u + 0x20u * (uint32_t)(n))
#define OTG_DOEPTSIZ(n) GK_REG(OTG_FS_BASE + 0xB10u + 0x20u * (uint32_t)(n))
#define OTG_PCGCCTL GK_REG(OTG_FS_BASE + 0xE00u)
/* Data FIFO of endpoint n: pushes to its TX FIFO, pops the shared RX FIFO; 0x1000 each. */
#define OTG_FIFO(n) GK_REG(OTG_FS_BASE + 0x1000u * ((uint32_t)(n) + 1u))

#define OTG_DCFG_DSPD_FS 0x3u /* full speed, internal PHY (48 MHz) */
#define OTG_DCFG_DSPD_MASK 0x3u
#define OTG_DCFG_NZLSOHSK (1u << 2)
#define OTG_DCFG_DAD_SHIFT 4
#define OTG_DCFG_DAD_MASK (0x7Fu << 4)
#define OTG_DCTL_RWUSIG (1u << 0)
#define OTG_DCTL_SDIS (1u << 1) /* soft disconnect: D+ pull-up off */
#define OTG_DCTL_CGINAK (1u << 8)
#define OTG_DCTL_CGONAK (1u << 10)
#define OTG_DSTS_SUSPSTS (1u << 0)
#define OTG_DSTS_ENUMSPD_SHIFT 1
#define OTG_DSTS_ENUMSPD_MASK (0x3u << 1)
#define OTG_DSTS_ENUMSPD_FS (0x3u << 1)
#define OTG_DEPMSK_XFRCM (1u << 0)
#define OTG_DEPMSK_EPDM (1u << 1)
#define OTG_DOEPMSK_STUPM (1u << 3)
#define OTG_DIEPMSK_TOM (1u << 3)
#define OTG_DAINT_IN(n) (1u << (n))
#define OTG_DAINT_OUT(n) (1u << (16u + (n)))

/* DIEPCTLx / DOEPCTLx */
#define OTG_DEPCTL_MPSIZ_MASK 0x7FFu
#define OTG_DEPCTL0_MPSIZ_64 0x0u /* endpoint 0 encodes its size: 64, 32, 16, 8 */
#define OTG_DEPCTL0_MPSIZ_32 0x1u
#define OTG_DEPCTL0_MPSIZ_16 0x2u
#define OTG_DEPCTL0_MPSIZ_8 0x3u
#define OTG_DEPCTL_USBAEP (1u << 15)
#define OTG_DEPCTL_NAKSTS (1u << 17)
#define OTG_DEPCTL_EPTYP_SHIFT 18
#define OTG_DEPCTL_EPTYP_INTERRUPT (0x3u << 18)
#define OTG_DEPCTL_STALL (1u << 21)
#define OTG_DEPCTL_TXFNUM_SHIFT 22
#define OTG_DEPCTL_CNAK (1u << 26)
#define OTG_DEPCTL_SNAK (1u << 27)
#define OTG_DEPCTL_SD0PID (1u << 28)
#define OTG_DEPCTL_EPDIS (1u << 30)
#define OTG_DEPCTL_EPENA (1u << 31)
/* DIEPINTx / DOEPINTx */
#define OTG_DEPINT_XFRC (1u << 0)
#define OTG_DEPINT_EPDISD (1u << 1)
#define OTG_DOEPINT_STUP (1u << 3)
#define OTG_DOEPINT_OTEPDIS (1u << 4)
#define OTG_DOEPINT_B2BSTUP (1u << 6)
#define OTG_DIEPINT_TOC (1u << 3)
/* DIEPTSIZx / DOEPTSIZx (endpoint 0: XFRSIZ 7 bits, PKTCNT 2 bits IN / 1 bit OUT) */
#define OTG_DEPTSIZ_PKTCNT_SHIFT 19
#define OTG_DOEPTSIZ0_STUPCNT_SHIFT 29

/* ---- Cortex-M4 core ---- */
#define SYST_CSR GK_REG(0xE000E010u)
#define SYST_RVR GK_REG(0xE000E014u)
#define SYST_CVR GK_REG(0xE000E018u)
#define SYST_CSR_ENABLE (1u << 0)
#define SYST_CSR_TICKINT (1u << 1)
#define SYST_CSR_CLKSOURCE_CPU (1u << 2)
#define NVIC_ISER(n) GK_REG(0xE000E100u + 4u * (uint32_t)(n))
#define SCB_ICSR GK_REG(0xE000ED04u)
#define SCB_ICSR_PENDSTSET (1u << 26)
#define SCB_VTOR GK_REG(0xE000ED08u)
#define SCB_AIRCR GK_REG(0xE000ED0Cu)
#define SCB_AIRCR_VECTKEY (0x05FAu << 16)
#define SCB_AIRCR_SYSRESETREQ (1u << 2)
#define SCB_CPACR GK_REG(0xE000ED88u)
#define SCB_CPACR_CP10_CP11_FULL (0xFu << 20)

#endif
