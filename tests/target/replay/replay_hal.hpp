// A HAL that replays a recorded input trace (tests/target/data/trace.hpp)
// through port/'s control loop, on the target and on the host alike, so the
// two outputs can be compared line by line.
#pragma once

#include <cstdint>

#include "bipose/port/hal.hpp"
#include "trace.hpp"

namespace bipose_target {

using S = float;

/// Cycle source: SysTick on the target, a step counter on the host.
std::uint32_t cycles_now() noexcept;

class ReplayHal {
 public:
  using Scalar = S;
  explicit ReplayHal(std::uint32_t budget) noexcept : budget_(budget) {}

  void seek(int row) noexcept { row_ = row; }
  int row() const noexcept { return row_; }

  Scalar now() noexcept { return trace_row(row_)[0]; }
  bool read_arms(bipose::ArmMeasurement<S>& l, bipose::ArmMeasurement<S>& r) noexcept {
    const float* v = trace_row(row_);
    read_arm(v + 1, l);
    read_arm(v + 14, r);
    return true;
  }
  bool read_object(bipose::Pose<S>& o) noexcept {
    const float* v = trace_row(row_) + 27;
    o.p = bipose::Vec3<S>(v[0], v[1], v[2]);
    o.q = bipose::Quat<S>(v[3], v[4], v[5], v[6]);
    return true;
  }
  void write_command(const bipose::TickOutput<S>& c) noexcept { last_ = c; }
  void report_fault(const bipose::port::FaultEvent&) noexcept { ++faults_; }
  std::uint32_t cycle_counter() noexcept { return cycles_now(); }
  std::uint32_t cycle_budget() const noexcept { return budget_; }

  const bipose::TickOutput<S>& last() const noexcept { return last_; }
  std::uint32_t faults() const noexcept { return faults_; }

 private:
  static void read_arm(const float* v, bipose::ArmMeasurement<S>& a) noexcept {
    a.p = bipose::Vec3<S>(v[0], v[1], v[2]);
    a.q = bipose::Quat<S>(v[3], v[4], v[5], v[6]);
    a.v = bipose::Vec3<S>(v[7], v[8], v[9]);
    a.w = bipose::Vec3<S>(v[10], v[11], v[12]);
  }
  static const float* trace_row(int i) noexcept { return kTrace + static_cast<long>(i) * kTraceCols; }

  std::uint32_t budget_;
  int row_ = 0;
  bipose::TickOutput<S> last_{};
  std::uint32_t faults_ = 0;
};

}  // namespace bipose_target
