// The hardware abstraction layer (HAL): the few things a board provides to the
// control loop (docs/conventions.md, docs/porting.md). Static dispatch: a HAL is any
// class with the members below (a template policy of ControlLoop); no virtual
// functions, no heap, no exceptions: every member is noexcept.
//
//   using Scalar = float | double;
//   // Clock: seconds since an arbitrary origin (monotonic; the time stamp of
//   // the measurements read in this tick).
//   Scalar now() noexcept;
//   // Measured end-effector states of both arms, world frame W (docs/conventions.md):
//   // position [m], unit quaternion [w,x,y,z] (end-effector -> W), linear
//   // velocity [m/s], angular velocity in W [rad/s]. false = sensor failure.
//   bool read_arms(ArmMeasurement<Scalar>& left, ArmMeasurement<Scalar>& right) noexcept;
//   // The object (sweep-area) frame in W. false = not available this tick.
//   bool read_object(Pose<Scalar>& object) noexcept;
//   // Command output: commanded task-space accelerations (acc_lin [m/s^2],
//   // acc_ang [rad/s^2], W) for the board's torque controller; the attractors
//   // ride along for logging. Held (zero-order hold) until the next call.
//   void write_command(const TickOutput<Scalar>& command) noexcept;
//   // Fault sink: called once per fault event (never blocks).
//   void report_fault(const FaultEvent& event) noexcept;
//   // Cycle counter for the tick-overrun check (free-running, wraps) and the
//   // budget of one control period in the same unit (e.g. DWT->CYCCNT and
//   // SystemCoreClock / 1000 on a Cortex-M at 1 kHz).
//   std::uint32_t cycle_counter() noexcept;
//   std::uint32_t cycle_budget() const noexcept;
//
// is_hal<H>::value checks the shape at compile time (ControlLoop asserts it).
#pragma once

#include <cstdint>
#include <type_traits>
#include <utility>

#include "bipose/core/frames.hpp"
#include "bipose/core/status.hpp"
#include "bipose/runtime/reproducer.hpp"

namespace bipose::port {

enum class FaultKind : std::uint8_t {
  sensor_read,     // read_arms() failed: the loop held the previous command with damping
  object_missing,  // read_object() failed: the last object frame was reused
  runtime_status,  // the runtime's tick returned a non-ok Status (its safe output was sent)
  overrun,         // the tick took longer than cycle_budget()
  latched,         // too many consecutive faults: the loop is in LoopState::faulted
};

constexpr const char* fault_kind_name(FaultKind k) noexcept {
  switch (k) {
    case FaultKind::sensor_read: return "sensor_read";
    case FaultKind::object_missing: return "object_missing";
    case FaultKind::runtime_status: return "runtime_status";
    case FaultKind::overrun: return "overrun";
    case FaultKind::latched: return "latched";
  }
  return "unknown";
}

struct FaultEvent {
  FaultKind kind = FaultKind::runtime_status;
  Status status = Status::ok;  // the runtime's status for runtime_status / latched
  std::uint32_t tick = 0;      // loop tick index
};

namespace detail {
template <class H, class = void>
struct is_hal_impl : std::false_type {};
template <class H>
struct is_hal_impl<
    H, std::void_t<typename H::Scalar,
                   decltype(std::declval<H&>().now()),
                   decltype(std::declval<H&>().read_arms(std::declval<ArmMeasurement<typename H::Scalar>&>(),
                                                          std::declval<ArmMeasurement<typename H::Scalar>&>())),
                   decltype(std::declval<H&>().read_object(std::declval<Pose<typename H::Scalar>&>())),
                   decltype(std::declval<H&>().write_command(std::declval<const TickOutput<typename H::Scalar>&>())),
                   decltype(std::declval<H&>().report_fault(std::declval<const FaultEvent&>())),
                   decltype(std::declval<H&>().cycle_counter()),
                   decltype(std::declval<const H&>().cycle_budget())>>
    : std::bool_constant<noexcept(std::declval<H&>().now()) &&
                         noexcept(std::declval<H&>().read_arms(std::declval<ArmMeasurement<typename H::Scalar>&>(),
                                                               std::declval<ArmMeasurement<typename H::Scalar>&>())) &&
                         noexcept(std::declval<H&>().write_command(
                             std::declval<const TickOutput<typename H::Scalar>&>())) &&
                         noexcept(std::declval<H&>().report_fault(std::declval<const FaultEvent&>()))> {};
}  // namespace detail

/// True when H provides the HAL members above (and the hot ones are noexcept).
template <class H>
struct is_hal : detail::is_hal_impl<H> {};

}  // namespace bipose::port
