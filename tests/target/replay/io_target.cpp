// Target side of replay_io.hpp: semihosting output, SysTick as the cycle
// counter (under QEMU -icount shift=0 one guest instruction is 1 ns, so a
// SysTick count at 25 MHz is 40 instructions: calibrated below, not assumed),
// and stack painting for the high-water mark.
#include <cstdint>

#include "replay_hal.hpp"
#include "replay_io.hpp"
#include "semihost.h"
#include "systick.h"

extern "C" std::uint32_t __stack_bottom;
extern "C" std::uint32_t __stack_top;

namespace bipose_target {
namespace {
constexpr std::uint32_t kReload = 1u << 24;  // full 24-bit range
constexpr std::uint32_t kPaint = 0xC0FFEE11u;
// Guest instructions per SysTick count as the exact ratio kCalibInsn / g_calib_counts
// (integer arithmetic: the float image must not pull in double soft-float).
constexpr std::uint64_t kCalibInsn = 2000000u;
std::uint64_t g_calib_counts = 1;
std::uint64_t insn(std::uint64_t counts) noexcept { return (counts * kCalibInsn + g_calib_counts / 2) / g_calib_counts; }


// Paints the unused stack below the current frame (with margin).
void paint_stack() noexcept {
  std::uint32_t* sp;
  __asm volatile("mov %0, sp" : "=r"(sp));
  for (std::uint32_t* p = &__stack_bottom; p < sp - 64; ++p) *p = kPaint;
}
std::uint32_t stack_high_water() noexcept {
  const std::uint32_t* p = &__stack_bottom;
  while (p < &__stack_top && *p == kPaint) ++p;
  return static_cast<std::uint32_t>(reinterpret_cast<std::uintptr_t>(&__stack_top) - reinterpret_cast<std::uintptr_t>(p));
}

// A loop of exactly 2 instructions per iteration (subs, bne): the guest
// instructions per SysTick count, measured rather than assumed.
void calibrate() noexcept {
  const std::uint32_t n = static_cast<std::uint32_t>(kCalibInsn / 2u);
  const std::uint32_t c0 = cycles_now();
  std::uint32_t r = n;
  __asm volatile(
      "1: subs %0, %0, #1 \n"
      "   bne 1b          \n"
      : "+r"(r));
  const std::uint32_t used = cycles_now() - c0;
  g_calib_counts = used ? used : 1u;
}
}  // namespace

std::uint32_t cycles_now() noexcept {
  std::uint32_t t1, v, t2;
  do {
    t1 = systick_ticks();
    v = systick_value();
    t2 = systick_ticks();
  } while (t1 != t2);
  return t1 * kReload + (kReload - 1u - v);
}

void io_init() noexcept {
  paint_stack();
  systick_start(kReload);
  calibrate();
}
void put_str(const char* s) noexcept { semihost_write0(s); }
void put_int(long v) noexcept { semihost_write_int(v); }
void put_num(float v) noexcept {
  semihost_write0(" ");
  semihost_write_float(v, 6);
}

void report_metrics(const char* tag, int ticks, std::uint64_t cycles, std::uint32_t worst) noexcept {
  auto line = [&](const char* name, long v) {
    put_str("metric ");
    put_str(tag);
    put_str(".");
    put_str(name);
    put_str(" ");
    put_int(v);
    put_str("\n");
  };
  line("ticks", ticks);
  line("insn_per_tick_mean", static_cast<long>(insn(cycles) / static_cast<std::uint64_t>(ticks)));
  line("insn_per_tick_max", static_cast<long>(insn(worst)));
}

void report_sizes(std::size_t runtime_bytes, std::size_t runtime_k10_bytes) noexcept {
  put_str("metric insn_per_systick_count ");
  put_int(static_cast<long>(insn(1000u) / 1000u));
  put_str("\nmetric stack_high_water_bytes ");
  put_int(static_cast<long>(stack_high_water()));
  put_str("\nmetric runtime_bytes_k16_p2 ");
  put_int(static_cast<long>(runtime_bytes));
  put_str("\nmetric runtime_bytes_k10_p2 ");
  put_int(static_cast<long>(runtime_k10_bytes));
  put_str("\n");
}
}  // namespace bipose_target
