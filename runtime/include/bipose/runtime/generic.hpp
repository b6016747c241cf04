// The generic reproduction path (docs/runtime.md "Generic models"): any
// D <= D_MAX, any P <= P_MAX frames with a dense invertible A, both orders,
// on the kernel layer (core/linalg.hpp). A^-1 is computed only when a frame
// changes (exact comparison with the cached copy); with product_then_gmr the
// frame's transformed precisions are cached with it, so a tick transforms
// only the frames that moved.
#pragma once

#include <cmath>

#include "bipose/core/gmr.hpp"
#include "bipose/core/linalg.hpp"
#include "bipose/core/quaternion.hpp"
#include "bipose/runtime/model.hpp"
#include "bipose/runtime/regression_steps.hpp"
#include "bipose/runtime/types.hpp"
#include "bipose/runtime/workspace.hpp"

namespace bipose {
namespace rt {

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
  for (int q = 0; q < m.Q; ++q) {
    const int o = m.quat_start[q] - shift;
    if (m.quat_start[q] == 0 || o < 0 || o + 4 > n) continue;
    if (!opposite_hemisphere(tm + o, m0 + o)) continue;
    for (int c = 0; c < 4; ++c) sg[o + c] = S(-1);
    any = true;
  }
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
  ws.comp_lw0[k] = m.log_prior[k] - S(0.5) * (kLog2Pi<S> - std::log(schur));
  return true;
}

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
    if (!f.A.allFinite() || !f.b.allFinite()) return Status::non_finite_input;
    S* A = ws.A[j];
    S* b = ws.b[j];
    bool same = ws.frame_valid[j];
    for (int r = 0; r < D && same; ++r) {
      same = b[r] == f.b[r];
      for (int c = 0; c < D && same; ++c) same = A[r * D + c] == f.A(r, c);
    }
    if (same) continue;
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
    bool retransformed = false;
    for (int j = 0; j < P; ++j) {
      if (ws.frame_transformed[j]) continue;
      for (int k = 0; k < K; ++k) {
        la::congruence_t(m.mat[j][k].data(), ws.Ainv[j], D, D, ws.G, ws.lam[j][k]);  // A^-T Lambda A^-1
        rt::affine_rows(ws.A[j], ws.b[j], D, 0, m.mu[j][k], ws.mean[j][k]);         // A mu + b
        la::sym_mv(ws.lam[j][k], D, ws.mean[j][k], ws.eta[j][k]);
      }
      ws.frame_transformed[j] = true;
      retransformed = true;
    }
    if (retransformed || !ws.comp.valid) {
      ws.comp.valid = false;
      const int np = la::packed_size(D);
      for (int k = 0; k < K; ++k) {
        for (int i = 0; i < np; ++i) ws.M[i] = S(0);
        for (int i = 0; i < D; ++i) ws.v[i] = S(0);
        for (int j = 0; j < P; ++j) {
          // Hemisphere rule on the transformed means of the quaternion blocks.
          const bool flip = j > 0 && m.Q > 0 && rt::hemisphere_signs(m, 0, D, ws.mean[0][k], ws.mean[j][k], ws.x);
          rt::add_signed(D, ws.lam[j][k], ws.eta[j][k], flip, ws.x, ws.M, ws.v);
        }
        if (!rt::condition_component(m, ws, k, D)) return Status::numerical_failure;
        if (input_decoupled) {  // time weights: frame 0's marginal of the input, in world units
          const S a00 = ws.A[0][0];
          ws.comp_mu_t[k] = a00 * m.mu[0][k][0] + ws.b[0][0];
          ws.comp_inv_stt[k] = m.inv_stt[0][k] / (a00 * a00);
          ws.comp_lw0[k] = m.lw0[0][k] - std::log(std::fabs(a00));
        }
      }
      ws.comp.valid = true;
    }
    rt::gaussian_time_weights(K, ws.comp_mu_t, ws.comp_lw0, ws.comp_inv_stt, t, ws.w);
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
