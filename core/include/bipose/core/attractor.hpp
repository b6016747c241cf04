// Virtual attractors (eqs. 6, 8) and the unit-mass spring-damper systems they
// drive (eqs. 5, 7). Gains are diagonal 3x3 matrices given by their diagonal.
//
//   (5)  xdd  = Kp (xh - x) - Kv xd
//   (6)  xh   = Kp^-1 xdd + Kp^-1 Kv xd + x
//   (7)  wd   = Ko 2 log(eh * e-bar) - Kw w
//   (8)  eh   = exp(1/2 Ko^-1 wd + 1/2 Ko^-1 Kw w) * e
// omega is the world-frame angular velocity (d e/dt = 1/2 [0, w] * e). In (7)
// the error quaternion eh * e-bar is taken in its w >= 0 hemisphere, so the
// controller turns the short way; (8) and (7) are exact inverses while the
// rotation vector stays below pi.
#pragma once

#include "bipose/core/quaternion.hpp"

namespace bipose {

namespace detail {
// Keeps S deduced from the gains only, so Eigen expressions (e.g. Zero()) can be passed.
template <typename T>
struct nondeduced {
  using type = T;
};
}  // namespace detail
template <typename S>
using Vec3Arg = typename detail::nondeduced<Vec3<S>>::type;
template <typename S>
using QuatArg = typename detail::nondeduced<Quat<S>>::type;

template <typename S>
struct ArmGains {
  Vec3<S> kp = Vec3<S>::Constant(S(500));
  Vec3<S> kv = Vec3<S>::Constant(S(45));
  Vec3<S> ko = Vec3<S>::Constant(S(250));
  Vec3<S> kw = Vec3<S>::Constant(S(35));
};

/// The physical range of every gain, the one place it is defined: the
/// trainer's gain flags and the model-file reader (model_file.hpp) both check
/// it. Index g as in the model file: 0 Kp, 1 Kv, 2 Ko, 3 Kw. The systems (5)
/// and (7) are unit mass / unit inertia closed by a 1 kHz control loop:
/// stiffness Kp, Ko in [1, 1e4] 1/s^2 (natural frequency 1..100 rad/s, at
/// most 1/60 of the loop rate), damping Kv, Kw in [0.1, 1e3] 1/s (Kv dt <= 1
/// at 1 ms, half the limit of an explicit update). Outside it the simulated
/// plant's integrator fails or stalls (`bipose sim` with Kp 1e6 or Kv 1e4:
/// "Unable to advance time"). The bounds are S constants, so a float reader
/// compares in float (no double arithmetic).
template <typename S>
struct GainRange {
  static constexpr S lo[4] = {S(1), S(0.1), S(1), S(0.1)};
  static constexpr S hi[4] = {S(1e4), S(1e3), S(1e4), S(1e3)};
  static constexpr const char* name[4] = {"kp", "kv", "ko", "kw"};
  static constexpr const char* unit[4] = {"1/s^2", "1/s", "1/s^2", "1/s"};
  /// False for NaN.
  static constexpr bool contains(int g, S v) noexcept { return v >= lo[g] && v <= hi[g]; }
};

/// The paper's gains: left Kp 500, Kv 45; right Kp 250, Kv 35; both Ko 250, Kw 35.
template <typename S>
inline ArmGains<S> paper_gains_left() noexcept {
  return ArmGains<S>{};
}
template <typename S>
inline ArmGains<S> paper_gains_right() noexcept {
  ArmGains<S> g;
  g.kp.setConstant(S(250));
  g.kv.setConstant(S(35));
  return g;
}

/// Eq. (6).
template <typename S>
inline Vec3<S> position_attractor(const ArmGains<S>& g, const Vec3Arg<S>& x, const Vec3Arg<S>& xd,
                                  const Vec3Arg<S>& xdd) noexcept {
  return (xdd.array() / g.kp.array() + g.kv.array() * xd.array() / g.kp.array()).matrix() + x;
}

/// Eq. (8).
template <typename S>
inline Quat<S> orientation_attractor(const ArmGains<S>& g, const QuatArg<S>& e, const Vec3Arg<S>& w,
                                     const Vec3Arg<S>& wd) noexcept {
  const Vec3<S> r = (S(0.5) * (wd.array() / g.ko.array() + g.kw.array() * w.array() / g.ko.array())).matrix();
  return qmul(qexp(r), e);
}

/// Eq. (5): commanded linear acceleration.
template <typename S>
inline Vec3<S> position_command(const ArmGains<S>& g, const Vec3Arg<S>& xh, const Vec3Arg<S>& x,
                                const Vec3Arg<S>& xd) noexcept {
  return (g.kp.array() * (xh - x).array() - g.kv.array() * xd.array()).matrix();
}

/// Eq. (7): commanded angular acceleration (shortest-path error).
template <typename S>
inline Vec3<S> orientation_command(const ArmGains<S>& g, const QuatArg<S>& eh, const QuatArg<S>& e,
                                   const Vec3Arg<S>& w) noexcept {
  return (g.ko.array() * quat_error(eh, e).array() - g.kw.array() * w.array()).matrix();
}

}  // namespace bipose
