/* SPDX-License-Identifier: Apache-2.0 */
/* QEMU 7.2 netduinoplus2 (STM32F405 SoC model): flash 1 MiB at 0x08000000 (aliased at 0),
 * SRAM at 0x20000000 (QEMU 7.2 maps 192 KiB there and no CCM at 0x10000000; the image uses the
 * 128 KiB the real chip has and keeps the stack at its top). */
ENTRY(Reset_Handler)
MEMORY
{
  FLASH (rx)  : ORIGIN = 0x08000000, LENGTH = 1024K
  RAM   (rwx) : ORIGIN = 0x20000000, LENGTH = 128K
}
_estack = ORIGIN(RAM) + LENGTH(RAM);
_min_stack = 8K;
INCLUDE sections.ld
