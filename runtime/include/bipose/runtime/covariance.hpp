// The regressed uncertainty of the attractors (opt-in; docs/runtime.md
// "Attractor covariance"). Pass a CovarianceWorkspace to tick() (or
// regress_bimanual) and it holds, after an ok tick, for each arm:
//
//   pos   3 x 3  covariance of the position attractor x^ [m^2];
//   quat  4 x 4  covariance of the raw GMR quaternion block (before its
//                normalisation; the hemisphere of the attractor) [1];
//   rot   3 x 3  the orientation covariance in the tangent space at the
//                attractor quaternion q^ = m / |m| (m the raw GMR block) [rad^2]:
//                rot = J quat J^T / |m|^2,  J = 2 [ -v | w I + [v]x ],  q^ = [w, v].
//
// J is the Jacobian of delta = 2 log(q * q^-bar) at q = q^: the world-frame
// rotation vector by which a quaternion q differs from the attractor, the
// same error the orientation command (7) multiplies by Ko. J q^ = 0, so the
// radial part (the norm the attractor discards) drops out and 1/|m| is the
// delta method of the normalisation m -> m / |m|.
//
// Both orders, from the model's full covariances:
//  - product_then_gmr: per component k the product conditioned on t has
//    covariance Lambda_yy,k^-1 (from the Cholesky factor the tick already
//    computes); GMR by the law of total covariance,
//    Sigma = sum_k h_k (Lambda_yy,k^-1 + (y_k - y)(y_k - y)^T) + reg I
//    (the reg the host reproduction adds, bipose::train::gmr);
//  - gmr_then_product: per frame the GMR covariance X_j (law of total
//    covariance + reg I, as the tick computes it), S_j = A_j X_j A_j^T in W;
//    P = 1: S_0; P = 2: the product's S_0 - S_0 (S_0 + S_1)^-1 S_0, formed in
//    frame 0's coordinates as the tick works (bimanual_gmr_then_product.hpp).
// Only the four diagonal blocks (position and quaternion of each arm) are
// formed. No heap, bounded loops, noexcept; float or double.
//
// Staged use (ImpedanceReproducer's staged policy, docs/runtime.md "Variable
// impedance"): `blocks` selects which of the four blocks a tick forms (the
// others keep their last value), and `component` >= 0 refreshes only that
// component's conditional blocks in product_then_gmr, reusing the others'
// from earlier ticks (with P = 2 in the object frame's coordinates). The
// defaults (all blocks, every component) give the exact covariance of this
// tick.
#pragma once

#include <cmath>
#include <cstddef>
#include <type_traits>

#include "bipose/core/frames.hpp"
#include "bipose/core/linalg.hpp"
#include "bipose/core/mixture.hpp"
#include "bipose/core/quaternion.hpp"
#include "bipose/runtime/types.hpp"

namespace bipose {

/// The covariance argument of the tick functions: a CovarianceWorkspace
/// pointer (opt-in), or NoCovariance, the plain tick's default, with which the
/// covariance code is not compiled into the tick at all (flash on a target).
struct NoCovariance {};
template <class C>
constexpr bool kWithCovariance = !std::is_same<C, NoCovariance>::value && !std::is_same<C, std::nullptr_t>::value;

/// One arm's attractor covariance (see the file comment).
template <class S>
struct ArmCovariance {
  Mat3<S> pos = Mat3<S>::Zero();
  Mat4<S> quat = Mat4<S>::Zero();
  Mat3<S> rot = Mat3<S>::Zero();
};

/// Caller-owned storage of the covariance computation: per-component blocks
/// and scratch (K_MAX as the Reproducer's), the result in arm[0] (left) and
/// arm[1] (right). valid is true after an ok tick that computed it.
template <class S, int K_MAX>
struct CovarianceWorkspace {
  static constexpr int kBlocks = bimanual::kOutputBlockCount;  // xL, eL, xR, eR of the 14 outputs
  static constexpr std::size_t uK = std::size_t(K_MAX);
  S comp[uK][kBlocks][16];  // component k's block b, entry (r, c) at r * 4 + c
  S Z[bimanual::kOutputs * bimanual::kOutputs];             // scratch: L^-1 (packed), or L^-1 S_0 (dense)
  ArmCovariance<S> arm[2];
  bool valid = false;
  unsigned blocks = 0xFu;  // bit b: form block b (xL, eL, xR, eR); others keep their value
  int component = -1;      // product_then_gmr: >= 0 refreshes comp[component] only (< K)
  // product_then_gmr: component k weighed 0 on a tick, which did not form it,
  // since its blocks were last refreshed; they are refreshed when it is next formed.
  bool unformed[uK] = {};
  bool wants(int b) const noexcept { return ((blocks >> b) & 1u) != 0; }
  bool refreshes(int k) const noexcept { return component < 0 || component == k || unformed[k]; }
};

/// The orientation covariance in the tangent space at the unit quaternion q
/// (the file comment): scale J Sigma_q J^T, J = 2 [-v | w I + [v]x].
template <class S>
inline Mat3<S> rotation_covariance(const Quat<S>& q, const Mat4<S>& sigma_q, S scale) noexcept {
  Eigen::Matrix<S, 3, 4> J;
  const S w = q[0], x = q[1], y = q[2], z = q[3];
  J << -x, w, -z, y,  //
      -y, z, w, -x,   //
      -z, -y, x, w;
  J *= S(2);
  const Mat3<S> r = scale * (J * sigma_q * J.transpose());
  return S(0.5) * (r + r.transpose());
}

namespace rt {

/// The four output blocks among the 14 outputs (core/frames.hpp).
using bimanual::output_offset;
using bimanual::output_size;

/// The four diagonal blocks of Lambda_yy^-1 = L^-T L^-1 from the factor L that
/// packed_condition_on_time leaves in M (the block from (1, 1) on) into blk:
/// Z = L^-1 (packed lower), then Sigma_ab = sum_q Z_qa Z_qb.
template <class S>
inline void conditional_covariance_blocks(const S* M, const S* inv_diag, S* Z, S (*blk)[16]) noexcept {
  constexpr int n = bimanual::kOutputs;
  // Unrolled (compile-time n): this runs once per component and tick.
  la::lower_inverse<n, 1>(M, inv_diag, n, Z);
  la::static_for<0, 4>([&](auto b) BIPOSE_LAMBDA_INLINE {
    constexpr int o = output_offset(b), len = output_size(b);
    la::static_for<0, len>([&](auto r) BIPOSE_LAMBDA_INLINE {
      la::static_for<r, len>([&](auto c) BIPOSE_LAMBDA_INLINE {
        constexpr int a = o + r, bb = o + c;  // bb >= a: Z_qa Z_qb is zero for q < bb
        S s = S(0);
        la::static_for<bb, n>([&](auto q) BIPOSE_LAMBDA_INLINE { s += Z[la::pidx(q, a)] * Z[la::pidx(q, bb)]; });
        blk[b][r * 4 + c] = s;
        blk[b][c * 4 + r] = s;
      });
    });
  });
}

/// Copies the wanted blocks into cw.arm[.].pos / quat.
template <class S, int K_MAX>
inline void store_blocks(const S (*blk)[16], CovarianceWorkspace<S, K_MAX>& cw) noexcept {
  for (int a = 0; a < 2; ++a) {
    if (cw.wants(2 * a))
      for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 3; ++c) cw.arm[a].pos(r, c) = blk[2 * a][r * 4 + c];
    if (cw.wants(2 * a + 1))
      for (int r = 0; r < 4; ++r)
        for (int c = 0; c < 4; ++c) cw.arm[a].quat(r, c) = blk[2 * a + 1][r * 4 + c];
  }
}

/// GMR covariance blocks over the components (product_then_gmr): weights w
/// (normalised), component means mean_k = a_k - g_k t (or a_k when
/// !time_slope), the mixture mean y, reg added on the diagonal.
template <class S, int K_MAX>
inline void mixture_covariance_blocks(int K, const S* w, const S* comp_a_base, std::size_t stride,
                                      const S* comp_g_base, bool time_slope, S t, const S* y, S reg,
                                      CovarianceWorkspace<S, K_MAX>& cw) noexcept {
  S acc[4][16];
  for (int b = 0; b < 4; ++b) {
    if (!cw.wants(b)) continue;
    const int o = output_offset(b), len = output_size(b);
    S* A = acc[b];
    for (int i = 0; i < 16; ++i) A[i] = S(0);
    for (int k = 0; k < K; ++k) {
      if (!formed(w[k])) continue;
      const S* ak = comp_a_base + std::size_t(k) * stride + o;
      const S* gk = comp_g_base + std::size_t(k) * stride + o;
      const S* ck = cw.comp[k][b];
      S d[4];
      for (int r = 0; r < len; ++r) d[r] = (time_slope ? ak[r] - gk[r] * t : ak[r]) - y[o + r];
      for (int r = 0; r < len; ++r)
        for (int c = r; c < len; ++c) A[r * 4 + c] += w[k] * (ck[r * 4 + c] + d[r] * d[c]);
    }
    for (int r = 0; r < len; ++r) {
      A[r * 4 + r] += reg;
      for (int c = r + 1; c < len; ++c) A[c * 4 + r] = A[r * 4 + c];
    }
  }
  store_blocks(acc, cw);
}

/// blk = R blk R^T for one len x len block (entry (r, c) at r * 4 + c,
/// symmetric) and a column-major rotation block R of a bimanual frame: a
/// covariance block in the frame's coordinates mapped to the world.
template <class S>
inline void rotate_block(const S* R, int len, S* blk) noexcept {
  constexpr int kP4 = la::packed_size(4);
  S f[kP4], T[16], g[kP4];
  for (int r = 0; r < len; ++r)
    for (int c = 0; c <= r; ++c) f[la::pidx(r, c)] = blk[r * 4 + c];
  // R f R^T = B^T f B for B = R^T, which is R's column-major array read
  // row-major.
  la::congruence_t(f, R, len, len, T, g);
  for (int r = 0; r < len; ++r)
    for (int c = 0; c <= r; ++c) {
      blk[r * 4 + c] = g[la::pidx(r, c)];
      blk[c * 4 + r] = g[la::pidx(r, c)];
    }
}

/// The blocks of cw.arm that this tick formed (cw.wants), computed in a
/// frame's coordinates, mapped to the world by rotate_block with the frame's
/// rotation blocks rot[b] (R_a, E_a, R_b, E_b).
template <class S, int K_MAX>
inline void rotate_arm_blocks(const S* const* rot, CovarianceWorkspace<S, K_MAX>& cw) noexcept {
  S blk[4][16] = {};
  for (int b = 0; b < 4; ++b) {
    if (!cw.wants(b)) continue;
    const int len = output_size(b);
    for (int r = 0; r < len; ++r)
      for (int c = 0; c < len; ++c) blk[b][r * 4 + c] = b % 2 == 0 ? cw.arm[b / 2].pos(r, c) : cw.arm[b / 2].quat(r, c);
    rotate_block(rot[b], len, blk[b]);
  }
  store_blocks(blk, cw);
}

/// gmr_then_product, in frame 0's coordinates (X_j = frame j's GMR
/// covariance, C = A_0^T A_1): blocks of X_0 (P = 1) or X_0 - W^T W,
/// W = L^-1 X_0 with L L^T = X_0 + C X_1 C^T (P = 2), each then mapped to the
/// world as R_b blk R_b^T by its rotation block rot[b] of A_0 (column-major
/// R_a, E_a, R_b, E_b). X_0 and the factor L (la::cholesky) packed lower,
/// inv_diag its reciprocal diagonal; L null for P = 1.
template <class S, int K_MAX>
inline void product_covariance_blocks(const S* X0, const S* L, const S* inv_diag, const S* const* rot,
                                      CovarianceWorkspace<S, K_MAX>& cw) noexcept {
  constexpr int n = bimanual::kOutputs;
  S* W = cw.Z;  // per wanted block: W[i * len + c] = (L^-1 X_0)(i, o + c)
  S blk[4][16];
  for (int b = 0; b < 4; ++b) {
    if (!cw.wants(b)) continue;
    const int o = output_offset(b), len = output_size(b);
    if (L != nullptr) {
      for (int i = 0; i < n; ++i)
        for (int c = 0; c < len; ++c) W[i * len + c] = X0[la::pidx(i, o + c)];
      la::forward_rows(L, inv_diag, n, W, len, len);
    }
    for (int r = 0; r < len; ++r)  // the block in frame 0's coordinates
      for (int c = 0; c <= r; ++c) {
        S s = X0[la::pidx(o + r, o + c)];
        if (L != nullptr)
          for (int q = 0; q < n; ++q) s -= W[q * len + r] * W[q * len + c];
        blk[b][r * 4 + c] = s;
        blk[b][c * 4 + r] = s;
      }
    rotate_block(rot[b], len, blk[b]);
  }
  store_blocks(blk, cw);
}

/// The tangent-space projection (file comment) of both arms' quaternion
/// blocks, from the raw (not yet normalised) 14 outputs. False if a block's
/// norm is zero or non-finite (the tick reports numerical_failure anyway).
template <class S, int K_MAX>
inline bool project_rotation_covariance(const S* raw, CovarianceWorkspace<S, K_MAX>& cw) noexcept {
  for (int a = 0; a < 2; ++a) {
    if (!cw.wants(2 * a + 1)) continue;
    const S* m = raw + (a == 0 ? bimanual::kLeftQuat - 1 : bimanual::kRightQuat - 1);
    const Quat<S> q(m[0], m[1], m[2], m[3]);
    const S n = q.norm();
    if (!(n > S(0)) || !std::isfinite(n)) return false;
    cw.arm[a].rot = rotation_covariance(Quat<S>(q / n), cw.arm[a].quat, S(1) / (n * n));
  }
  return true;
}

}  // namespace rt

}  // namespace bipose
