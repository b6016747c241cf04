// The generic reproduction path (docs/runtime.md "Storage and kernels",
// "Generic models"): any D <= D_MAX, any P <= P_MAX frames with a dense
// invertible A, both orders, on the kernel layer (core/linalg.hpp). A^-1 is
// computed only when a frame changes (exact comparison with the cached
// copy); with product_then_gmr the frame's transformed precisions are cached
// with it, so a tick transforms only the frames that moved. On x86-64
// product_then_gmr runs W components at once (la::Lanes), the congruence
// from the precisions' factors; elsewhere one component at a time.
#pragma once

#include <cmath>

#include "bipose/core/linalg.hpp"
#include "bipose/core/mixture.hpp"
#include "bipose/core/quaternion.hpp"
#include "bipose/runtime/model.hpp"
#include "bipose/runtime/regression_steps.hpp"
#include "bipose/runtime/types.hpp"
#include "bipose/runtime/workspace.hpp"

namespace bipose {
namespace rt {

/// f(o) for each of the model's quaternion blocks that the hemisphere rule
/// reads in the n-vectors here: start s in D-space at offset o = s - shift
/// (a block at the input, s = 0, is none).
template <class S, int D_MAX, int K_MAX, int P_MAX, class F>
inline void for_quaternion_blocks(const Model<S, D_MAX, K_MAX, P_MAX>& m, int shift, int n, F&& f) noexcept {
  for (int q = 0; q < m.Q; ++q) {
    const int o = m.quat_start[q] - shift;
    if (m.quat_start[q] == 0 || o < 0 || o + 4 > n) continue;
    f(o);
  }
}

/// Hemisphere rule of the generic path: sg[i] = -1 on each of the model's
/// quaternion blocks (start s in D-space, s - shift in the n-vectors here)
/// where frame j's transformed mean tm lies opposite to frame 0's m0, +1
/// elsewhere. The frame's Gaussian then enters the product with the block
/// negated: precision F Lt F, information vector F e (F = diag(sg)). Returns
/// whether any block is negated.
template <class S, int D_MAX, int K_MAX, int P_MAX>
inline bool hemisphere_signs(const Model<S, D_MAX, K_MAX, P_MAX>& m, int shift, int n, const S* m0, const S* tm,
                             S* sg) noexcept {
  for (int i = 0; i < n; ++i) sg[i] = S(1);
  bool any = false;
  for_quaternion_blocks(m, shift, n, [&](int o) {
    if (!opposite_hemisphere(tm + o, m0 + o)) return;
    for (int c = 0; c < 4; ++c) sg[o + c] = S(-1);
    any = true;
  });
  return any;
}

/// acc += F lam F, v += F e (packed n x n; F = diag(sg) when signed).
template <class S>
inline void add_signed(int n, const S* lam, const S* e, bool signed_, const S* sg, S* acc, S* v) noexcept {
  const int np = la::packed_size(n);
  if (!signed_) {
    for (int i = 0; i < np; ++i) acc[i] += lam[i];
    for (int i = 0; i < n; ++i) v[i] += e[i];
    return;
  }
  for (int r = 0; r < n; ++r) {
    S* ar = acc + la::pidx(r, 0);
    const S* lr = lam + la::pidx(r, 0);
    for (int c = 0; c <= r; ++c) ar[c] += sg[r] * sg[c] * lr[c];
    v[r] += sg[r] * e[r];
  }
}

/// Whether the cached row-major D x D A (stride D) and b equal the
/// column-major fA (stride D) and fb, entry by entry.
template <class S>
inline bool same_frame(int D, const S* A, const S* b, const S* fA, const S* fb) noexcept {
  for (int r = 0; r < D; ++r)
    if (b[r] != fb[r]) return false;
  for (int c = 0; c < D; ++c)
    for (int r = 0; r < D; ++r)
      if (A[r * D + c] != fA[c * D + r]) return false;
  return true;
}

/// y = A[o:, o:] x + b[o:] for the row-major D x D A (stride D), n = D - o.
template <class S>
inline void affine_rows(const S* A, const S* b, int D, int o, const S* x, S* y) noexcept {
  const int n = D - o;
  for (int r = 0; r < n; ++r) y[r] = la::dot(A + (o + r) * D + o, x, n) + b[o + r];
}

/// Conditions component k's product on t, in precision form, from its joint
/// precision ws.M (packed, n x n, time first) and information vector ws.v:
/// Cholesky of Lambda_yy only (n-1), then
///   u = L^-1 Lambda_yt, v = L^-1 eta_y, 1/Sigma_tt = Lambda_tt - u.u,
///   mu_t = Sigma_tt (eta_t - u.v), y(t) = L^-T v - (L^-T u) t.
template <class S, int D_MAX, int K_MAX, int P_MAX>
inline bool condition_component(const Model<S, D_MAX, K_MAX, P_MAX>& m, GenericWorkspace<S, D_MAX, K_MAX, P_MAX>& ws,
                                int k, int n) noexcept {
  const int o = n - 1;
  S* u = ws.comp.g[k];
  S* v = ws.comp.a[k];
  S schur, uv;
  if (!la::condition_on_first<0>(ws.M, ws.v, o, ws.inv_diag, u, v, schur, &uv)) return false;
  la::backward<0, 1>(ws.M, ws.inv_diag, o, u);
  la::backward<0, 1>(ws.M, ws.inv_diag, o, v);
  ws.comp_inv_stt[k] = schur;
  ws.comp_mu_t[k] = (ws.v[0] - uv) / schur;
  ws.comp_lw0[k] = m.log_prior[k] - S(0.5) * (la::kLog2Pi<S> - std::log(schur));
  return true;
}

/// The time weights of a product's component k when every frame leaves the
/// input apart: frame 0's marginal of the input, in world units.
template <class S, int D_MAX, int K_MAX, int P_MAX>
inline void decoupled_time_marginal(const Model<S, D_MAX, K_MAX, P_MAX>& m,
                                    GenericWorkspace<S, D_MAX, K_MAX, P_MAX>& ws, int k) noexcept {
  const S a00 = ws.A[0][0];
  ws.comp_mu_t[k] = a00 * m.mu[0][k][0] + ws.b[0][0];
  ws.comp_inv_stt[k] = m.inv_stt[0][k] / (a00 * a00);
  ws.comp_lw0[k] = m.lw0[0][k] - std::log(std::fabs(a00));
}

#if BIPOSE_RT_SOA
/// Largest D_MAX whose kernels are unrolled for a model of D = D_MAX (the
/// bimanual D = 15 among them).
constexpr int kMaxUnrolledD = 16;

/// f(la::Int<D_MAX>{}) when the model fills a capacity of at most
/// kMaxUnrolledD (the kernels then fix n at compile time), else f(la::Int<0>{}).
template <int D_MAX, class F>
BIPOSE_ALWAYS_INLINE void with_model_size(int D, F&& f) noexcept {
  if constexpr (D_MAX <= kMaxUnrolledD) {
    if (D == D_MAX) {
      f(la::Int<D_MAX>{});
      return;
    }
  }
  f(la::Int<0>{});
}

/// The model's precisions' factors and means as lanes (GenericWorkspace::
/// lane_prec_factor, lane_mu). Z with Lambda = Z^T Z and Z lower is the
/// Cholesky factor of Lambda in reversed index order: J Lambda J = C C^T
/// (J the reversal) gives Lambda = U U^T with U = J C J upper, and Z = U^T
/// (= L^-1 for Sigma = L L^T: the factor is unique). False when a precision
/// is not SPD in S.
template <class S, int D_MAX, int K_MAX, int P_MAX>
inline bool load_model_lanes(const Model<S, D_MAX, K_MAX, P_MAX>& m,
                             GenericWorkspace<S, D_MAX, K_MAX, P_MAX>& ws) noexcept {
  constexpr int W = la::Lanes<S>::W;
  const int D = m.D, K = m.K;
  S* rev = ws.M;
  S* Z = ws.lt;
  for (int j = 0; j < m.P; ++j)
    for (int k = 0; k < K; ++k) {
      const S* lam = m.mat[j][k].data();
      for (int r = 0; r < D; ++r)
        for (int c = 0; c <= r; ++c) rev[la::pidx(r, c)] = lam[la::pidx(D - 1 - c, D - 1 - r)];
      if (!la::cholesky<0>(rev, D, ws.inv_diag)) return false;
      for (int r = 0; r < D; ++r)
        for (int c = 0; c <= r; ++c) Z[la::pidx(r, c)] = rev[la::pidx(D - 1 - c, D - 1 - r)];
      for (int w = k % W; w < (k == K - 1 ? W : k % W + 1); ++w) {  // spare lanes repeat K - 1
        for (int i = 0; i < la::packed_size(D); ++i) ws.lane_prec_factor[j][k / W][i].set(w, Z[i]);
        for (int i = 0; i < D; ++i) ws.lane_mu[j][k / W][i].set(w, m.mu[j][k][i]);
      }
    }
  ws.model_lanes = true;
  return true;
}

/// Frame j's transforms for W components at once: with Lambda = Z^T Z (load_model_lanes) and
/// Y = Z A^-1, the precision A^-T Lambda A^-1 = Y^T Y and the information
/// vector A^-T Lambda A^-1 (A mu + b) = Y^T (Z (mu + A^-1 b)); the means
/// A mu + b only on the quaternion blocks' rows (the hemisphere rule).
template <class S, int D_MAX, int K_MAX, int P_MAX>
inline void transform_frame_lanes(const Model<S, D_MAX, K_MAX, P_MAX>& m, GenericWorkspace<S, D_MAX, K_MAX, P_MAX>& ws,
                                  int j) noexcept {
  using L = la::Lanes<S>;
  const int D = m.D, G = la::lane_groups<S>(m.K);
  const S* A = ws.A[j];
  const S* b = ws.b[j];
  const S* Ainv = ws.Ainv[j];
  for (int r = 0; r < D; ++r) ws.x[r] = la::dot(Ainv + r * D, b, D);  // A^-1 b
  for (int i = 0; i < D * D; ++i) ws.lane_B[i] = L(Ainv[i]);
  for (int g = 0; g < G; ++g) {
    const L* Z = ws.lane_prec_factor[j][g];
    const L* mu = ws.lane_mu[j][g];
    for (int i = 0; i < D; ++i) ws.lane_a[i] = mu[i] + L(ws.x[i]);
    with_model_size<D_MAX>(D, [&](auto nc) BIPOSE_LAMBDA_INLINE {
      constexpr int N = decltype(nc)::value;
      la::factor_congruence<N>(Z, ws.lane_B, D, D, ws.lane_Y, ws.lane_lam[j][g]);
      la::lower_mv<N>(Z, D, ws.lane_a, ws.lane_u);
      la::combine_rows<N>(D, D, ws.lane_u, ws.lane_Y, D, ws.lane_eta[j][g]);  // Y^T (Z (mu + A^-1 b))
    });
    for_quaternion_blocks(m, 0, D, [&](int o) {
      for (int r = o; r < o + 4; ++r) {
        L s(b[r]);
        for (int c = 0; c < D; ++c) s += mu[c] * A[r * D + c];
        ws.lane_mean[j][g][r] = s;
      }
    });
  }
}

/// hemisphere_signs (shift 0) lane by lane: sg[i] = -1 in lane w on the
/// quaternion blocks where frame j's mean tm lies opposite to frame 0's m0
/// in that lane. Returns whether any lane negates a block.
template <class S, int D_MAX, int K_MAX, int P_MAX>
inline bool hemisphere_signs_lanes(const Model<S, D_MAX, K_MAX, P_MAX>& m, int n, const la::Lanes<S>* m0,
                                   const la::Lanes<S>* tm, la::Lanes<S>* sg) noexcept {
  using L = la::Lanes<S>;
  for (int i = 0; i < n; ++i) sg[i] = L(S(1));
  bool any = false;
  for_quaternion_blocks(m, 0, n, [&](int o) {
    for (int w = 0; w < L::W; ++w) {
      S a[4], r[4];
      for (int c = 0; c < 4; ++c) {
        a[c] = tm[o + c][w];
        r[c] = m0[o + c][w];
      }
      if (!opposite_hemisphere(a, r)) continue;
      for (int c = 0; c < 4; ++c) sg[o + c].set(w, S(-1));
      any = true;
    }
  });
  return any;
}

/// condition_component for W components at once: factors ws.lane_M's
/// output block in place, u = L^-T L^-1 Lambda_yt into lane_u,
/// L^-T L^-1 eta_y into lane_a; the marginal precision of t and u.v.
template <int NC, class S, int D_MAX, int K_MAX, int P_MAX>
inline bool condition_lanes(GenericWorkspace<S, D_MAX, K_MAX, P_MAX>& ws, int o, la::Lanes<S>& schur,
                            la::Lanes<S>& uv) noexcept {
  if (!la::condition_on_first<NC>(ws.lane_M, ws.lane_v, o, ws.lane_inv_diag, ws.lane_u, ws.lane_a, schur, &uv))
    return false;
  la::backward<NC, 1>(ws.lane_M, ws.lane_inv_diag, o, ws.lane_u);
  la::backward<NC, 1>(ws.lane_M, ws.lane_inv_diag, o, ws.lane_a);
  return true;
}

/// Transforms the frames that moved and conditions every component's
/// product on t, W components at once: the lanes' form of the scalar
/// conditioned_products below (the same steps, the congruence from the
/// precision's factor). False when a product is not SPD.
template <class S, int D_MAX, int K_MAX, int P_MAX>
inline bool conditioned_products(const Model<S, D_MAX, K_MAX, P_MAX>& m, GenericWorkspace<S, D_MAX, K_MAX, P_MAX>& ws,
                                 bool input_decoupled) noexcept {
  using L = la::Lanes<S>;
  constexpr int W = L::W;
  const int D = m.D, K = m.K, P = m.P, G = la::lane_groups<S>(K), np = la::packed_size(D), o = D - 1;
  if (!ws.model_lanes && !load_model_lanes(m, ws)) return false;
  bool retransformed = false;
  for (int j = 0; j < P; ++j) {
    if (ws.frame_transformed[j]) continue;
    transform_frame_lanes(m, ws, j);
    ws.frame_transformed[j] = true;
    retransformed = true;
  }
  if (!retransformed && ws.comp.valid) return true;
  ws.comp.valid = false;
  for (int g = 0; g < G; ++g) {
    bool any_flip = false;
    for (int j = 1; j < P && m.Q > 0 && !any_flip; ++j)
      any_flip = hemisphere_signs_lanes(m, D, ws.lane_mean[0][g], ws.lane_mean[j][g], ws.lane_sg);
    if (!any_flip) {  // the frames' sum in one pass
      for (int i = 0; i < np; ++i) {
        L s = ws.lane_lam[0][g][i];
        for (int j = 1; j < P; ++j) s += ws.lane_lam[j][g][i];
        ws.lane_M[i] = s;
      }
      for (int i = 0; i < D; ++i) {
        L s = ws.lane_eta[0][g][i];
        for (int j = 1; j < P; ++j) s += ws.lane_eta[j][g][i];
        ws.lane_v[i] = s;
      }
    } else {
      for (int i = 0; i < np; ++i) ws.lane_M[i] = ws.lane_lam[0][g][i];
      for (int i = 0; i < D; ++i) ws.lane_v[i] = ws.lane_eta[0][g][i];
      for (int j = 1; j < P; ++j) {
        const bool flip = hemisphere_signs_lanes(m, D, ws.lane_mean[0][g], ws.lane_mean[j][g], ws.lane_sg);
        add_signed(D, ws.lane_lam[j][g], ws.lane_eta[j][g], flip, ws.lane_sg, ws.lane_M, ws.lane_v);
      }
    }
    L* u = ws.lane_u;
    L* a = ws.lane_a;
    L schur, uv;
    bool ok = false;
    with_model_size<D_MAX>(D, [&](auto nc) BIPOSE_LAMBDA_INLINE {
      constexpr int N = decltype(nc)::value;
      ok = condition_lanes<(N > 0 ? N - 1 : 0)>(ws, o, schur, uv);
    });
    if (!ok) return false;
    const L mu_t = (ws.lane_v[0] - uv) / schur;
    for (int w = 0; w < W && g * W + w < K; ++w) {
      const int k = g * W + w;
      for (int i = 0; i < o; ++i) {
        ws.comp.g[k][i] = u[i][w];
        ws.comp.a[k][i] = a[i][w];
      }
      ws.comp_inv_stt[k] = schur[w];
      ws.comp_mu_t[k] = mu_t[w];
      ws.comp_lw0[k] = m.log_prior[k] - S(0.5) * (la::kLog2Pi<S> - std::log(schur[w]));
      if (input_decoupled) decoupled_time_marginal(m, ws, k);
    }
  }
  ws.comp.valid = true;
  return true;
}
#else
/// Transforms the frames that moved (congruence_t with A^-1) and conditions
/// every component's product on t, one component at a time. False when a
/// product is not SPD.
template <class S, int D_MAX, int K_MAX, int P_MAX>
inline bool conditioned_products(const Model<S, D_MAX, K_MAX, P_MAX>& m, GenericWorkspace<S, D_MAX, K_MAX, P_MAX>& ws,
                                 bool input_decoupled) noexcept {
  const int D = m.D, K = m.K, P = m.P;
  bool retransformed = false;
  for (int j = 0; j < P; ++j) {
    if (ws.frame_transformed[j]) continue;
    for (int k = 0; k < K; ++k) {
      la::congruence_t(m.mat[j][k].data(), ws.Ainv[j], D, D, ws.G, ws.lam[j][k]);  // A^-T Lambda A^-1
      affine_rows(ws.A[j], ws.b[j], D, 0, m.mu[j][k], ws.mean[j][k]);             // A mu + b
      la::sym_mv(ws.lam[j][k], D, ws.mean[j][k], ws.eta[j][k]);
    }
    ws.frame_transformed[j] = true;
    retransformed = true;
  }
  if (!retransformed && ws.comp.valid) return true;
  ws.comp.valid = false;
  const int np = la::packed_size(D);
  for (int k = 0; k < K; ++k) {
    for (int i = 0; i < np; ++i) ws.M[i] = S(0);
    for (int i = 0; i < D; ++i) ws.v[i] = S(0);
    for (int j = 0; j < P; ++j) {
      // Hemisphere rule on the transformed means of the quaternion blocks.
      const bool flip = j > 0 && m.Q > 0 && hemisphere_signs(m, 0, D, ws.mean[0][k], ws.mean[j][k], ws.x);
      add_signed(D, ws.lam[j][k], ws.eta[j][k], flip, ws.x, ws.M, ws.v);
    }
    if (!condition_component(m, ws, k, D)) return false;
    if (input_decoupled) decoupled_time_marginal(m, ws, k);
  }
  ws.comp.valid = true;
  return true;
}
#endif

}  // namespace rt

/// Generic evaluation: the GMR mean (D-1 outputs, quaternion blocks
/// normalised) of a model for task frames (A_j, b_j), j < P, at input t.
/// A may be any invertible matrix. product_then_gmr transforms each
/// component with A (precision A^-T Lambda A^-1, information vector
/// A^-T Lambda A^-1 (A mu + b)); gmr_then_product regresses in each frame on
/// the frame-local input (t - b_0) / A_00 and transforms the outputs with
/// A[1:,1:], b[1:] (pbdlib-matlab v1.0; needs A_0c = A_c0 = 0). Returns
/// bad_argument for a singular or mis-sized A, non_finite_input for a
/// non-finite one, numerical_failure when a product is not SPD in working
/// precision. With frames that leave the input apart, an input outside the
/// trained range (Model::input_range mapped by frame 0's input row,
/// t = A_00 t' + b_0) is evaluated at the nearest end of it and returns
/// time_clamped (docs/runtime.md). After loading another model into m, call
/// ws.reset().
template <class S, int D_MAX, int K_MAX, int P_MAX>
inline Status evaluate(const Model<S, D_MAX, K_MAX, P_MAX>& m, GenericWorkspace<S, D_MAX, K_MAX, P_MAX>& ws,
                       const TaskFrame<S, D_MAX>* frames, S t_in, S* out) noexcept {
  if (!m.loaded()) return Status::no_model;
  if (frames == nullptr || out == nullptr) return Status::bad_argument;
  const int D = m.D, K = m.K, P = m.P, O = D - 1;
  const bool gmr_first = m.order == ReproductionOrder::gmr_then_product;
  if (ws.cache_order != m.order) {  // A^-1 and the transforms mean something else per order
    ws.reset();
    ws.cache_order = m.order;
  }
  for (int j = 0; j < P; ++j) {
    const TaskFrame<S, D_MAX>& f = frames[j];
    if (f.A.rows() != D || f.A.cols() != D || f.b.size() != D) return Status::bad_argument;
    S* A = ws.A[j];
    S* b = ws.b[j];
    // An unchanged frame equals its cached copy, which was finite (a NaN
    // equals nothing); f.A is column-major (Eigen's storage).
    if (ws.frame_valid[j] && rt::same_frame(D, A, b, f.A.data(), f.b.data())) continue;
    if (!f.A.allFinite() || !f.b.allFinite()) return Status::non_finite_input;
    ws.frame_valid[j] = false;
    ws.frame_transformed[j] = false;
    for (int r = 0; r < D; ++r) {
      b[r] = f.b[r];
      for (int c = 0; c < D; ++c) A[r * D + c] = f.A(r, c);
    }
    if (gmr_first) {
      // The input row and column must be decoupled from the outputs.
      for (int c = 1; c < D; ++c)
        if (A[c] != S(0) || A[c * D] != S(0)) return Status::bad_argument;
      if (!(A[0] != S(0))) return Status::bad_argument;
      if (!la::invert(A + D + 1, O, D, ws.Ainv[j], ws.G)) return Status::bad_argument;
    } else {
      if (!la::invert(A, D, D, ws.Ainv[j], ws.G)) return Status::bad_argument;
    }
    ws.frame_valid[j] = true;
  }
  // Time weights (docs/runtime.md): when every frame leaves the input apart
  // (A_0c = A_c0 = 0), the input is observed and each component's weight is
  // its marginal of the input in frame 0; otherwise the product's marginal.
  bool input_decoupled = true;
  for (int j = 0; j < P && input_decoupled; ++j) {
    const S* A = ws.A[j];
    input_decoupled = A[0] != S(0);
    for (int c = 1; c < D && input_decoupled; ++c) input_decoupled = A[c] == S(0) && A[c * D] == S(0);
  }
  // The trained range in world units needs the same condition (a coupled
  // input has no range of its own): otherwise nothing is clamped.
  bool clamped = false;
  const S t = clamp_input(
      t_in, input_decoupled ? map_input_range(m.input_range, ws.A[0][0], ws.b[0][0]) : InputRange<S>{}, clamped);
  if (!gmr_first) {
    if (!rt::conditioned_products(m, ws, input_decoupled)) return Status::numerical_failure;
    rt::gaussian_time_weights(K, ws.comp_mu_t, ws.comp_lw0, ws.comp_inv_stt, t, ws.w, m.log_weight_floor);
    rt::mean_from_components(K, O, ws.comp, t, ws.w, out);
  } else {
    const int np = la::packed_size(O);
    for (int i = 0; i < np; ++i) ws.M[i] = S(0);
    for (int i = 0; i < O; ++i) ws.v[i] = S(0);
    for (int j = 0; j < P; ++j) {
      const S* A = ws.A[j];
      const S tj = (t - ws.b[j][0]) / A[0];  // frame-local input
      rt::time_weights(m, j, tj, ws.gmr.w);
      rt::gmr_in_frame<0>(m, ws.gmr, j, tj);
      if (!la::cholesky<0>(ws.gmr.X, O, ws.inv_diag)) return Status::numerical_failure;
      // Precision of the frame's Gaussian in the world: A_o^-T X^-1 A_o^-1 =
      // W^T W with W = L^-1 A_o^-1; information vector W^T W (A_o m + b_o).
      for (int i = 0; i < O * O; ++i) ws.G[i] = ws.Ainv[j][i];
      la::forward_rows(ws.gmr.X, ws.inv_diag, O, ws.G, O, O);
      la::gram_rows(ws.G, ws.G, O, O, O, ws.lt);
      S* mj = j == 0 ? ws.m0 : ws.y;
      rt::affine_rows(A, ws.b[j], D, 1, ws.gmr.m, mj);
      la::sym_mv(ws.lt, O, mj, ws.e);
      // Hemisphere rule on the transformed outputs of the quaternion blocks.
      const bool flip = j > 0 && m.Q > 0 && rt::hemisphere_signs(m, 1, O, ws.m0, mj, ws.x);
      rt::add_signed(O, ws.lt, ws.e, flip, ws.x, ws.M, ws.v);
    }
    if (!la::cholesky<0>(ws.M, O, ws.inv_diag)) return Status::numerical_failure;
    for (int i = 0; i < O; ++i) out[i] = ws.v[i];
    la::solve<0>(ws.M, ws.inv_diag, O, out);
  }
  if (!rt::normalise_quaternion_blocks(m, out)) return Status::numerical_failure;
  return clamped ? Status::time_clamped : Status::ok;
}

}  // namespace bipose
