// Bimanual product-then-gmr (docs/runtime.md "Reproduction orders"): per
// component the product of the frames' transformed Gaussians in precision
// form (packed, core/linalg.hpp), conditioned on t, then GMR on t over the
// components. The object frames' sum is cached until the object moves; the
// partner frame changes every tick. Called by regress_bimanual (evaluate.hpp)
// with the frames built from the aligned poses.
#pragma once

#include <cstddef>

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
/// cov the per-component and mixture covariance blocks. False when a
/// product is not SPD in S.
template <class S, int D_MAX, int K_MAX, int P_MAX, class Cov>
inline bool regress_product_then_gmr(const Model<S, D_MAX, K_MAX, P_MAX>& m, BimanualProductState<S, K_MAX>& st,
                                     S t, const BimanualFrameBlocks<S>& partner, const BimanualFrameBlocks<S>& obj,
                                     const Pose<S>& object, S* out, Cov cov) noexcept {
  constexpr bool kCov = kWithCovariance<Cov>;
  bool want_cov = false;  // a covariance workspace was passed
  if constexpr (kCov) want_cov = cov != nullptr;
  constexpr int N = bimanual::D, O = N - 1, kP = la::packed_size(N);
  const int K = m.K, P = m.P;
  // Hemisphere rule (docs/runtime.md "Hemispheres"): per component, the
  // partner frame's quaternion blocks are negated where its prediction lies
  // opposite to the object frame's; the object frame's predictions are
  // cached with its sum. When the partner is frame 0 (the reference), the
  // rule negates the object frame instead: the same product with the
  // component's output quaternion negated.
  int jp = -1, jo = -1;
  for (int j = 0; j < P; ++j) {
    if (m.kind[j] == FrameKind::partner && jp < 0) jp = j;
    if (m.kind[j] == FrameKind::object && jo < 0) jo = j;
  }
  const bool has_partner = jp >= 0;
  ComponentProducts<S, N, K_MAX>& comp = st.comp;
  const bool same_object = st.static_valid && st.static_object.p == object.p && st.static_object.q == object.q;
  if (!same_object) {
    const BlockRotations<S> obj_b = obj.rotations();
    for (int k = 0; k < K; ++k) {
      for (int i = 0; i < kP; ++i) st.static_lam[k][i] = S(0);
      for (int i = 0; i < N; ++i) st.static_eta[k][i] = S(0);
      for (int j = 0; j < P; ++j) {
        if (m.kind[j] != FrameKind::object) continue;
        packed_block_congruence_acc<1>(obj_b, m.mat[j][k].data(), st.static_lam[k], st.static_lam[k]);
        packed_block_information_acc(obj_b, obj.pa, obj.pb, m.lam_mu[j][k], m.mat[j][k].data(), st.static_eta[k]);
      }
      if (jo >= 0) transformed_quaternion_means(obj, m.mu[jo][k], st.static_q[k]);
    }
    st.static_valid = true;
    st.static_object = object;
    comp.valid = false;
  }
  // The covariance needs every component's factor: with cov the cached
  // components (no partner frame) are rebuilt.
  if (has_partner || !comp.valid || want_cov) {
    // With a partner frame every component changes every tick: condition it
    // and evaluate its mean at this t at once (one back substitution).
    // Without one, the products are cached as y_k(t) = a_k - g_k t.
    comp.valid = false;
    ConditionedComponent<S> cc;
    // The partner frame as the current component needs it (flips: the
    // negated quaternion blocks); rebuilt only when the flips change.
    BimanualFrameBlocks<S> pf = partner;
    BlockRotations<S> partner_b = pf.rotations();
    int cur_flips = 0;
    for (int k = 0; k < K; ++k) {
      int flips = 0;
      if (has_partner && jo >= 0) {
        Quat<S> qp[2];
        transformed_quaternion_means(partner, m.mu[jp][k], qp);
        flips = hemisphere_flips(qp[0].data(), qp[1].data(), st.static_q[k][0].data(), st.static_q[k][1].data());
      }
      if (flips != cur_flips) {
        pf = partner;
        pf.negate_quaternion_blocks(flips);
        partner_b = pf.rotations();
        cur_flips = flips;
      }
      // st.lam = cached object-frame sum + each partner frame's A L A^T: the
      // first congruence reads the cache directly (no copy), later ones add.
      const S* base = st.static_lam[k];
      for (int i = 0; i < N; ++i) st.eta[i] = st.static_eta[k][i];
      for (int j = 0; j < P; ++j) {
        if (m.kind[j] != FrameKind::partner) continue;
        packed_block_congruence_acc<1>(partner_b, m.mat[j][k].data(), base, st.lam);
        packed_block_information_acc(partner_b, pf.pa, pf.pb, m.lam_mu[j][k], m.mat[j][k].data(), st.eta);
        base = st.lam;
      }
      if (base != st.lam)
        for (int i = 0; i < kP; ++i) st.lam[i] = base[i];
      if (!packed_condition_on_time(st.lam, st.eta, cc)) return false;
      if constexpr (kCov)
        if (want_cov && cov->refreshes(k)) conditional_covariance_blocks(st.lam, cc.inv_diag, cov->Z, cov->comp[k]);
      // Time weights (docs/runtime.md): t is observed, so the weight of
      // component k is its marginal of t (frame 0's; the frames of a
      // bimanual model share t), not the product's, which would also weigh
      // how well the frames' outputs agree.
      comp.inv_stt[k] = m.inv_stt[0][k];
      comp.mu_t[k] = m.mu[0][k][0];
      comp.lw0[k] = m.lw0[0][k];
      S* a = comp.a[k];
      if (has_partner) {
        for (int i = 0; i < O; ++i) a[i] = cc.v[i] - cc.u[i] * t;
        packed_back_substitute(st.lam, cc, a);
        if (jp == 0) negate_quaternion_outputs(flips, a);
      } else {
        S* g = comp.g[k];
        for (int i = 0; i < O; ++i) {
          a[i] = cc.v[i];
          g[i] = cc.u[i];
        }
        packed_back_substitute(st.lam, cc, a);
        packed_back_substitute(st.lam, cc, g);
      }
    }
    comp.valid = !has_partner;
  }
  gmr_from_components(K, O, comp, t, st.w, out);
  if constexpr (kCov)
    if (want_cov)
      mixture_covariance_blocks(K, st.w, comp.a[0], std::size_t(N), comp.g[0], comp.valid, t, out, m.reg, *cov);
  return true;
}

}  // namespace rt
}  // namespace bipose
