/* Minimal Cortex-M startup for the MPS2 boards QEMU emulates (AN385 M3,
 * AN386 M4F, AN500 M7): vector table, FPU enable BEFORE any float
 * instruction, .data copy, .bss zeroing, static constructors, main, and the
 * semihosting exit that turns main's return value into QEMU's exit code. */
#include <stdint.h>

#include "semihost.h"

extern uint32_t __stack_top;
extern uint32_t __data_load, __data_start, __data_end, __bss_start, __bss_end;
extern void (*__init_array_start[])(void);
extern void (*__init_array_end[])(void);

int main(void);
void Reset_Handler(void) __attribute__((noreturn, naked, section(".after_vectors")));
void Default_Handler(void) __attribute__((noreturn));
void SysTick_Handler(void); /* systick.c */
void HardFault_Handler(void) __attribute__((noreturn));

/* C part of reset, called with the FPU already on. */
static void __attribute__((noreturn, used)) reset_c(void) {
  uint32_t* src = &__data_load;
  for (uint32_t* dst = &__data_start; dst < &__data_end;) *dst++ = *src++;
  for (uint32_t* dst = &__bss_start; dst < &__bss_end;) *dst++ = 0u;
  for (void (**f)(void) = __init_array_start; f < __init_array_end; ++f) (*f)();
  const int rc = main();
  semihost_exit(rc);
}

/* Naked so the compiler emits no (possibly FP) prologue before CPACR is set. */
void Reset_Handler(void) {
#if defined(__ARM_FP)
  __asm volatile(
      "ldr r0, =0xE000ED88 \n" /* CPACR */
      "ldr r1, [r0]        \n"
      "orr r1, r1, #(0xF << 20) \n" /* CP10, CP11 full access */
      "str r1, [r0]        \n"
      "dsb                 \n"
      "isb                 \n");
#endif
  __asm volatile("b reset_c");
}

void Default_Handler(void) {
  semihost_write0("bipose target: unexpected exception\n");
  semihost_exit(3);
}

void HardFault_Handler(void) {
  semihost_write0("bipose target: hard fault\n");
  semihost_exit(4);
}

/* Cortex-M core exceptions; the MPS2 peripherals' IRQs are unused here. */
__attribute__((section(".vectors"), used)) void (*const g_vectors[16])(void) = {
    (void (*)(void))(&__stack_top),
    Reset_Handler,
    Default_Handler,   /* NMI */
    HardFault_Handler, /* HardFault */
    Default_Handler,   /* MemManage */
    Default_Handler,   /* BusFault */
    Default_Handler,   /* UsageFault */
    0, 0, 0, 0,
    Default_Handler, /* SVCall */
    Default_Handler, /* DebugMon */
    0,
    Default_Handler, /* PendSV */
    SysTick_Handler,
};
