// Unit-quaternion algebra of the paper (Silverio et al., IROS 2015, section IV-B).
//
// Conventions (docs/conventions.md):
//  - A quaternion eps = [v, u] = [w, x, y, z] is stored SCALAR FIRST in an
//    Eigen 4-vector (Quat<S>). Eigen::Quaternion stores x,y,z,w: never memcpy
//    between the two.
//  - Hamilton product (eq. 2). A unit eps maps end-effector-frame vectors into
//    the world frame: p_W = R(eps) p_EE.
//  - E(eps) (eq. 3) is the LEFT product matrix: E(e1) e2 = e1 * e2; orthogonal
//    for unit eps.
//  - log(eps) = arccos(v) u/|u| (zero for u = 0), exp(r) = [cos|r|, sin|r| r/|r|]
//    (identity for r = 0). 2 log(eps) is the rotation vector (angle * axis).
//  - Angular velocity omega is in the world frame: d(eps)/dt = 1/2 [0, omega] * eps.
//
// Freestanding: no heap, no exceptions; every function is noexcept.
#pragma once

#include "bipose/core/eigen.hpp"
#include <cmath>

namespace bipose {

template <typename S>
using Quat = Eigen::Matrix<S, 4, 1>;  // [w, x, y, z]
template <typename S>
using Vec3 = Eigen::Matrix<S, 3, 1>;
template <typename S>
using Mat3 = Eigen::Matrix<S, 3, 3>;
template <typename S>
using Mat4 = Eigen::Matrix<S, 4, 4>;

template <typename S>
inline Quat<S> quat_identity() noexcept {
  return Quat<S>(S(1), S(0), S(0), S(0));
}

template <typename S>
inline Quat<S> quat(S w, S x, S y, S z) noexcept {
  return Quat<S>(w, x, y, z);
}

/// Hamilton product a * b (eq. 2).
template <typename S>
inline Quat<S> qmul(const Quat<S>& a, const Quat<S>& b) noexcept {
  return Quat<S>(a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3],
                 a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2],
                 a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1],
                 a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0]);
}

/// Conjugate eps-bar = [v, -u]; the inverse of a unit quaternion.
template <typename S>
inline Quat<S> qconj(const Quat<S>& q) noexcept {
  return Quat<S>(q[0], -q[1], -q[2], -q[3]);
}

/// Quaternion matrix E(eps) of eq. (3): E(e1) e2 == e1 * e2.
template <typename S>
inline Mat4<S> qmatrix(const Quat<S>& q) noexcept {
  // Entry by entry, not with Eigen's comma initializer, which a
  // size-optimised build (-Os, the Cortex-M images) calls once per entry.
  Mat4<S> E;
  E(0, 0) = q[0], E(0, 1) = -q[1], E(0, 2) = -q[2], E(0, 3) = -q[3];
  E(1, 0) = q[1], E(1, 1) = q[0], E(1, 2) = -q[3], E(1, 3) = q[2];
  E(2, 0) = q[2], E(2, 1) = q[3], E(2, 2) = q[0], E(2, 3) = -q[1];
  E(3, 0) = q[3], E(3, 1) = -q[2], E(3, 2) = q[1], E(3, 3) = q[0];
  return E;
}

namespace detail {
// Below these arguments the truncated series of qlog and qexp are exact to
// the type's rounding (float or double): the first omitted term stays below
// eps/2. qlog, r = |u|/v: atan(r)/r = 1 - r^2/3 + r^4/5 - r^6/7..., r^6/7 <
// eps/2 gives r < 0.077 (float), 0.0030 (double). qexp: cos = 1 - th^2/2 +
// th^4/24 - th^6/720..., th^6/720 < eps/2 gives th < 0.166 (float), 0.0058
// (double); sinc's th^6/5040 is smaller. Rounded down.
template <typename S>
constexpr S log_series_limit() noexcept { return sizeof(S) <= 4 ? S(0.07) : S(0.0025); }
template <typename S>
constexpr S exp_series_limit() noexcept { return sizeof(S) <= 4 ? S(0.15) : S(0.005); }
}  // namespace detail

/// Logarithmic map of section IV-B: arccos(v) u/|u|, zero for u = 0.
/// Written as atan2(|u|, v) u/|u| (same value for unit eps, no precision loss
/// near v = +-1) with a series for small |u| / v (no 0/0, and no atan2 for
/// the small rotations a control loop mostly sees), so it never returns NaN.
template <typename S>
inline Vec3<S> qlog(const Quat<S>& q) noexcept {
  const Vec3<S> u = q.template tail<3>();
  const S n = u.norm();
  const S v = q[0];
  if (!(n > S(0))) return Vec3<S>::Zero();
  if (v > S(0) && n < detail::log_series_limit<S>() * v) {
    const S r2 = (n / v) * (n / v);
    return u * ((S(1) - r2 / S(3) + r2 * r2 / S(5)) / v);
  }
  return u * (std::atan2(n, v) / n);
}

/// Exponential map of section IV-B: [cos|r|, sin|r| r/|r|], identity for r = 0.
/// Uses the cos and sinc series for small |r| (detail::exp_series_limit).
template <typename S>
inline Quat<S> qexp(const Vec3<S>& r) noexcept {
  const S th2 = r.squaredNorm();
  Quat<S> q;
  if (th2 < detail::exp_series_limit<S>() * detail::exp_series_limit<S>()) {
    q[0] = S(1) - th2 / S(2) + th2 * th2 / S(24);
    q.template tail<3>() = r * (S(1) - th2 / S(6) + th2 * th2 / S(120));
    return q;
  }
  const S th = std::sqrt(th2);
  q[0] = std::cos(th);
  q.template tail<3>() = r * (std::sin(th) / th);
  return q;
}

/// Rotation matrix of a unit quaternion (p_W = R p_EE).
template <typename S>
inline Mat3<S> quat_to_rotation(const Quat<S>& q) noexcept {
  const S w = q[0], x = q[1], y = q[2], z = q[3];
  Mat3<S> R;  // entry by entry, as qmatrix
  R(0, 0) = S(1) - S(2) * (y * y + z * z), R(0, 1) = S(2) * (x * y - w * z), R(0, 2) = S(2) * (x * z + w * y);
  R(1, 0) = S(2) * (x * y + w * z), R(1, 1) = S(1) - S(2) * (x * x + z * z), R(1, 2) = S(2) * (y * z - w * x);
  R(2, 0) = S(2) * (x * z - w * y), R(2, 1) = S(2) * (y * z + w * x), R(2, 2) = S(1) - S(2) * (x * x + y * y);
  return R;
}

/// Unit quaternion of a rotation matrix (Shepperd's method: pivots on the
/// largest of w^2, x^2, y^2, z^2, so it is accurate for every rotation,
/// including 180 degrees). Returns the w >= 0 representative when w != 0.
template <typename S>
inline Quat<S> rotation_to_quat(const Mat3<S>& R) noexcept {
  const S tr = R(0, 0) + R(1, 1) + R(2, 2);
  Quat<S> q;
  if (tr >= R(0, 0) && tr >= R(1, 1) && tr >= R(2, 2)) {
    const S s = std::sqrt(S(1) + tr) * S(2);  // 4w
    q << S(0.25) * s, (R(2, 1) - R(1, 2)) / s, (R(0, 2) - R(2, 0)) / s, (R(1, 0) - R(0, 1)) / s;
  } else if (R(0, 0) >= R(1, 1) && R(0, 0) >= R(2, 2)) {
    const S s = std::sqrt(S(1) + R(0, 0) - R(1, 1) - R(2, 2)) * S(2);  // 4x
    q << (R(2, 1) - R(1, 2)) / s, S(0.25) * s, (R(0, 1) + R(1, 0)) / s, (R(0, 2) + R(2, 0)) / s;
  } else if (R(1, 1) >= R(2, 2)) {
    const S s = std::sqrt(S(1) + R(1, 1) - R(0, 0) - R(2, 2)) * S(2);  // 4y
    q << (R(0, 2) - R(2, 0)) / s, (R(0, 1) + R(1, 0)) / s, S(0.25) * s, (R(1, 2) + R(2, 1)) / s;
  } else {
    const S s = std::sqrt(S(1) + R(2, 2) - R(0, 0) - R(1, 1)) * S(2);  // 4z
    q << (R(1, 0) - R(0, 1)) / s, (R(0, 2) + R(2, 0)) / s, (R(1, 2) + R(2, 1)) / s, S(0.25) * s;
  }
  if (q[0] < S(0)) q = -q;
  return q.normalized();
}

/// Cross product (kept here so core needs only <Eigen/Core>).
template <typename S>
inline Vec3<S> cross3(const Vec3<S>& a, const Vec3<S>& b) noexcept {
  return Vec3<S>(a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]);
}

/// Rotate a vector by a unit quaternion: R(q) v.
template <typename S>
inline Vec3<S> qrotate(const Quat<S>& q, const Vec3<S>& v) noexcept {
  const Vec3<S> u = q.template tail<3>();
  const Vec3<S> t = S(2) * cross3(u, v);
  return v + q[0] * t + cross3(u, t);
}

/// q or -q, whichever lies in the hemisphere of ref (dot >= 0).
template <typename S>
inline Quat<S> align_hemisphere(const Quat<S>& q, const Quat<S>& ref) noexcept {
  return q.dot(ref) < S(0) ? Quat<S>(-q) : q;
}

/// The hemisphere rule of a product of Gaussians over quaternion blocks
/// (docs/runtime.md "Hemispheres"): frame j's prediction q of a quaternion
/// block (its transformed mean) is negated, with the block's rows and columns
/// of its covariance, when it lies in the hemisphere opposite to ref, the
/// prediction of the same block by frame 0. q and -q are the same rotation,
/// but the product averages 4-vectors, so it must never mix q with -q. The
/// test depends only on q . ref, which a rigid motion of the whole scene
/// leaves unchanged: the product is then equivariant. A tie (q . ref = 0,
/// frames 180 degrees apart) keeps the frame.
template <typename S>
inline bool opposite_hemisphere(const S* q, const S* ref) noexcept {
  return q[0] * ref[0] + q[1] * ref[1] + q[2] * ref[2] + q[3] * ref[3] < S(0);
}

/// Geodesic angle in [0, pi] between the rotations of a and b; sign-invariant
/// (a and -a are the same rotation). atan2 form keeps precision near 0.
/// q or -q, whichever has its first non-zero component positive: the sign
/// the trainer writes hemisphere references in, and the one the model reader
/// requires of them (model_file.hpp, bad_quat_ref).
template <typename S>
inline Quat<S> canonical_sign(const Quat<S>& q) noexcept {
  for (int c = 0; c < 4; ++c)
    if (q[c] != S(0)) return q[c] < S(0) ? Quat<S>(-q) : q;
  return q;
}

template <typename S>
inline S quat_angle(const Quat<S>& a, const Quat<S>& b) noexcept {
  const Quat<S> d = qmul(qconj(a), b);
  // std::sqrt, not Eigen's norm(): with -march=x86-64-v3, GCC 12 compiles
  // the latter's _mm_set_sd here to a VEX vmovq form that valgrind 3.19 (the
  // callgrind gates) cannot decode.
  const S n = std::sqrt(d.template tail<3>().squaredNorm());
  return S(2) * std::atan2(n, std::abs(d[0]));
}

/// Rotation vector (angle * axis, |.| <= pi) taking b to a along the shortest
/// path: 2 log(a * b-bar) with the error quaternion in the w >= 0 hemisphere.
template <typename S>
inline Vec3<S> quat_error(const Quat<S>& a, const Quat<S>& b) noexcept {
  Quat<S> e = qmul(a, qconj(b));
  if (e[0] < S(0)) e = -e;
  return S(2) * qlog(e);
}

/// Spherical linear interpolation along the shortest arc; s in [0, 1].
template <typename S>
inline Quat<S> slerp(const Quat<S>& a, const Quat<S>& b, S s) noexcept {
  const Quat<S> bb = align_hemisphere(b, a);
  const Quat<S> d = qmul(qconj(a), bb);
  return qmul(a, qexp<S>(s * qlog(d)));
}

/// True when every component is finite and |q| is within tol of 1.
template <typename S>
inline bool is_unit_quat(const Quat<S>& q, S tol) noexcept {
  if (!q.allFinite()) return false;
  return std::abs(q.norm() - S(1)) <= tol;
}

}  // namespace bipose
