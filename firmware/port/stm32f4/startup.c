/* SPDX-License-Identifier: Apache-2.0 */
/* Reset handler and vector table of the STM32F405/407 (RM0090 table 61: 82 maskable
 * interrupts after the 16 Cortex-M4 exceptions). Shared by the board and QEMU images. */
#include <stdint.h>
#include <string.h>

#include "port/stm32f4/regs.h"
#include "port/stm32f4/system.h"

extern uint32_t _sidata, _sdata, _edata, _sbss, _ebss, _estack;
int main(void);

void Reset_Handler(void);
void Default_Handler(void);
void SysTick_Handler(void);
void USART1_IRQHandler(void);

/* A fault or an interrupt nobody claimed: stop here, visible to a debugger. */
void Default_Handler(void) {
  for (;;) {
  }
}

void NMI_Handler(void) __attribute__((weak, alias("Default_Handler")));
void HardFault_Handler(void) __attribute__((weak, alias("Default_Handler")));
void MemManage_Handler(void) __attribute__((weak, alias("Default_Handler")));
void BusFault_Handler(void) __attribute__((weak, alias("Default_Handler")));
void UsageFault_Handler(void) __attribute__((weak, alias("Default_Handler")));
void SVC_Handler(void) __attribute__((weak, alias("Default_Handler")));
void PendSV_Handler(void) __attribute__((weak, alias("Default_Handler")));
void SysTick_Handler(void) __attribute__((weak, alias("Default_Handler")));
void USART1_IRQHandler(void) __attribute__((weak, alias("Default_Handler")));

#define IRQ_COUNT 82
typedef void (*vector_fn)(void);

/* Index 0 is the initial stack pointer, 1..15 the core exceptions (0: reserved), 16 + n is
 * IRQ n. Every IRQ slot has a handler, so a stray interrupt stops in Default_Handler. */
__attribute__((section(".isr_vector"), used)) static const vector_fn vectors[16 + IRQ_COUNT] = {
    (vector_fn)(uintptr_t)&_estack,
    Reset_Handler,
    NMI_Handler,
    HardFault_Handler,
    MemManage_Handler,
    BusFault_Handler,
    UsageFault_Handler,
    0,
    0,
    0,
    0,
    SVC_Handler,
    Default_Handler,
    0,
    PendSV_Handler,
    SysTick_Handler,
    Default_Handler,   /* IRQ 0 */
    Default_Handler,   /* IRQ 1 */
    Default_Handler,   /* IRQ 2 */
    Default_Handler,   /* IRQ 3 */
    Default_Handler,   /* IRQ 4 */
    Default_Handler,   /* IRQ 5 */
    Default_Handler,   /* IRQ 6 */
    Default_Handler,   /* IRQ 7 */
    Default_Handler,   /* IRQ 8 */
    Default_Handler,   /* IRQ 9 */
    Default_Handler,   /* IRQ 10 */
    Default_Handler,   /* IRQ 11 */
    Default_Handler,   /* IRQ 12 */
    Default_Handler,   /* IRQ 13 */
    Default_Handler,   /* IRQ 14 */
    Default_Handler,   /* IRQ 15 */
    Default_Handler,   /* IRQ 16 */
    Default_Handler,   /* IRQ 17 */
    Default_Handler,   /* IRQ 18 */
    Default_Handler,   /* IRQ 19 */
    Default_Handler,   /* IRQ 20 */
    Default_Handler,   /* IRQ 21 */
    Default_Handler,   /* IRQ 22 */
    Default_Handler,   /* IRQ 23 */
    Default_Handler,   /* IRQ 24 */
    Default_Handler,   /* IRQ 25 */
    Default_Handler,   /* IRQ 26 */
    Default_Handler,   /* IRQ 27 */
    Default_Handler,   /* IRQ 28 */
    Default_Handler,   /* IRQ 29 */
    Default_Handler,   /* IRQ 30 */
    Default_Handler,   /* IRQ 31 */
    Default_Handler,   /* IRQ 32 */
    Default_Handler,   /* IRQ 33 */
    Default_Handler,   /* IRQ 34 */
    Default_Handler,   /* IRQ 35 */
    Default_Handler,   /* IRQ 36 */
    USART1_IRQHandler, /* IRQ 37 */
    Default_Handler,   /* IRQ 38 */
    Default_Handler,   /* IRQ 39 */
    Default_Handler,   /* IRQ 40 */
    Default_Handler,   /* IRQ 41 */
    Default_Handler,   /* IRQ 42 */
    Default_Handler,   /* IRQ 43 */
    Default_Handler,   /* IRQ 44 */
    Default_Handler,   /* IRQ 45 */
    Default_Handler,   /* IRQ 46 */
    Default_Handler,   /* IRQ 47 */
    Default_Handler,   /* IRQ 48 */
    Default_Handler,   /* IRQ 49 */
    Default_Handler,   /* IRQ 50 */
    Default_Handler,   /* IRQ 51 */
    Default_Handler,   /* IRQ 52 */
    Default_Handler,   /* IRQ 53 */
    Default_Handler,   /* IRQ 54 */
    Default_Handler,   /* IRQ 55 */
    Default_Handler,   /* IRQ 56 */
    Default_Handler,   /* IRQ 57 */
    Default_Handler,   /* IRQ 58 */
    Default_Handler,   /* IRQ 59 */
    Default_Handler,   /* IRQ 60 */
    Default_Handler,   /* IRQ 61 */
    Default_Handler,   /* IRQ 62 */
    Default_Handler,   /* IRQ 63 */
    Default_Handler,   /* IRQ 64 */
    Default_Handler,   /* IRQ 65 */
    Default_Handler,   /* IRQ 66 */
    Default_Handler,   /* IRQ 67 */
    Default_Handler,   /* IRQ 68 */
    Default_Handler,   /* IRQ 69 */
    Default_Handler,   /* IRQ 70 */
    Default_Handler,   /* IRQ 71 */
    Default_Handler,   /* IRQ 72 */
    Default_Handler,   /* IRQ 73 */
    Default_Handler,   /* IRQ 74 */
    Default_Handler,   /* IRQ 75 */
    Default_Handler,   /* IRQ 76 */
    Default_Handler,   /* IRQ 77 */
    Default_Handler,   /* IRQ 78 */
    Default_Handler,   /* IRQ 79 */
    Default_Handler,   /* IRQ 80 */
    Default_Handler,   /* IRQ 81 */
};

void Reset_Handler(void) {
  /* The FPU first: the C code below may use it (hard-float ABI). */
  SCB_CPACR |= SCB_CPACR_CP10_CP11_FULL;
  __asm volatile("dsb\n isb" ::: "memory");
  gk_fw_early_boot();
  memcpy(&_sdata, &_sidata, (size_t)((uintptr_t)&_edata - (uintptr_t)&_sdata));
  memset(&_sbss, 0, (size_t)((uintptr_t)&_ebss - (uintptr_t)&_sbss));
  SCB_VTOR = (uint32_t)(uintptr_t)vectors;
  (void)main();
  for (;;) {
  }
}
