/* SysTick as the HAL clock of the Cortex-M port: a 1 kHz (or any rate)
 * interrupt counting ticks. QEMU's MPS2 boards clock SysTick at 25 MHz. */
#pragma once
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* Starts SysTick with the given reload (core clocks per interrupt). */
void systick_start(uint32_t clocks_per_tick);
/* Interrupts counted since systick_start. */
uint32_t systick_ticks(void);
/* Current down-counter value (sub-tick resolution). */
uint32_t systick_value(void);

#ifdef __cplusplus
}
#endif
