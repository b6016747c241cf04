#include "systick.h"

#define SYST_CSR (*(volatile uint32_t*)0xE000E010u)
#define SYST_RVR (*(volatile uint32_t*)0xE000E014u)
#define SYST_CVR (*(volatile uint32_t*)0xE000E018u)

static volatile uint32_t g_ticks;

void SysTick_Handler(void) { g_ticks = g_ticks + 1u; }

void systick_start(uint32_t clocks_per_tick) {
  g_ticks = 0u;
  SYST_RVR = (clocks_per_tick - 1u) & 0x00FFFFFFu;
  SYST_CVR = 0u;
  SYST_CSR = 0x7u; /* processor clock, interrupt, enable */
  /* The counter reloads on its first clock: wait for it, so the first reading
   * after start is already a count-down value. Bounded: one reload period. */
  for (uint32_t i = 0; i < 1000000u && SYST_CVR == 0u; ++i) {
  }
}

uint32_t systick_ticks(void) { return g_ticks; }
uint32_t systick_value(void) { return SYST_CVR; }
