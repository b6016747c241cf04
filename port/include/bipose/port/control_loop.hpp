// The firmware-like control loop: every control period (1 kHz),
//   read the HAL -> runtime tick -> write the HAL,
// with a tick-overrun counter and the fault states below. Header-only,
// freestanding: no heap, no exceptions, noexcept, bounded work (the runtime's).
//
// States:
//   idle      before start()
//   running   the last tick was ok
//   degraded  the last tick had a fault (runtime status, sensor read): the
//             runtime's safe output (last valid attractor, damping only) or
//             the loop's hold command went out; recovers by itself. Also
//             after an attractor_limited tick: its rate-limited command went
//             out, and it neither counts toward nor breaks the latch's run of
//             faults (it is a computed, continuous command catching up, which
//             a latch would freeze)
//   faulted   `max_consecutive_faults` faulty ticks in a row: latched until
//             reset(); every tick writes the hold command (attractor = the
//             measured pose if finite, else the previous one; acc = -hold_kv v,
//             -hold_kw w: damping only). The hold command also goes out at
//             once when the runtime has no model (no gains to damp with).
// Overruns (compute time above the HAL's cycle_budget()) are counted and
// reported; they do not change the state.
#pragma once

#include <cstdint>

#include "bipose/port/hal.hpp"

namespace bipose::port {

enum class LoopState : std::uint8_t { idle, running, degraded, faulted };

constexpr const char* loop_state_name(LoopState s) noexcept {
  switch (s) {
    case LoopState::idle: return "idle";
    case LoopState::running: return "running";
    case LoopState::degraded: return "degraded";
    case LoopState::faulted: return "faulted";
  }
  return "unknown";
}

template <class S>
struct LoopConfig {
  std::uint32_t max_consecutive_faults = 50;  // 50 ms at 1 kHz
  S hold_kv = S(30);  // damping of the hold command [1/s]
  S hold_kw = S(30);
};

struct LoopStats {
  std::uint32_t ticks = 0;
  std::uint32_t overruns = 0;
  std::uint32_t runtime_faults = 0;  // ticks whose runtime status was a fault (not ok, not time_clamped)
  std::uint32_t time_clamped = 0;    // ticks past (or before) the model's trained time range: goal held, no fault
  std::uint32_t attractor_limited = 0;  // ticks whose attractor the runtime's guard rate-limited (not in runtime_faults)
  std::uint32_t sensor_faults = 0;   // failed read_arms()
  std::uint32_t object_faults = 0;   // failed read_object()
  std::uint32_t consecutive_faults = 0;
  std::uint32_t max_cycles = 0;      // longest tick, HAL cycle units
  Status last_status = Status::no_model;
};

/// Runtime: anything with `Status tick(const TickInput<S>&, TickOutput<S>&) noexcept`
/// (bipose::Reproducer<S, K, P>).
template <class Hal, class Runtime>
class ControlLoop {
 public:
  static_assert(is_hal<Hal>::value, "Hal does not provide the HAL members of bipose/port/hal.hpp");
  using S = typename Hal::Scalar;

  ControlLoop(Hal& hal, Runtime& runtime, const LoopConfig<S>& config = LoopConfig<S>{}) noexcept
      : hal_(hal), rt_(runtime), cfg_(config) {}

  /// Starts a reproduction: time 0 is now.
  void start() noexcept {
    t0_ = hal_.now();
    stats_ = LoopStats{};
    state_ = LoopState::running;
    have_object_ = false;
  }

  /// Clears a latched fault (the runtime is not reset: call its reset() for a new reproduction).
  void reset() noexcept {
    stats_.consecutive_faults = 0;
    if (state_ == LoopState::faulted) state_ = LoopState::running;
  }

  /// One control period. Call it from the timer interrupt / scheduler.
  LoopState tick() noexcept {
    if (state_ == LoopState::idle) return state_;
    const std::uint32_t c0 = hal_.cycle_counter();
    const std::uint32_t n = stats_.ticks++;
    bool fault = false, limited = false;

    const bool arms_ok = hal_.read_arms(in_.left, in_.right);
    if (!arms_ok) {
      ++stats_.sensor_faults;
      hal_.report_fault(FaultEvent{FaultKind::sensor_read, Status::ok, n});
      fault = true;
      // Keep the last good measurement (or the initial zero one).
      in_.left = last_in_.left;
      in_.right = last_in_.right;
    }
    Pose<S> obj;
    if (hal_.read_object(obj)) {
      in_.object = obj;
      have_object_ = true;
    } else {
      ++stats_.object_faults;
      hal_.report_fault(FaultEvent{FaultKind::object_missing, Status::ok, n});
      if (!have_object_) fault = true;  // never seen one: nothing to reuse
    }
    in_.t = hal_.now() - t0_;

    if (state_ != LoopState::faulted && arms_ok && have_object_) {
      const Status st = rt_.tick(in_, out_);
      stats_.last_status = st;
      if (st == Status::time_clamped) ++stats_.time_clamped;
      if (st == Status::attractor_limited) {
        ++stats_.attractor_limited;
        hal_.report_fault(FaultEvent{FaultKind::runtime_status, st, n});
        limited = true;
      } else if (!outputs_valid(st)) {
        ++stats_.runtime_faults;
        hal_.report_fault(FaultEvent{FaultKind::runtime_status, st, n});
        fault = true;
        // Without a model the runtime has no gains and commands zero
        // acceleration: the arms would coast until the latch. Damp at once.
        if (st == Status::no_model) hold_command(Status::no_model);
      }
    } else {
      hold_command(Status::non_finite_input);
    }

    if (fault) {
      ++stats_.consecutive_faults;
      if (state_ != LoopState::faulted && stats_.consecutive_faults >= cfg_.max_consecutive_faults) {
        state_ = LoopState::faulted;
        hal_.report_fault(FaultEvent{FaultKind::latched, stats_.last_status, n});
        hold_command(stats_.last_status);
      } else if (state_ != LoopState::faulted) {
        state_ = LoopState::degraded;
      }
    } else if (limited) {
      if (state_ != LoopState::faulted) state_ = LoopState::degraded;
    } else {
      stats_.consecutive_faults = 0;
      if (state_ != LoopState::faulted) state_ = LoopState::running;
    }
    hal_.write_command(out_);
    last_in_ = in_;

    const std::uint32_t used = hal_.cycle_counter() - c0;  // wraps correctly
    if (used > stats_.max_cycles) stats_.max_cycles = used;
    if (used > hal_.cycle_budget()) {
      ++stats_.overruns;
      hal_.report_fault(FaultEvent{FaultKind::overrun, Status::ok, n});
    }
    return state_;
  }

  LoopState state() const noexcept { return state_; }
  const LoopStats& stats() const noexcept { return stats_; }
  const TickInput<S>& last_input() const noexcept { return in_; }
  const TickOutput<S>& last_output() const noexcept { return out_; }

 private:
  // Damping only; the attractor fields report the measured pose, or, for a
  // non-finite reading, the previous command's (always finite) attractor, so
  // no NaN ever reaches the HAL.
  void hold_command(Status st) noexcept {
    const ArmMeasurement<S>* m[2] = {&in_.left, &in_.right};
    ArmOutput<S>* o[2] = {&out_.left, &out_.right};
    for (int a = 0; a < 2; ++a) {
      if (m[a]->p.allFinite()) o[a]->attractor_p = m[a]->p;
      if (m[a]->q.allFinite()) o[a]->attractor_q = m[a]->q;
      o[a]->acc_lin = -cfg_.hold_kv * m[a]->v;
      o[a]->acc_ang = -cfg_.hold_kw * m[a]->w;
      if (!o[a]->acc_lin.allFinite()) o[a]->acc_lin.setZero();
      if (!o[a]->acc_ang.allFinite()) o[a]->acc_ang.setZero();
    }
    out_.status = state_ == LoopState::faulted ? stats_.last_status : st;
  }

  Hal& hal_;
  Runtime& rt_;
  LoopConfig<S> cfg_;
  LoopState state_ = LoopState::idle;
  LoopStats stats_;
  S t0_ = S(0);
  bool have_object_ = false;
  TickInput<S> in_, last_in_;
  TickOutput<S> out_;
};

}  // namespace bipose::port
