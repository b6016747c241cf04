// Host side of replay_io.hpp: stdio output (same format as the target's).
#include <cinttypes>
#include <cstdio>

#include "replay_hal.hpp"
#include "replay_io.hpp"

namespace bipose_target {
namespace {
std::uint32_t g_steps = 0;
}
std::uint32_t cycles_now() noexcept { return ++g_steps; }
void io_init() noexcept {}
void put_str(const char* s) noexcept { std::fputs(s, stdout); }
void put_int(long v) noexcept { std::printf("%ld", v); }
void put_num(float v) noexcept { std::printf(" %.6f", static_cast<double>(v)); }
void report_metrics(const char* tag, int ticks, std::uint64_t, std::uint32_t) noexcept {
  std::printf("metric %s.ticks %d\n", tag, ticks);
}
void report_sizes(std::size_t runtime_bytes, std::size_t runtime_k10_bytes) noexcept {
  std::printf("metric runtime_bytes_k16_p2 %zu\nmetric runtime_bytes_k10_p2 %zu\n", runtime_bytes, runtime_k10_bytes);
}
}  // namespace bipose_target
