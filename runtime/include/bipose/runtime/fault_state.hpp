// The fault state machine of a bimanual tick, written once for every
// representation: the float/double tick (reproducer.hpp) and the fixed point
// (fixed/reproducer_q.hpp) differ only in their arithmetic, which each gives
// as a Steps type. No heap, no virtuals, noexcept.
//
// Precedence when several faults apply: no_model, non_finite_input,
// non_unit_quaternion, time_backwards, time_jump, object_frame_jump, then
// whatever the regression and the command return (numerical_failure for a
// command that is not usable), then attractor_limited (the guard can only
// judge a regressed attractor). On a fault but the last: the safe output, the
// last valid attractor held. attractor_limited's output is the rate-limited
// step instead: the held attractor moved toward the regressed one by at most
// the bound, commands from it; it becomes the held attractor, so the command
// stays continuous and catches up. The time base and the held attractor
// advance only on a tick with valid outputs (ok or time_clamped) or
// attractor_limited; the object's history advances on every tick that
// reaches the object check.
#pragma once

#include <cstdint>

#include "bipose/core/linalg.hpp"
#include "bipose/core/status.hpp"

namespace bipose {

/// The safe output without a held attractor holds the measured pose, its
/// quaternion normalised when its norm is in (kSafeQuatNormLo, kSafeQuatNormHi)
/// (farther from 1 it is no orientation), else identity. Both representations
/// compare against these.
inline constexpr double kSafeQuatNormLo = 0.5, kSafeQuatNormHi = 2;

/// Fault history of one reproduction. Time: the tick's time (S, or Q16 int32);
/// Pose: an object pose and a held attractor in the same representation.
template <class Time, class Pose>
struct FaultState {
  /// No object seen yet: the first one is accepted without settling.
  static constexpr int kNoObjectYet = 0x7FFFFFFF;

  bool have_hold = false;
  Pose hold[2];  ///< the last valid attractors, left and right
  bool have_t = false;
  Time last_t = Time(0);  ///< the last accepted (measured, not clamped) t
  bool have_object = false;
  Pose last_object;  ///< the previous tick's object, normalised
  int settle = kNoObjectYet;  ///< steady ticks since the object last jumped
  std::uint32_t ticks = 0;

  /// A new reproduction: time restarts, the object and the held attractor are forgotten.
  void reset() noexcept {
    have_hold = have_t = have_object = false;
    last_t = Time(0);
    settle = kNoObjectYet;
    ticks = 0;
  }

  /// One tick. Steps (the representation's arithmetic) provides:
  ///   bool loaded(), finite(), unit_quaternions()     the input checks
  ///   Time t(); bool jumps_from(Time last)           t - last > max_time_step
  ///   const Pose& normalise()                        the measured quaternions normalised; the object
  ///   bool object_jumped(const Pose& now, const Pose& last); int settle_ticks()
  ///   Status command()                               regression and commands (a fault: not outputs_valid)
  ///   bool limit(const Pose* held, Time last)        the guard: an attractor beyond the bound since
  ///                                                  `last` replaced by the limited step (commands
  ///                                                  from it); true when one was
  ///   Pose attractor(int arm)                        the command's attractor, to hold
  ///   Status accept(Status)                          the outputs written
  ///   void safe_output(const Pose* held, Status)     held: null without a valid attractor yet
  /// Inlined: the tick stays one function, as it was written before it was
  /// shared (the host gate counts its instructions).
  template <class Steps>
  BIPOSE_ALWAYS_INLINE Status run(Steps& s) noexcept {
    ++ticks;
    if (!s.loaded()) return fault(s, Status::no_model);
    if (!s.finite()) return fault(s, Status::non_finite_input);
    if (!s.unit_quaternions()) return fault(s, Status::non_unit_quaternion);
    if (have_t && s.t() < last_t) return fault(s, Status::time_backwards);
    if (have_t && s.jumps_from(last_t)) return fault(s, Status::time_jump);
    const Pose& object = s.normalise();
    // Object-frame jump: against the previous tick's object; once jumped, the
    // new pose must stay steady for settle_ticks() ticks to be accepted.
    if (have_object) {
      if (s.object_jumped(object, last_object)) settle = 0;
      else if (settle < s.settle_ticks()) ++settle;
    }
    have_object = true;
    last_object = object;
    if (settle < s.settle_ticks()) return fault(s, Status::object_frame_jump);
    Status st = s.command();
    if (!outputs_valid(st)) return fault(s, st);
    if (have_hold && s.limit(hold, last_t)) st = Status::attractor_limited;
    have_t = true;
    last_t = s.t();
    have_hold = true;
    hold[0] = s.attractor(0);
    hold[1] = s.attractor(1);
    return s.accept(st);
  }

 private:
  template <class Steps>
  BIPOSE_ALWAYS_INLINE Status fault(Steps& s, Status st) const noexcept {
    s.safe_output(have_hold ? hold : nullptr, st);
    return st;
  }
};

}  // namespace bipose
