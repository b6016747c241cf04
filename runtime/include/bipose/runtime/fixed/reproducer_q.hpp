// The fixed-point runtime with the float runtime's contract (docs/fixed-point.md
// "The runtime"): load(bytes, size) straight from the model file's bytes,
// tick(in, out) -> Status with the float tick's fault state machine
// (runtime/fault_state.hpp: one precedence, one recovery), swap, reset.
// Integer-only per tick.
//
//   ReproducerQ<K_MAX, P_MAX>   BimanualModelQ + WorkspaceQ + fault state + limits
//   tick(TickInputQ, TickOutputQ)   the integer API (Q formats of fixed/tick_q.hpp)
//   tick(TickInput<S>, TickOutput<S>)   the same tick behind a float/double
//       boundary, so that port::ControlLoop and its HAL run it unchanged. A
//       value that is not finite or outside its Q range (|p| >= 32 m, |v| or
//       |w| >= 32768 /s, |t| >= 32768 s) is non_finite_input: it is not
//       representable, and saturating it would command garbage.
//
// Fault precedence (fault_state.hpp): no_model, non_finite_input,
// non_unit_quaternion, time_backwards, time_jump, object_frame_jump,
// numerical_failure (here also: a command that reached the Q16 saturation
// bound), attractor_limited (the rate-limited step, as the float tick's).
// Safe output: the last valid attractor held (else the measured pose, else
// the origin / identity), damping only (-Kv v, -Kw w). No heap, no
// exceptions, bounded loops.
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>

#include "bipose/core/model_file.hpp"
#include "bipose/core/status.hpp"
#include "bipose/runtime/accept_model.hpp"
#include "bipose/runtime/fault_state.hpp"
#include "bipose/runtime/fixed/tick_q.hpp"
#include "bipose/runtime/types.hpp"

namespace bipose {
namespace fx {

/// One tick's input in fixed point: t Q16 s; arms: p Q26 m, q Q30, v Q16 m/s,
/// w Q16 rad/s (world); object pose p Q26, q Q30.
struct TickInputQ {
  i32 t = 0;
  ArmStateQ left, right;
  PoseQ object;
};

struct TickOutputQ {
  ArmCommandQ left, right;  ///< attractor p Q26, q Q30; acc Q16
  Status status = Status::no_model;
};

namespace detail {
/// cos(x) for |x| <= pi/2 (Taylor to x^16, < 1e-13): a constant expression.
constexpr double cos_series(double x) noexcept {
  double term = 1, sum = 1;
  for (int n = 1; n <= 8; ++n) {
    term *= -x * x / double((2 * n - 1) * (2 * n));
    sum += term;
  }
  return sum;
}
constexpr i64 q_const(double v, int frac) noexcept {
  double s = v;
  for (int i = 0; i < frac; ++i) s *= 2;
  return i64(s < 0 ? s - 0.5 : s + 0.5);
}
/// A bound of the attractor guard in Q16 per second: 0 (no guard) when not
/// positive or not below 32768 /s (infinity included).
constexpr i32 guard_q16(double v) noexcept { return v > 0 && v < 32768 ? i32(q_const(v, 16)) : 0; }

/// pi/2 in Q30, and the Taylor coefficients in x^2 of cos x and sin x / x to
/// x^14 (error < 1e-8 for |x| <= pi/2), Q30.
constexpr i64 kHalfPiQ30 = 1686629713;
constexpr double factorial(int n) noexcept { return n <= 1 ? 1.0 : n * factorial(n - 1); }
constexpr i64 taylor_q30(int n, int first) noexcept {
  return q_const((n % 2 == 0 ? 1.0 : -1.0) / factorial(2 * n + first), 30);
}
/// The coefficients as compile-time tables: computed in the loop below, they
/// would be double arithmetic on the target (soft-float on a Cortex-M4F).
struct TaylorQ30 {
  i64 c[2][8];
};
constexpr TaylorQ30 taylor_tables() noexcept {
  TaylorQ30 t{};
  for (int first = 0; first < 2; ++first)
    for (int n = 0; n < 8; ++n) t.c[first][n] = taylor_q30(n, first);
  return t;
}
inline constexpr TaylorQ30 kTaylorQ30 = taylor_tables();
/// c_0 + c_1 x^2 + ... + c_7 x^14 by Horner, x in Q30 (|x| < 2^31), Q30;
/// first 0: cos x, 1: sin x / x.
inline i64 even_series_q30(i64 x, int first) noexcept {
  const i64* c = kTaylorQ30.c[first];
  const i64 x2 = (x * x) >> 30;
  i64 p = c[7];
  for (int n = 6; n >= 0; --n) p = c[n] + ((p * x2) >> 30);
  return p;
}
}  // namespace detail

/// cos x and sin x in Q30 for 0 <= x < pi/2 (x Q30): no libm, bounded work.
inline i64 cos_q30(i64 x) noexcept { return detail::even_series_q30(x, 0); }
inline i64 sin_q30(i64 x) noexcept { return (detail::even_series_q30(x, 1) * x) >> 30; }

/// FaultLimits<S> (runtime/types.hpp, the one definition of the defaults) in
/// the integer forms the tick compares against.
struct FaultLimitsQ {
  i64 unit_lo = 0, unit_hi = 0;  ///< |q|^2 accepted, Q58: (1 -+ unit_tolerance)^2
  i64 jump_pos2 = 0;             ///< object_jump_pos^2, Q52 (positions Q26)
  i64 jump_cos_half = 0;         ///< cos(object_jump_angle / 2), Q30
  int settle_ticks = 0;
  i32 max_time_step = 0;         ///< Q16 s
  i32 att_speed[2] = {0, 0};     ///< max_attractor_speed, Q16 m/s (0: no guard, as guard_q16)
  i32 att_rate[2] = {0, 0};      ///< max_attractor_rate, Q16 rad/s

  template <class S>
  static constexpr FaultLimitsQ of(const FaultLimits<S>& l) noexcept {
    FaultLimitsQ q;
    const double tol = double(l.unit_tolerance);
    q.unit_lo = detail::q_const((1 - tol) * (1 - tol), 58);
    q.unit_hi = detail::q_const((1 + tol) * (1 + tol), 58);
    q.jump_pos2 = detail::q_const(double(l.object_jump_pos) * double(l.object_jump_pos), 52);
    const double half = double(l.object_jump_angle) / 2;
    q.jump_cos_half = half >= 1.5707963267948966 ? 0 : detail::q_const(detail::cos_series(half), 30);
    q.settle_ticks = l.object_settle_ticks;
    const double step = double(l.max_time_step);
    q.max_time_step = step >= 32767 ? INT32_MAX : i32(detail::q_const(step, kTFrac));
    for (int a = 0; a < 2; ++a) {
      q.att_speed[a] = detail::guard_q16(double(l.max_attractor_speed[a]));
      q.att_rate[a] = detail::guard_q16(double(l.max_attractor_rate[a]));
    }
    return q;
  }
};

/// |q|^2 in Q58 of a Q30 quaternion (any int32 entries: no overflow).
inline i64 norm2_q58(const i32* q) noexcept {
  i64 n = 0;
  for (int c = 0; c < 4; ++c) n += i64(q[c] >> 1) * i64(q[c] >> 1);
  return n;
}

/// q / |q| in Q30 for |q|^2 in [0.5, 2] (the unit check passed): 1/|q| by
/// Newton steps y <- y (3 - n y^2) / 2 from y = (3 - n) / 2, with no division
/// and no square root (two or three steps near |q| = 1); elsewhere (a safe
/// output's measured pose) by isqrt and one reciprocal. Rounded on |q_c| with
/// the sign restored, so that -q gives exactly -(q / |q|) (the q/-q rule).
inline void normalise_q(const i32* q, i32* out) noexcept {
  i64 n = 0;  // |q|^2, Q30
  for (int c = 0; c < 4; ++c) n += (i64(q[c]) * q[c]) >> 30;
  constexpr i64 one = i64(1) << 30;
  if (n >= one / 2 && n <= 2 * one) {
    i64 y = (3 * one - n) >> 1;  // Q30, in [0.5, 1.25]
    for (int it = 0; it < 8; ++it) {
      const i64 ny2 = (((n * y) >> 30) * y) >> 30;
      const i64 next = (y * (3 * one - ny2)) >> 31;
      if (next == y) break;
      y = next;
    }
    for (int c = 0; c < 4; ++c) {
      const i32 m = sat32(((q[c] < 0 ? -i64(q[c]) : i64(q[c])) * y + (i64(1) << 29)) >> 30);
      out[c] = q[c] < 0 ? -m : m;
    }
    return;
  }
  u64 n2 = 0;
  for (int c = 0; c < 4; ++c) n2 += u64(i64(q[c]) * q[c]);
  const u32 r = isqrt64(n2);  // Q30
  const Recip rc = recip_q30(i32(r));
  for (int c = 0; c < 4; ++c) {
    const i32 m = sat32(mul64x32(q[c] < 0 ? -i64(q[c]) : i64(q[c]), rc.mant, rc.sh));
    out[c] = q[c] < 0 ? -m : m;
  }
}

namespace detail {
/// v * 2^frac rounded half away from zero, from the IEEE-754 bits of a float
/// or double: exact and integer-only (no soft-float call on an FPU-less part).
/// False (out = 0) when v is not finite or the result is not below 2^31 in magnitude.
template <class S>
inline bool ieee_to_q(S v, int frac, i32& out) noexcept {
  static_assert(sizeof(S) == 4 || sizeof(S) == 8, "IEEE-754 binary32 or binary64");
  out = 0;
  bool neg;
  int e, shift;
  u64 m;
  if constexpr (sizeof(S) == 4) {
    const u32 b = bipose::detail::bit_copy<u32>(v);
    neg = (b >> 31) != 0;
    e = int((b >> 23) & 0xFFu);
    m = b & 0x7FFFFFu;
    if (e == 0xFF) return false;
    if (e == 0) e = 1;
    else m |= u64(1) << 23;
    shift = e - 150 + frac;
  } else {
    const u64 b = bipose::detail::bit_copy<u64>(v);
    neg = (b >> 63) != 0;
    e = int((b >> 52) & 0x7FFu);
    m = b & ((u64(1) << 52) - 1);
    if (e == 0x7FF) return false;
    if (e == 0) e = 1;
    else m |= u64(1) << 52;
    shift = e - 1075 + frac;
  }
  u64 r;
  if (m == 0) {
    r = 0;
  } else if (shift >= 0) {
    if (shift > 31 || (m >> (31 - shift)) != 0) return false;
    r = m << shift;
  } else {
    const int sh = -shift;
    r = sh > 64 ? 0 : (((m >> (sh - 1)) + 1) >> 1);
  }
  if (r >= (u64(1) << 31)) return false;
  out = neg ? -i32(r) : i32(r);
  return true;
}

/// x 2^-frac (frac <= 30) as S: one integer -> S conversion and an exponent
/// adjustment of the bits (exact; |x| >= 1 keeps the result normal).
template <class S>
inline S q_to_ieee(i32 x, int frac) noexcept {
  if (x == 0) return S(0);
  const S f = S(x);
  using bipose::detail::bit_copy;
  if constexpr (sizeof(S) == 4) return bit_copy<S>(bit_copy<u32>(f) - (u32(frac) << 23));
  else return bit_copy<S>(bit_copy<u64>(f) - (u64(frac) << 52));
}
}  // namespace detail

/// The default limits, evaluated at compile time (no double arithmetic on the target).
inline constexpr FaultLimitsQ kDefaultFaultLimitsQ = FaultLimitsQ::of(FaultLimits<double>{});

template <int K_MAX, int P_MAX>
class ReproducerQ {
 public:
  using ModelType = BimanualModelQ<K_MAX, P_MAX>;

  /// Validates the file with read_model (in S arithmetic: float links no
  /// double soft-float) and precomputes the fixed-point model from its bytes.
  /// Refuses non-bimanual files (bad_schema) and product_then_gmr
  /// (unsupported_order). Starts a new reproduction; on refusal no model is
  /// loaded (ticks: no_model).
  /// The model's attractor bounds replace limits()' (0 for a version-1 file: no guard).
  template <class S = float>
  Status load(const std::uint8_t* bytes, std::size_t size,
              ReproductionOrder order = ReproductionOrder::gmr_then_product) noexcept {
    reset();
    model_.loaded = false;
    ModelView v;
    const Status vst = rt::validate_bimanual_file<S, K_MAX, P_MAX>(bytes, size, runs(order), v);
    if (vst != Status::ok) return vst;
    const Status st = model_.template load<S>(v, order);
    if (st == Status::ok) set_bounds<S>(v);
    return st;
  }
  /// As Reproducer::swap (accept_model.hpp): a refused file (reader status,
  /// bad_schema, unsupported_order) leaves the current model and
  /// reproduction running.
  template <class S = float>
  Status swap(const std::uint8_t* bytes, std::size_t size,
              ReproductionOrder order = ReproductionOrder::gmr_then_product) noexcept {
    ModelView v;
    const Status vst = rt::validate_bimanual_file<S, K_MAX, P_MAX>(bytes, size, runs(order), v);
    if (vst != Status::ok) return vst;
    reset();
    const Status st = model_.template load<S>(v, order);
    if (st == Status::ok) set_bounds<S>(v);
    return st;
  }
  void unload() noexcept {
    model_.loaded = false;
    reset();
  }
  /// New reproduction: time restarts, the object and the held attractor are forgotten.
  void reset() noexcept { fault_.reset(); }
  bool loaded() const noexcept { return model_.loaded; }
  const ModelType& model() const noexcept { return model_; }
  /// Arm a's gains as the tick applies them (Q16), in S: for logs and tests.
  template <class S>
  ArmGains<S> gains(int a) const noexcept {
    ArmGains<S> g;
    for (int i = 0; i < 3; ++i) {
      g.kp[i] = detail::q_to_ieee<S>(model_.kp[a][i], 16);
      g.kv[i] = detail::q_to_ieee<S>(model_.kv[a][i], 16);
      g.ko[i] = detail::q_to_ieee<S>(model_.ko[a][i], 16);
      g.kw[i] = detail::q_to_ieee<S>(model_.kw[a][i], 16);
    }
    return g;
  }
  FaultLimitsQ& limits() noexcept { return lim_; }
  template <class S>
  void set_limits(const FaultLimits<S>& l) noexcept { lim_ = FaultLimitsQ::of(l); }
  std::uint32_t ticks() const noexcept { return fault_.ticks; }

  /// One control tick in fixed point (see the file comment).
  Status tick(const TickInputQ& in, TickOutputQ& out) noexcept { return tick_impl(in, out, true); }

  /// The same tick behind a float/double boundary (port::ControlLoop's Runtime).
  template <class S>
  Status tick(const TickInput<S>& in, TickOutput<S>& out) noexcept {
    TickInputQ q;
    bool rep = detail::ieee_to_q(in.t, kTFrac, q.t);
    const ArmMeasurement<S>* ms[2] = {&in.left, &in.right};
    ArmStateQ* qs[2] = {&q.left, &q.right};
    for (int a = 0; a < 2; ++a) {
      for (int i = 0; i < 3; ++i) {
        rep = detail::ieee_to_q(ms[a]->p[i], kPFrac, qs[a]->pose.p[i]) && rep;
        rep = detail::ieee_to_q(ms[a]->v[i], 16, qs[a]->v[i]) && rep;
        rep = detail::ieee_to_q(ms[a]->w[i], 16, qs[a]->w[i]) && rep;
      }
      rep = quat_to_q(ms[a]->q, qs[a]->pose.q) && rep;
    }
    for (int i = 0; i < 3; ++i) rep = detail::ieee_to_q(in.object.p[i], kPFrac, q.object.p[i]) && rep;
    rep = quat_to_q(in.object.q, q.object.q) && rep;
    TickOutputQ o;
    const Status st = tick_impl(q, o, rep);
    const ArmCommandQ* src[2] = {&o.left, &o.right};
    ArmOutput<S>* dst[2] = {&out.left, &out.right};
    for (int a = 0; a < 2; ++a) {
      for (int i = 0; i < 3; ++i) {
        dst[a]->attractor_p[i] = detail::q_to_ieee<S>(src[a]->attractor.p[i], kPFrac);
        dst[a]->acc_lin[i] = detail::q_to_ieee<S>(src[a]->acc_lin[i], 16);
        dst[a]->acc_ang[i] = detail::q_to_ieee<S>(src[a]->acc_ang[i], 16);
      }
      for (int c = 0; c < 4; ++c) dst[a]->attractor_q[c] = detail::q_to_ieee<S>(src[a]->attractor.q[c], kQFrac);
    }
    out.status = st;
    return st;
  }

 private:
  /// Only gmr_then_product runs here (docs/fixed-point.md "Orders").
  static constexpr bool runs(ReproductionOrder order) noexcept {
    return order == ReproductionOrder::gmr_then_product;
  }
  /// The file's bounds in Q16 from their S values (integer conversion: no
  /// double arithmetic on the target); not representable (>= 32768 /s): no guard.
  template <class S>
  void set_bounds(const ModelView& v) noexcept {
    for (int a = 0; a < 2; ++a) {
      if (!detail::ieee_to_q(v.attractor_bound_as<S>(a, false), 16, lim_.att_speed[a])) lim_.att_speed[a] = 0;
      if (!detail::ieee_to_q(v.attractor_bound_as<S>(a, true), 16, lim_.att_rate[a])) lim_.att_rate[a] = 0;
    }
  }

  /// out = conj(a) * b (conj_a) or a * b, Q30 unit quaternions (rounded).
  static void qmul_q30(const i32* a, const i32* b, bool conj_a, i32* out) noexcept {
    const i64 s = conj_a ? -1 : 1;
    const i64 aw = a[0], ax = s * a[1], ay = s * a[2], az = s * a[3];
    const i64 bw = b[0], bx = b[1], by = b[2], bz = b[3];
    const i64 e[4] = {aw * bw - ax * bx - ay * by - az * bz, aw * bx + ax * bw + ay * bz - az * by,
                      aw * by - ax * bz + ay * bw + az * bx, aw * bz + ax * by - ay * bx + az * bw};
    for (int c = 0; c < 4; ++c) out[c] = sat32((e[c] + (i64(1) << 29)) >> 30);
  }

  /// A quaternion that is not representable becomes 0 (not usable: identity in the safe output).
  template <class S>
  static bool quat_to_q(const Quat<S>& q, i32* out) noexcept {
    bool ok = true;
    for (int c = 0; c < 4; ++c) ok = detail::ieee_to_q(q[c], kQFrac, out[c]) && ok;
    if (!ok)
      for (int c = 0; c < 4; ++c) out[c] = 0;
    return ok;
  }

  /// The fixed-point arithmetic of one tick for the fault state machine
  /// (fault_state.hpp).
  struct Steps {
    ReproducerQ& r;
    const TickInputQ& in;
    TickOutputQ& out;
    bool representable;
    ArmStateQ left, right;  // the measured input, its quaternions normalised by normalise()
    PoseQ object;
    ArmCommandQ cmd[2];

    bool loaded() const noexcept { return r.model_.loaded; }
    bool finite() const noexcept { return representable; }
    bool unit_quaternions() const noexcept {
      const i32* qs[3] = {in.left.pose.q, in.right.pose.q, in.object.q};
      for (const i32* q : qs) {
        const i64 n = norm2_q58(q);
        if (n < r.lim_.unit_lo || n > r.lim_.unit_hi) return false;
      }
      return true;
    }
    i32 t() const noexcept { return in.t; }
    bool jumps_from(i32 last) const noexcept { return i64(in.t) - last > r.lim_.max_time_step; }
    const PoseQ& normalise() noexcept {
      normalise_q(in.left.pose.q, left.pose.q);
      normalise_q(in.right.pose.q, right.pose.q);
      normalise_q(in.object.q, object.q);
      return object;
    }
    bool object_jumped(const PoseQ& now, const PoseQ& last) const noexcept {
      i64 d2 = 0;
      bool far = false;
      for (int i = 0; i < 3; ++i) {
        const i64 d = i64(now.p[i]) - last.p[i];
        far = far || d >= (i64(1) << 30) || d <= -(i64(1) << 30);  // 16 m: a jump whatever the limit
        d2 += far ? 0 : d * d;
      }
      i64 dot = 0;  // |q . q_last| = cos(angle / 2), Q60
      for (int c = 0; c < 4; ++c) dot += i64(now.q[c]) * last.q[c];
      if (dot < 0) dot = -dot;
      return far || d2 > r.lim_.jump_pos2 || dot < (r.lim_.jump_cos_half << 30);
    }
    int settle_ticks() const noexcept { return r.lim_.settle_ticks; }
    Status command() noexcept {
      const Status st = tick_q(r.model_, r.ws_, in.t, left, right, object, cmd);
      if (!outputs_valid(st)) return st;
      // A command at the Q16 bound is saturated, not computed: not sent.
      for (int a = 0; a < 2; ++a)
        for (int i = 0; i < 3; ++i) {
          const i32 v[2] = {cmd[a].acc_lin[i], cmd[a].acc_ang[i]};
          for (i32 x : v)
            if (x == INT32_MAX || x <= -INT32_MAX) return Status::numerical_failure;
        }
      return st;
    }
    /// The attractor guard, as the float tick's (reproducer.hpp) in integers:
    /// the step's squared length (Q48) against (speed dt)^2, |held . e^|
    /// (Q60) against cos(rate dt / 2) by a series (no acos, no libm); a
    /// limited step is cut along the segment, or along the geodesic to
    /// held * (cos h, sin h u).
    bool limit(const PoseQ* held, i32 last) noexcept {
      i64 dt = i64(in.t) - last;  // >= 0: time_backwards came first
      if (dt > INT32_MAX) dt = INT32_MAX;
      bool any = false;
      for (int a = 0; a < 2; ++a) {
        ArmCommandQ& o = cmd[a];
        bool limited = false;
        const i64 b26 = (i64(r.lim_.att_speed[a]) * dt) >> 6;  // Q32 m -> Q26
        // From 128 m on no step of two attractors (|p| < 32 m) reaches the bound.
        if (r.lim_.att_speed[a] > 0 && b26 < (i64(1) << 33)) {
          i64 d[3];
          u64 n2 = 0;  // Q48: each d >> 2 below 2^30, the sum below 2^62
          for (int i = 0; i < 3; ++i) {
            d[i] = i64(o.attractor.p[i]) - held[a].p[i];
            const i64 d24 = d[i] >> 2;
            n2 += u64(d24 * d24);
          }
          const i64 b24 = b26 >> 2;
          if (n2 > u64(b24 * b24)) {
            const i64 n = i64(isqrt64(n2));          // Q24, >= b24 and > 0
            const i64 ratio = (b24 << 30) / n;        // Q30, <= 1
            for (int i = 0; i < 3; ++i) o.attractor.p[i] = sat32(held[a].p[i] + ((d[i] * ratio) >> 30));
            limited = true;
          }
        }
        const i64 h = (i64(r.lim_.att_rate[a]) * dt) >> 3;  // rate dt / 2: Q32 / 2 -> Q30
        if (r.lim_.att_rate[a] > 0 && h < detail::kHalfPiQ30) {
          const i64 c = cos_q30(h);
          i64 dot = 0;  // Q60
          for (int k = 0; k < 4; ++k) dot += i64(held[a].q[k]) * o.attractor.q[k];
          const bool neg = dot < 0;
          if ((neg ? -dot : dot) < (c << 30)) {
            i32 target[4], rel[4], step[4] = {i32(1) << 30, 0, 0, 0};
            for (int k = 0; k < 4; ++k) target[k] = neg ? -o.attractor.q[k] : o.attractor.q[k];
            qmul_q30(held[a].q, target, true, rel);
            const u64 v2 = u64(i64(rel[1]) * rel[1]) + u64(i64(rel[2]) * rel[2]) + u64(i64(rel[3]) * rel[3]);
            const i32 vn = i32(isqrt64(v2));  // Q30
            if (vn > 0) {  // else no axis, no turn
              const Recip inv = recip_q30(vn);
              const i64 sn = sin_q30(h);
              step[0] = sat32(c);
              for (int k = 1; k < 4; ++k) step[k] = sat32((sn * mul64x32(rel[k], inv.mant, inv.sh)) >> 30);
            }
            i32 q[4];
            qmul_q30(held[a].q, step, false, q);
            normalise_q(q, o.attractor.q);
            limited = true;
          }
        }
        if (!limited) continue;
        any = true;
        arm_command_q(r.model_, a, a == 0 ? left : right, o);
      }
      return any;
    }
    const PoseQ& attractor(int a) const noexcept { return cmd[a].attractor; }
    Status accept(Status st) noexcept {
      out.left = cmd[0];
      out.right = cmd[1];
      out.status = st;
      return st;
    }

    /// Safe output: the last valid attractor (else the measured pose, its
    /// quaternion normalised if usable, else identity), damping only.
    void safe_output(const PoseQ* held, Status st) const noexcept {
      const ArmStateQ* meas[2] = {&in.left, &in.right};
      ArmCommandQ* arm[2] = {&out.left, &out.right};
      const ModelType& m = r.model_;
      for (int a = 0; a < 2; ++a) {
        if (held != nullptr) {
          arm[a]->attractor = held[a];
        } else {
          for (int i = 0; i < 3; ++i) arm[a]->attractor.p[i] = meas[a]->pose.p[i];
          const i64 n = norm2_q58(meas[a]->pose.q);
          // |q|^2 in Q58 against the float tick's bounds squared (2^56, 2^60)
          constexpr i64 lo = detail::q_const(kSafeQuatNormLo * kSafeQuatNormLo, 58),
                        hi = detail::q_const(kSafeQuatNormHi * kSafeQuatNormHi, 58);
          if (n > lo && n < hi) {
            normalise_q(meas[a]->pose.q, arm[a]->attractor.q);
          } else {
            const PoseQ identity;
            for (int c = 0; c < 4; ++c) arm[a]->attractor.q[c] = identity.q[c];
          }
        }
        for (int i = 0; i < 3; ++i) {
          arm[a]->acc_lin[i] = m.loaded ? sat32(-((i64(m.kv[a][i]) * meas[a]->v[i]) >> 16)) : 0;
          arm[a]->acc_ang[i] = m.loaded ? sat32(-((i64(m.kw[a][i]) * meas[a]->w[i]) >> 16)) : 0;
        }
      }
      out.status = st;
    }
  };

  Status tick_impl(const TickInputQ& in, TickOutputQ& out, bool representable) noexcept {
    Steps steps{*this, in, out, representable, in.left, in.right, in.object, {}};
    return fault_.run(steps);
  }

  ModelType model_;
  WorkspaceQ<K_MAX> ws_;
  FaultLimitsQ lim_ = kDefaultFaultLimitsQ;
  FaultState<i32, PoseQ> fault_;
};

}  // namespace fx
}  // namespace bipose
