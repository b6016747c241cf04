// Gaussian mixture regression on t, in the two forms of the orders: over the
// conditioned products (product-then-gmr: the mean of the components' y_k(t))
// and within one frame
// (gmr-then-product: mean and covariance by the law of total covariance);
// then the output's quaternion blocks normalised (both orders, and the
// generic path).
#pragma once

#include <cmath>

#include "bipose/core/frames.hpp"
#include "bipose/core/linalg.hpp"
#include "bipose/core/mixture.hpp"
#include "bipose/runtime/model.hpp"
#include "bipose/runtime/workspace.hpp"

namespace bipose {
namespace rt {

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

}  // namespace rt
}  // namespace bipose
