// Bimanual gmr-then-product (docs/runtime.md "What happens when", step 3), P <= 2:
// GMR on t within each frame (mean m_j, covariance X_j), then the product in
// covariance form with no inverse at all:
//   P = 1: mu = A_0 m_0 + b_0;
//   P = 2: mu = mu_0 + S_0 (S_0 + S_1)^-1 (mu_1 - mu_0), S_j = A_j X_j A_j^T.
// A_0 is block-orthogonal, so the product is formed in frame 0's
// coordinates: S_0 + S_1 = A_0 (X_0 + C X_1 C^T) A_0^T with C = A_0^T A_1,
// and mu = mu_0 + A_0 X_0 (X_0 + C X_1 C^T)^-1 A_0^T (mu_1 - mu_0): one block
// congruence per tick instead of one per frame (bimanual_kernels.hpp), one
// Cholesky. Called by regress_bimanual (evaluate.hpp).
//
// The tick's steps, in order: per frame the time weights (time_weights.hpp),
// GMR within the frame (gmr.hpp), the frame's transform A m + b
// (frame_blocks.hpp) and, for frame 1, the hemisphere rule (hemisphere.hpp)
// and the congruence X_0 + C X_1 C^T (bimanual_kernels.hpp); then the
// product's solve, and with cov its covariance blocks (covariance.hpp).
#pragma once

#include "bipose/core/frames.hpp"
#include "bipose/core/linalg.hpp"
#include "bipose/runtime/bimanual_kernels.hpp"
#include "bipose/runtime/covariance.hpp"
#include "bipose/runtime/frame_blocks.hpp"
#include "bipose/runtime/gmr.hpp"
#include "bipose/runtime/hemisphere.hpp"
#include "bipose/runtime/model.hpp"
#include "bipose/runtime/time_weights.hpp"
#include "bipose/runtime/workspace.hpp"

namespace bipose {
namespace rt {

/// The 14 raw outputs (quaternion blocks not yet normalised) into out; with
/// cov the product's covariance blocks. False when S_0 + S_1 is not SPD in S.
template <class S, int D_MAX, int K_MAX, int P_MAX, class Cov>
inline bool regress_gmr_then_product(const Model<S, D_MAX, K_MAX, P_MAX>& m, BimanualGmrFirstState<S, K_MAX>& st,
                                     S t, const BimanualFrameBlocks<S>& partner, const BimanualFrameBlocks<S>& obj,
                                     S* out, Cov cov) noexcept {
  constexpr int O = bimanual::D - 1;
  // The product's factorisation runs once per tick: unrolled it saves ~3k
  // instructions on x86-64, but costs ~8 KB of code, so a size-optimised
  // build (-Os, the Cortex-M images) takes the run-time loops.
#if defined(__OPTIMIZE_SIZE__)
  constexpr int kOnceNC = 0;
#else
  constexpr int kOnceNC = O;
#endif
  const int P = m.P;
  // Hemisphere rule (docs/runtime.md "Hemispheres"): frame 1's output
  // quaternion blocks are negated where they lie opposite to frame 0's.
  const BimanualFrameBlocks<S>* f0 = m.kind[0] == FrameKind::partner ? &partner : &obj;
  S* X0 = st.X0;
  // Per frame: weights, GMR, transform; frame 1 against frame 0.
  for (int j = 0; j < P; ++j) {
    const BimanualFrameBlocks<S>* f = m.kind[j] == FrameKind::partner ? &partner : &obj;
    // The frames of a trained bimanual model share t's marginal (the time
    // block of every A is 1): then frame 0's weights serve every frame.
    if (j == 0 || !m.time_marginal_shared) time_weights(m, j, t, st.gmr.w);
    gmr_in_frame<O>(m, st.gmr, j, t, j == 0 ? X0 : st.gmr.X);
    S* mw = st.mean[j];
    block_affine<O, 0>(*f, st.gmr.m, mw);
    if (j == 0) continue;
    constexpr int qL = bimanual::kLeftQuat - 1, qR = bimanual::kRightQuat - 1;
    const int flips = hemisphere_flips(mw + qL, mw + qR, st.mean[0] + qL, st.mean[0] + qR);
    negate_quaternion_outputs(flips, mw);
    BimanualFrameBlocks<S> c;  // C = A_0^T A_1, A_1 with its negated blocks
    c.relative(*f0, *f, flips);
    packed_block_congruence_acc<0>(c.rotations(), st.gmr.X, X0, st.sum);  // X_0 + C X_1 C^T
  }
  // The product: mu = mu_0 + A_0 X_0 (X_0 + C X_1 C^T)^-1 A_0^T (mu_1 - mu_0).
  for (int i = 0; i < O; ++i) out[i] = st.mean[0][i];
  if (P == 2) {
    if (!la::cholesky<kOnceNC>(st.sum, O, st.inv_diag)) return false;
    for (int i = 0; i < O; ++i) st.y[i] = st.mean[1][i] - st.mean[0][i];
    block_rotate<true>(*f0, st.y, st.y);  // A_0^T (mu_1 - mu_0)
    la::solve<kOnceNC>(st.sum, st.inv_diag, O, st.y);
    S r[O];
    la::sym_mv(X0, O, st.y, r);
    block_rotate<false>(*f0, r, r);  // mu += A_0 X_0 y
    for (int i = 0; i < O; ++i) out[i] += r[i];
  }
  if constexpr (kWithCovariance<Cov>)
    if (cov != nullptr) {
      const S* rot[4] = {f0->Ra.data(), f0->Ea.data(), f0->Rb.data(), f0->Eb.data()};
      product_covariance_blocks(X0, P == 2 ? st.sum : nullptr, st.inv_diag, rot, *cov);
    }
  return true;
}

}  // namespace rt
}  // namespace bipose
