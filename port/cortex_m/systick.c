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
}

uint32_t systick_ticks(void) { return g_ticks; }
uint32_t systick_value(void) { return SYST_CVR; }
