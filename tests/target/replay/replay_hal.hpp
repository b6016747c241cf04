// A HAL that replays a recorded input trace (testkit/include/bipose/testkit/trace.hpp)
// through port/'s control loop, on the target and on the host alike, so the
// two outputs can be compared line by line.
#pragma once

#include <cstdint>

#include "bipose/port/hal.hpp"
#include "bipose/testkit/trace.hpp"

namespace bipose_target {

// The HAL's scalar: float (the firmware images), double for the host twin
// that the fixed-point image is gated against (BIPOSE_REPLAY_DOUBLE).
#ifdef BIPOSE_REPLAY_DOUBLE
using S = double;
#else
using S = float;
#endif

/// Cycle source: SysTick on the target, a step counter on the host.
std::uint32_t cycles_now() noexcept;

class ReplayHal {
 public:
  using Scalar = S;
  explicit ReplayHal(std::uint32_t budget) noexcept : budget_(budget) {}

  void seek(int row) noexcept { row_ = row; }
  int row() const noexcept { return row_; }

  Scalar now() noexcept { return trace_input<S>(row_).t; }
  bool read_arms(bipose::ArmMeasurement<S>& l, bipose::ArmMeasurement<S>& r) noexcept {
    const bipose::TickInput<S> in = trace_input<S>(row_);
    l = in.left;
    r = in.right;
    return true;
  }
  bool read_object(bipose::Pose<S>& o) noexcept {
    o = trace_input<S>(row_).object;
    return true;
  }
  void write_command(const bipose::TickOutput<S>& c) noexcept { last_ = c; }
  void report_fault(const bipose::port::FaultEvent&) noexcept { ++faults_; }
  std::uint32_t cycle_counter() noexcept { return cycles_now(); }
  std::uint32_t cycle_budget() const noexcept { return budget_; }

  const bipose::TickOutput<S>& last() const noexcept { return last_; }
  std::uint32_t faults() const noexcept { return faults_; }

 private:
  std::uint32_t budget_;
  int row_ = 0;
  bipose::TickOutput<S> last_{};
  std::uint32_t faults_ = 0;
};

}  // namespace bipose_target
