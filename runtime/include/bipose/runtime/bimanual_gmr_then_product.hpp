// Bimanual gmr-then-product (docs/runtime.md "Reproduction orders"), P <= 2:
// GMR on t within each frame, the result mapped to the world, then the
// product in covariance form with no inverse at all:
//   P = 1: mu = A m + b;  P = 2: mu = mu_0 + S_0 (S_0 + S_1)^-1 (mu_1 - mu_0),
// S_j = A_j X_j A_j^T (packed, the block congruence of bimanual_kernels.hpp),
// one Cholesky per tick. Called by regress_bimanual (evaluate.hpp).
#pragma once

#include "bipose/core/frames.hpp"
#include "bipose/core/linalg.hpp"
#include "bipose/runtime/bimanual_kernels.hpp"
#include "bipose/runtime/covariance.hpp"
#include "bipose/runtime/model.hpp"
#include "bipose/runtime/regression_steps.hpp"
#include "bipose/runtime/workspace.hpp"

namespace bipose {
namespace rt {

/// The 14 raw outputs (quaternion blocks not yet normalised) into out; with
/// cov the product's covariance blocks. False when S_0 + S_1 is not SPD in S.
template <class S, int D_MAX, int K_MAX, int P_MAX, class Cov>
inline bool regress_gmr_then_product(const Model<S, D_MAX, K_MAX, P_MAX>& m, BimanualGmrFirstState<S, K_MAX>& st,
                                     S t, const BimanualFrameBlocks<S>& partner, const BimanualFrameBlocks<S>& obj,
                                     S* out, Cov cov) noexcept {
  constexpr int O = bimanual::D - 1, kP = la::packed_size(O);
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
  BimanualFrameBlocks<S> flipped;
  for (int j = 0; j < P; ++j) {
    const BimanualFrameBlocks<S>* f = m.kind[j] == FrameKind::partner ? &partner : &obj;
    gmr_in_frame<O>(m, st.gmr, j, t);
    S* mw = st.mean[j];
    block_affine<O, 0>(*f, st.gmr.m, mw);
    constexpr int qL = bimanual::kLeftQuat - 1, qR = bimanual::kRightQuat - 1;
    const int flips = j == 0 ? 0 : hemisphere_flips(mw + qL, mw + qR, st.mean[0] + qL, st.mean[0] + qR);
    if (flips != 0) {
      flipped = *f;
      flipped.negate_quaternion_blocks(flips);
      f = &flipped;
      negate_quaternion_outputs(flips, mw);
    }
    S* Sj = st.cov[j];
    for (int i = 0; i < kP; ++i) Sj[i] = S(0);
    packed_block_congruence_acc<0>(f->rotations(), st.gmr.X, Sj, Sj);
  }
  for (int i = 0; i < O; ++i) out[i] = st.mean[0][i];
  if (P == 2) {
    for (int i = 0; i < kP; ++i) st.sum[i] = st.cov[0][i] + st.cov[1][i];
    if (!la::cholesky<kOnceNC>(st.sum, O, st.inv_diag)) return false;
    for (int i = 0; i < O; ++i) st.y[i] = st.mean[1][i] - st.mean[0][i];
    la::solve<kOnceNC>(st.sum, st.inv_diag, O, st.y);
    S r[O];
    la::sym_mv(st.cov[0], O, st.y, r);  // x += S_0 y
    for (int i = 0; i < O; ++i) out[i] += r[i];
  }
  if constexpr (kWithCovariance<Cov>)
    if (cov != nullptr) product_covariance_blocks(st.cov[0], P == 2 ? st.sum : nullptr, st.inv_diag, *cov);
  return true;
}

}  // namespace rt
}  // namespace bipose
