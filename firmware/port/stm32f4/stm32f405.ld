/* SPDX-License-Identifier: Apache-2.0 */
/* STM32F405 board image (RM0090 2.3): 1 MiB flash of which sectors 0-9 (768 KiB) hold the
 * image and sectors 10-11 (2 x 128 KiB) the calibration slots; 128 KiB SRAM1+SRAM2 for data;
 * the 64 KiB core-coupled RAM (no DMA access, zero wait states) for the stack. */
ENTRY(Reset_Handler)
MEMORY
{
  FLASH (rx)  : ORIGIN = 0x08000000, LENGTH = 768K
  CALIB (r)   : ORIGIN = 0x080C0000, LENGTH = 256K
  RAM   (rwx) : ORIGIN = 0x20000000, LENGTH = 128K
  CCM   (rw)  : ORIGIN = 0x10000000, LENGTH = 64K
}
_estack = ORIGIN(CCM) + LENGTH(CCM);
_min_stack = 8K;
INCLUDE sections.ld
ASSERT(_estack - _min_stack >= ORIGIN(CCM), "stack does not fit")
