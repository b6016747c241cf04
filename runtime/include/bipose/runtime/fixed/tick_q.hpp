// Fixed-point attractors and commanded accelerations (eqs. 5, 7) of one tick
// (docs/fixed-point.md): regress_bimanual_q (gmr-then-product) then
//   (5) acc_lin = Kp (x^ - x) - Kv v
//   (7) acc_ang = Ko 2 log(e^ * conj(e)) - Kw w   (shortest path: e^ * conj(e) with w >= 0)
// Scaling: measured p Q26 m, q Q30, v Q16 m/s, w Q16 rad/s; gains Q16;
// acc_lin, acc_ang Q16 (m/s^2, rad/s^2; saturated at +-32768).
// 2 log(q) = 2 atan2(|u|, v) u/|u| with atan(x) = x P(x^2) on [0, 1], P of
// degree 7 in x^2 (Q30 coefficients, |error| < 4e-8 rad), no division by |u|
// near u = 0 (the factor atan2(|u|, v)/|u| is evaluated as P(x^2)/v there).
// This is the bare tick: it returns the regression's status and keeps no
// fault history. fx::ReproducerQ (fixed/reproducer_q.hpp) wraps it with the
// float runtime's fault state machine and safe output.
#pragma once

#include "bipose/runtime/fixed/bimanual_q.hpp"

namespace bipose {
namespace fx {

struct ArmStateQ {
  PoseQ pose;           ///< measured pose, p Q26, q Q30 (unit)
  i32 v[3] = {0, 0, 0};  ///< Q16 m/s
  i32 w[3] = {0, 0, 0};  ///< Q16 rad/s, world frame
};

struct ArmCommandQ {
  PoseQ attractor;  ///< p Q26, q Q30
  i32 acc_lin[3] = {0, 0, 0};  ///< Q16 m/s^2
  i32 acc_ang[3] = {0, 0, 0};  ///< Q16 rad/s^2
};

/// atan(x) / x for x in [0, 1] (Q30 in, Q30 out).
inline i32 atan_over_x_q30(i32 x) noexcept {
  constexpr i32 c[8] = {1073741111, -357876650, 214174535, -149342317, 103531098, -60033741, 23474023, -4353244};
  const i64 x2 = (i64(x) * x) >> 30;
  i64 p = c[7];
  for (int i = 6; i >= 0; --i) p = c[i] + ((p * x2) >> 30);
  return sat32(p);
}

/// r = 2 log(a * conj(b)) with the sign making the scalar part >= 0 (Q28 rad, |r| <= pi).
inline void quat_error_q(const i32* a, const i32* b, i32* r) noexcept {
  // e = a * conj(b), Hamilton, scalar first.
  const i64 aw = a[0], ax = a[1], ay = a[2], az = a[3];
  const i64 bw = b[0], bx = -i64(b[1]), by = -i64(b[2]), bz = -i64(b[3]);
  i64 e[4] = {aw * bw - ax * bx - ay * by - az * bz, aw * bx + ax * bw + ay * bz - az * by,
              aw * by - ax * bz + ay * bw + az * bx, aw * bz + ax * by - ay * bx + az * bw};
  const bool neg = e[0] < 0;
  i32 q[4];
  for (int c = 0; c < 4; ++c) q[c] = sat32(((neg ? -e[c] : e[c]) + (i64(1) << 29)) >> 30);
  const u64 n2 = u64(i64(q[1]) * q[1]) + u64(i64(q[2]) * q[2]) + u64(i64(q[3]) * q[3]);
  const i32 n = i32(isqrt64(n2));  // Q30
  const i32 v = q[0];
  i64 f;  // atan2(n, v) / n, Q30: <= 1.42 for n <= v, <= (pi/2) / (1/sqrt 2) = 2.22 otherwise
  if (n == 0 && v == 0) {
    f = 0;
  } else if (n <= v) {
    const Recip rv = recip_q30(v);
    const i32 x = sat32(mul64x32(i64(n), rv.mant, rv.sh));  // n / v in [0, 1]
    f = mul64x32(i64(atan_over_x_q30(x)), rv.mant, rv.sh);
  } else {
    const Recip rn = recip_q30(n);
    const i32 x = sat32(mul64x32(i64(v), rn.mant, rn.sh));  // v / n in [0, 1)
    constexpr i64 kHalfPi = 1686629713;                     // pi/2 in Q30
    const i64 ang = kHalfPi - ((i64(x) * atan_over_x_q30(x)) >> 30);
    f = mul64x32(ang, rn.mant, rn.sh);
  }
  for (int c = 0; c < 3; ++c) r[c] = sat32((f * q[c + 1]) >> 31);  // 2 f u: Q30 * Q30 >> 31 = Q28
}

/// Eqs. (5), (7) of arm a from o.attractor (the tick's, or the attractor
/// guard's limited step) and the measured state.
template <int K_MAX, int P_MAX>
BIPOSE_FX_INLINE void arm_command_q(const BimanualModelQ<K_MAX, P_MAX>& m, int a, const ArmStateQ& meas,
                                    ArmCommandQ& o) noexcept {
  i32 r[3];
  quat_error_q(o.attractor.q, meas.pose.q, r);
  for (int i = 0; i < 3; ++i) {
    const i64 dx = i64(o.attractor.p[i]) - meas.pose.p[i];  // Q26
    const i64 lin = ((i64(m.kp[a][i]) * dx) >> 26) - ((i64(m.kv[a][i]) * meas.v[i]) >> 16);
    o.acc_lin[i] = sat32(lin);
    const i64 ang = ((i64(m.ko[a][i]) * r[i]) >> 28) - ((i64(m.kw[a][i]) * meas.w[i]) >> 16);
    o.acc_ang[i] = sat32(ang);
  }
}

/// Regression + commands for both arms (0 left, 1 right). Returns the
/// regression's status: ok or time_clamped with out written, else a fault and
/// out untouched.
template <int K_MAX, int P_MAX>
inline Status tick_q(const BimanualModelQ<K_MAX, P_MAX>& m, WorkspaceQ<K_MAX>& ws, i32 t, const ArmStateQ& left,
                     const ArmStateQ& right, const PoseQ& object, ArmCommandQ* out) noexcept {
  i32 xi[kO];
  const Status st = regress_bimanual_q(m, ws, t, left.pose, right.pose, object, xi);
  if (!outputs_valid(st)) return st;
  BIPOSE_FX_STAGE(5);
  const ArmStateQ* meas[2] = {&left, &right};
  for (int a = 0; a < 2; ++a) {
    // xi holds the outputs (the data vector without t): offsets one below the layout's.
    const int pos = (a == 0 ? bimanual::kLeftPos : bimanual::kRightPos) - 1;
    const int quat = (a == 0 ? bimanual::kLeftQuat : bimanual::kRightQuat) - 1;
    ArmCommandQ& o = out[a];
    for (int i = 0; i < 3; ++i) o.attractor.p[i] = xi[pos + i];
    for (int i = 0; i < 4; ++i) o.attractor.q[i] = xi[quat + i];
    arm_command_q(m, a, *meas[a], o);
  }
  return st;
}

}  // namespace fx
}  // namespace bipose
