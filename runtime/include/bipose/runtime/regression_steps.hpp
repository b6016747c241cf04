// Steps shared by the reproduction paths (bimanual_product_then_gmr.hpp,
// bimanual_gmr_then_product.hpp, generic.hpp): the block structure of a
// bimanual frame, the hemisphere rule's helpers, the GMR weights and the
// two GMR forms (over conditioned products, and within one frame).
#pragma once

#include <cmath>

#include "bipose/core/frames.hpp"
#include "bipose/core/linalg.hpp"
#include "bipose/core/mixture.hpp"
#include "bipose/core/quaternion.hpp"
#include "bipose/runtime/bimanual_kernels.hpp"
#include "bipose/runtime/model.hpp"
#include "bipose/runtime/workspace.hpp"

namespace bipose {
namespace rt {

/// y = a x (Transpose: a^T x) for a column-major n x n block; y may be x.
template <bool Transpose, int n, class S>
BIPOSE_ALWAYS_INLINE void block_times(const S* a, const S* x, S* y) noexcept {
  S t[unsigned(n)];
  la::static_for<0, n>([&](auto r) BIPOSE_LAMBDA_INLINE {
    auto at = [&](int p) noexcept { return Transpose ? a[p + r * n] : a[r + p * n]; };
    S s = at(0) * x[0];
    la::static_for<1, n>([&](auto p) BIPOSE_LAMBDA_INLINE { s += at(p) * x[p]; });
    t[r] = s;
  });
  la::static_for<0, n>([&](auto r) BIPOSE_LAMBDA_INLINE { y[r] = t[r]; });
}

/// Blocks of a bimanual A (frames.hpp): R, E of the pose used for the left-arm
/// variables (a) and of the one used for the right-arm variables (b), and b.
template <class S>
struct BimanualFrameBlocks {
  Mat3<S> Ra, Rb;
  Mat4<S> Ea, Eb;
  Vec3<S> pa, pb;
  Quat<S> qa, qb;  ///< the unit quaternions of Ea, Eb (E = qmatrix(q))
  void set(const Pose<S>& for_left, const Pose<S>& for_right) noexcept {
    Ra = quat_to_rotation(for_left.q);
    Ea = qmatrix(for_left.q);
    Rb = quat_to_rotation(for_right.q);
    Eb = qmatrix(for_right.q);
    pa = for_left.p;
    pb = for_right.p;
    qa = for_left.q;
    qb = for_right.q;
  }
  /// The frame with its left (bit 0) and/or right (bit 1) quaternion block
  /// negated (the hemisphere rule: E(-q) = -E(q), R(-q) = R(q)).
  void negate_quaternion_blocks(int flips) noexcept {
    if (flips & 1) {
      Ea = -Ea;
      qa = -qa;
    }
    if (flips & 2) {
      Eb = -Eb;
      qb = -qb;
    }
  }
  /// The rotation of frame 1 in frame 0's coordinates: the blocks of
  /// A_0^T A_1 (orthogonal blocks: A_0^-1 = A_0^T), A_1 with the quaternion
  /// blocks that flips negates; no offset. The blocks come from one
  /// quaternion product per arm instead of matrix products:
  /// E(a)^T E(b) = E(a* b) and R(a)^T R(b) = R(a* b) (a, b unit).
  void relative(const BimanualFrameBlocks& f0, const BimanualFrameBlocks& f1, int flips) noexcept {
    qa = qmul(qconj(f0.qa), f1.qa);
    qb = qmul(qconj(f0.qb), f1.qb);
    Ra = quat_to_rotation(qa);
    Ea = qmatrix(qa);
    Rb = quat_to_rotation(qb);
    Eb = qmatrix(qb);
    negate_quaternion_blocks(flips);
    pa.setZero();
    pb.setZero();
  }
  /// The identity frame (A = I, b = 0): a frame in its own coordinates.
  void set_identity() noexcept {
    Ra.setIdentity();
    Ea.setIdentity();
    Rb.setIdentity();
    Eb.setIdentity();
    qa = quat_identity<S>();
    qb = quat_identity<S>();
    pa.setZero();
    pb.setZero();
  }
  /// The position blocks of A^T b (R_a^T p_a, R_b^T p_b): the offset in the
  /// frame's own coordinates, as the information kernels take it. The same
  /// for A_1 and for C = A_0^T A_1 against A_0^T b_1, so a relative frame
  /// takes frame 1's.
  void local_offsets(Vec3<S>& ua, Vec3<S>& ub) const noexcept {
    block_times<true, 3>(Ra.data(), pa.data(), ua.data());
    block_times<true, 3>(Rb.data(), pb.data(), ub.data());
  }
  BlockRotations<S> rotations() const noexcept { return make_block_rotations(Ra.data(), Ea.data(), Rb.data(), Eb.data()); }
};

/// E mu of both arms' quaternion blocks for frame blocks f and a frame-local
/// mean mu (D = 15, time first): the frame's prediction of the quaternions.
template <class S>
inline void transformed_quaternion_means(const BimanualFrameBlocks<S>& f, const S* mu, Quat<S>* out) noexcept {
  // Unrolled: Eigen's 4 x 4 product is a call per entry at -Os.
  block_times<false, 4>(f.Ea.data(), mu + bimanual::kLeftQuat, out[0].data());
  block_times<false, 4>(f.Eb.data(), mu + bimanual::kRightQuat, out[1].data());
}

/// The hemisphere rule (opposite_hemisphere) between two frames' predictions
/// of the two quaternion blocks (a[0], a[1] against b[0], b[1], each a
/// contiguous 4-vector): bit 0 set if the left blocks lie in opposite
/// hemispheres, bit 1 for the right. Symmetric in a and b.
template <class S>
inline int hemisphere_flips(const S* a_left, const S* a_right, const S* b_left, const S* b_right) noexcept {
  return (opposite_hemisphere(a_left, b_left) ? 1 : 0) | (opposite_hemisphere(a_right, b_right) ? 2 : 0);
}

/// Negates the left (bit 0) / right (bit 1) quaternion block of a 14-output vector.
template <class S>
inline void negate_quaternion_outputs(int flips, S* out) noexcept {
  for (int c = 0; c < 4; ++c) {
    if (flips & 1) out[bimanual::kLeftQuat - 1 + c] = -out[bimanual::kLeftQuat - 1 + c];
    if (flips & 2) out[bimanual::kRightQuat - 1 + c] = -out[bimanual::kRightQuat - 1 + c];
  }
}

/// out = A v + b for the block-diagonal A of a bimanual frame and
/// b = [.., pa, 0, pb, 0]; N entries, O = 1 with time first (left as it is).
template <int N, int O, class S>
inline void block_affine(const BimanualFrameBlocks<S>& f, const S* v, S* out) noexcept {
  using VecNN = Eigen::Matrix<S, N, 1>;
  Eigen::Map<const VecNN> vv(v);
  Eigen::Map<VecNN> o(out);
  using bimanual::output_offset;
  if (O == 1) o[0] = vv[0];
  o.template segment<3>(O + output_offset(0)).noalias() = f.Ra * vv.template segment<3>(O + output_offset(0)) + f.pa;
  o.template segment<4>(O + output_offset(1)).noalias() = f.Ea * vv.template segment<4>(O + output_offset(1));
  o.template segment<3>(O + output_offset(2)).noalias() = f.Rb * vv.template segment<3>(O + output_offset(2)) + f.pb;
  o.template segment<4>(O + output_offset(3)).noalias() = f.Eb * vv.template segment<4>(O + output_offset(3));
}

/// out = A v (Transpose: A^T v) for the rotation blocks of a bimanual frame
/// (14 outputs, no time); out may be v.
template <bool Transpose, class S>
inline void block_rotate(const BimanualFrameBlocks<S>& f, const S* v, S* out) noexcept {
  block_times<Transpose, 3>(f.Ra.data(), v + bimanual::kLeftPos - 1, out + bimanual::kLeftPos - 1);
  block_times<Transpose, 4>(f.Ea.data(), v + bimanual::kLeftQuat - 1, out + bimanual::kLeftQuat - 1);
  block_times<Transpose, 3>(f.Rb.data(), v + bimanual::kRightPos - 1, out + bimanual::kRightPos - 1);
  block_times<Transpose, 4>(f.Eb.data(), v + bimanual::kRightQuat - 1, out + bimanual::kRightQuat - 1);
}

/// Normalises the model's quaternion blocks of a GMR output (D-1 entries).
/// False if any output is non-finite or a block's norm is zero or overflows
/// (the caller then reports numerical_failure instead of a bogus "ok").
template <class S, int D_MAX, int K_MAX, int P_MAX>
inline bool normalise_quaternion_blocks(const Model<S, D_MAX, K_MAX, P_MAX>& m, S* out) noexcept {
  for (int i = 0; i < m.D - 1; ++i)
    if (!std::isfinite(out[i])) return false;
  for (int q = 0; q < m.Q; ++q) {
    if (m.quat_start[q] == 0) continue;
    S* b = out + (m.quat_start[q] - 1);
    const S n = std::sqrt(b[0] * b[0] + b[1] * b[1] + b[2] * b[2] + b[3] * b[3]);
    if (!(n > S(0)) || !std::isfinite(n)) return false;
    for (int c = 0; c < 4; ++c) b[c] /= n;
  }
  return true;
}

/// q or -q, whichever lies in ref's hemisphere; on the boundary (q . ref == 0)
/// the sign making the first non-zero component positive, so that q and -q
/// always give the same result.
template <class S>
inline Quat<S> align_to_reference(const Quat<S>& q, const Quat<S>& ref) noexcept {
  const S d = q.dot(ref);
  if (d < S(0)) return -q;
  if (d > S(0)) return q;
  for (int c = 0; c < 4; ++c) {
    if (q[c] < S(0)) return -q;
    if (q[c] > S(0)) return q;
  }
  return q;
}

/// Normalised time weights w_k ∝ exp(lw0_k - (t - mu_t_k)^2 inv_stt_k / 2) of
/// K Gaussian marginals of t, into w: the model's (time_weights) or a
/// workspace's own (the generic path's products). Weights below
/// exp(log_floor) times the largest are exactly 0 (normalise_log_weights).
template <class S>
inline void gaussian_time_weights(int K, const S* mu_t, const S* lw0, const S* inv_stt, S t, S* w,
                                  S log_floor) noexcept {
  // Three contiguous arrays, one stride: with mu's 60-byte rows in the same
  // loop, GCC 12.2's induction-variable optimisation dropped this loop on the
  // Cortex-M3 at -Os (docs/porting.md "Compilers").
  for (int k = 0; k < K; ++k) {
    const S dt = t - mu_t[k];
    w[k] = lw0[k] - S(0.5) * dt * dt * inv_stt[k];
  }
  normalise_log_weights(K, w, log_floor);
}

/// The time weights of frame j's marginal of t (Model::mu_t, lw0, inv_stt)
/// for the model's K components, into w, floored at the model's
/// log_weight_floor: the paths skip the components that weigh 0.
template <class S, int D_MAX, int K_MAX, int P_MAX>
inline void time_weights(const Model<S, D_MAX, K_MAX, P_MAX>& m, int j, S t, S* w) noexcept {
  gaussian_time_weights(m.K, m.mu_t[j], m.lw0[j], m.inv_stt[j], t, w, m.log_weight_floor);
}

/// The GMR mean over conditioned products (product_then_gmr), weights w
/// already normalised: the O outputs into out.
template <class S, int N, int K_MAX>
inline void mean_from_components(int K, int O, const ComponentProducts<S, N, K_MAX>& c, S t, const S* w,
                                 S* out) noexcept {
  for (int i = 0; i < O; ++i) out[i] = S(0);
  for (int k = 0; k < K; ++k) {
    const S wk = w[k], wt = wk * t;
    if (!formed(wk)) continue;
    const S* a = c.a[k];
    const S* g = c.g[k];
    if (c.valid) {
      for (int i = 0; i < O; ++i) out[i] += wk * a[i] - wt * g[i];
    } else {  // a already holds y_k(t)
      for (int i = 0; i < O; ++i) out[i] += wk * a[i];
    }
  }
}

/// GMR on t inside frame j (gmr_then_product), from the time weights in g.w
/// (time_weights(m, j, t, g.w)): component means, the mean g.m and the
/// covariance (+ reg I, packed) into X (g.X if null), frame-local; the
/// components that weigh 0 are skipped unless the model forms every
/// component (g.dev keeps their old rows). NC > 0
/// fixes the number of outputs at compile time.
template <int NC, class S, int D_MAX, int K_MAX, int P_MAX, int O_MAX>
inline void gmr_in_frame(const Model<S, D_MAX, K_MAX, P_MAX>& m, FrameRegression<S, O_MAX, K_MAX>& g, int j, S t,
                         S* X = nullptr) noexcept {
  S* const gX = X != nullptr ? X : g.X;
  // The components that weigh (all of them when the model forms every one):
  // every loop below runs over these.
  int idx[unsigned(K_MAX)];
  int nk = 0;
  const bool every = m.forms_every_component();
  for (int k = 0; k < m.K; ++k)
    if (every || formed(g.w[k])) idx[nk++] = k;
  const int O = NC > 0 ? NC : m.D - 1;
#if BIPOSE_RT_SIMD
  if constexpr (NC >= la::Simd<S>::W) {
    // The same expressions in vectors (and a scalar tail), the mixture mean
    // held in registers.
    using V = typename la::Simd<S>::V;
    constexpr int W = la::Simd<S>::W, nv = NC / W, nt = NC - nv * W;
    V acc[unsigned(nv)] = {};
    S tail[nt > 0 ? unsigned(nt) : 1u] = {};
    for (int n = 0; n < nk; ++n) {
      const int k = idx[n];
      const S dt = t - m.mu[j][k][0];
      const S wk = g.w[k];
      const S* mu = m.mu[j][k] + 1;
      const S* gain = m.gain_t[j][k];
      S* mk = g.dev[k];
      la::static_for<0, nv>([&](auto h) BIPOSE_LAMBDA_INLINE {
        const V v = la::vload(mu + h * W) + la::vload(gain + h * W) * dt;
        la::vstore(mk + h * W, v);
        acc[h] += wk * v;
      });
      la::static_for<nv * W, NC>([&](auto i) BIPOSE_LAMBDA_INLINE {
        mk[i] = mu[i] + gain[i] * dt;
        tail[i - nv * W] += wk * mk[i];
      });
    }
    la::static_for<0, nv>([&](auto h) BIPOSE_LAMBDA_INLINE { la::vstore(g.m + h * W, acc[h]); });
    la::static_for<nv * W, NC>([&](auto i) BIPOSE_LAMBDA_INLINE { g.m[i] = tail[i - nv * W]; });
    for (int n = 0; n < nk; ++n) {
      S* d = g.dev[idx[n]];
      la::static_for<0, nv>([&](auto h) BIPOSE_LAMBDA_INLINE { la::vstore(d + h * W, la::vload(d + h * W) - acc[h]); });
      la::static_for<nv * W, NC>([&](auto i) BIPOSE_LAMBDA_INLINE { d[i] -= g.m[i]; });
    }
  } else
#endif
  {
    for (int i = 0; i < O; ++i) g.m[i] = S(0);
    for (int n = 0; n < nk; ++n) {
      const int k = idx[n];
      const S dt = t - m.mu[j][k][0];
      S* mk = g.dev[k];  // the component's mean for now
      for (int i = 0; i < O; ++i) {
        mk[i] = m.mu[j][k][i + 1] + m.gain_t[j][k][i] * dt;
        g.m[i] += g.w[k] * mk[i];
      }
    }
    for (int n = 0; n < nk; ++n)
      for (int i = 0; i < O; ++i) g.dev[idx[n]][i] -= g.m[i];
  }
  // Law of total covariance, centred: sum_k w_k (C_k + d_k d_k^T) + reg I with
  // d_k = m_k - m, row by row of the packed lower triangle; each entry sums
  // its K terms in order, starting from 0.
  if constexpr (NC > 0) {
    // Rows unrolled and held in registers over the K terms, in vectors
    // where the build has them: the same expression per entry as the loop
    // below, so the same bits.
    la::static_for<0, NC>([&](auto r) BIPOSE_LAMBDA_INLINE {
      constexpr int o = la::pidx(r, 0);
#if BIPOSE_RT_SIMD
      using V = typename la::Simd<S>::V;
      constexpr int W = la::Simd<S>::W, nv = (r + 1) / W;
      V acc[nv > 0 ? unsigned(nv) : 1u] = {};
#else
      constexpr int W = 1, nv = 0;
#endif
      S tail[unsigned(r + 1 - nv * W) > 0 ? unsigned(r + 1 - nv * W) : 1u] = {};
      for (int n = 0; n < nk; ++n) {
        const int k = idx[n];
        const S w = g.w[k];
        const S* C = m.mat[j][k].data() + o;
        const S* d = g.dev[k];
        const S wdr = w * d[r];
#if BIPOSE_RT_SIMD
        la::static_for<0, nv>([&](auto h) BIPOSE_LAMBDA_INLINE {
          acc[h] += la::vload(C + h * W) * w + la::vload(d + h * W) * wdr;
        });
#endif
        la::static_for<nv * W, r + 1>([&](auto c) BIPOSE_LAMBDA_INLINE { tail[c - nv * W] += w * C[c] + wdr * d[c]; });
      }
#if BIPOSE_RT_SIMD
      la::static_for<0, nv>([&](auto h) BIPOSE_LAMBDA_INLINE { la::vstore(gX + o + h * W, acc[h]); });
#endif
      la::static_for<nv * W, r + 1>([&](auto c) BIPOSE_LAMBDA_INLINE { gX[o + c] = tail[c - nv * W]; });
    });
  } else {
    const int np = la::packed_size(O);
    for (int i = 0; i < np; ++i) gX[i] = S(0);
    for (int n = 0; n < nk; ++n) {
      const int k = idx[n];
      const S w = g.w[k];
      const S* C = m.mat[j][k].data();
      const S* d = g.dev[k];
      for (int r = 0; r < O; ++r) {
        S* xr = gX + la::pidx(r, 0);
        const S* cr = C + la::pidx(r, 0);
        const S wdr = w * d[r];
        for (int c = 0; c <= r; ++c) xr[c] += w * cr[c] + wdr * d[c];
      }
    }
  }
  for (int r = 0; r < O; ++r) gX[la::pidx(r, r)] += m.reg;
}

}  // namespace rt
}  // namespace bipose
