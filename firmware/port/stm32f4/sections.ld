/* SPDX-License-Identifier: Apache-2.0 */
/* Output sections shared by the board and QEMU images. Stack size is checked: the heap is not
 * used (no malloc in the firmware). */
SECTIONS
{
  .isr_vector : { . = ALIGN(4); KEEP(*(.isr_vector)) } > FLASH
  .text : { *(.text*) *(.rodata*) . = ALIGN(4); } > FLASH
  .ARM.exidx : { *(.ARM.exidx* .gnu.linkonce.armexidx.*) } > FLASH
  _sidata = LOADADDR(.data);
  .data : { . = ALIGN(4); _sdata = .; *(.data*) . = ALIGN(4); _edata = .; } > RAM AT > FLASH
  .bss (NOLOAD) : { . = ALIGN(4); _sbss = .; *(.bss*) *(COMMON) . = ALIGN(4); _ebss = .; } > RAM
  .noinit (NOLOAD) : { . = ALIGN(4); *(.noinit*) } > RAM
  _ram_end = .;
  ASSERT(_ram_end + _min_stack <= _estack || _estack < ORIGIN(RAM), "RAM overflow: data + bss + stack")
}
