// Output and measurement helpers of the replay image, per platform.
#pragma once

#include <cstddef>
#include <cstdint>

namespace bipose_target {
void io_init() noexcept;
void put_str(const char* s) noexcept;
void put_int(long v) noexcept;
void put_num(float v) noexcept;  // " %.6f"
/// Prints "metric <tag>.<name> <value>" lines: instructions per tick (mean,
/// worst) of one replay.
void report_metrics(const char* tag, int ticks, std::uint64_t cycles, std::uint32_t worst) noexcept;
/// Prints the stack high-water mark and the runtime's static sizes.
void report_sizes(std::size_t runtime_bytes, std::size_t runtime_k10_bytes) noexcept;
}  // namespace bipose_target
