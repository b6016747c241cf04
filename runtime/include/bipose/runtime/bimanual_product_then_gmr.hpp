// Bimanual product-then-gmr (docs/runtime.md "What happens when", step 3): per
// component the product of the frames' transformed Gaussians in precision
// form (packed, core/linalg.hpp), conditioned on t, then GMR on t over the
// components. Called by regress_bimanual (evaluate.hpp) with the frames built
// from the aligned poses.
//
// With a partner and an object frame (P = 2) the product is formed in the
// object frame's coordinates x' = A_o^T x. A_o is block-orthogonal, so
//   A_o^T (A_o L_o A_o^T + A_p L_p A_p^T) A_o = L_o + C L_p C^T, C = A_o^T A_p,
// the information vector is L_o (mu_o + A_o^T b_o) + C L_p (mu_p + A_p^T b_p),
// and conditioning on t (whose block of A is 1) commutes with the rotation:
// y(t) = A_o y'(t), once for the mixture. One block congruence per component
// and tick, whether or not the object moved (the object's term is cached
// until it does). With the object frame alone (P = 1) the transformed
// product and its conditioning are cached until the object moves.
//
// The steps, in the order a tick takes them, one function each:
//   1. the object frame's terms, cached until the object moves;
//   2. the partner frame as the products take it;
//   3. the time weights (time_weights.hpp);
//   4. per component: (a) the hemisphere rule, (b) the product of the
//      frames, (c) its conditioning on t (bimanual_kernels.hpp);
//   5. GMR over the components (gmr.hpp), the mixture's covariance and the
//      map back to the world.
// The ticks come last: regress_product_then_gmr_scalar calls the steps by
// name; regress_product_then_gmr_lanes (x86-64, W components at once) takes
// the same steps, numbered alike, on the lanes' kernels and rotation blocks
// (LaneRotations, lane_quaternion_means beside their one-component twins),
// written out in the tick (as separate functions they cost the host build
// up to 0.6% more instructions per tick), and ends in the same last step.
#pragma once

#include <cstddef>

#include "bipose/core/frames.hpp"
#include "bipose/core/linalg.hpp"
#include "bipose/core/mixture.hpp"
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

// --- 1. The object frame's terms, until the object moves ---------------------

/// The object frame's part of every component's product, kept in st until
/// the object pose changes (the ticks compare it exactly; comp is then
/// stale). rel: in the object frame's own coordinates, Lambda_o as the model
/// has it and eta_o = Lambda_o (mu_o + A_o^T b_o); otherwise the sum over
/// the object frames of A L A^T and their information vectors.
template <class S, int D_MAX, int K_MAX, int P_MAX>
BIPOSE_ALWAYS_INLINE void object_frame_terms(const Model<S, D_MAX, K_MAX, P_MAX>& m, BimanualProductState<S, K_MAX>& st,
                                             bool rel, int jo, const BimanualFrameBlocks<S>& obj,
                                             const Pose<S>& object) noexcept {
  constexpr int N = bimanual::D, kP = la::packed_size(N);
  const int K = m.K, P = m.P;
  Vec3<S> ua, ub;
  obj.local_offsets(ua, ub);
  if (rel) {
    BimanualFrameBlocks<S> own;  // the object frame in its own coordinates
    own.set_identity();
    const BlockRotations<S> own_b = own.rotations();
    for (int k = 0; k < K; ++k) {
      for (int i = 0; i < N; ++i) st.static_eta[k][i] = S(0);
      packed_block_information_acc(own_b, ua, ub, m.lam_mu[jo][k], m.mat[jo][k].data(), st.static_eta[k]);
    }
  } else {
    const BlockRotations<S> obj_b = obj.rotations();
    for (int k = 0; k < K; ++k) {
      for (int i = 0; i < kP; ++i) st.static_lam[k][i] = S(0);
      for (int i = 0; i < N; ++i) st.static_eta[k][i] = S(0);
      for (int j = 0; j < P; ++j) {
        if (m.kind[j] != FrameKind::object) continue;
        packed_block_congruence_acc<1>(obj_b, m.mat[j][k].data(), st.static_lam[k], st.static_lam[k]);
        packed_block_information_acc(obj_b, ua, ub, m.lam_mu[j][k], m.mat[j][k].data(), st.static_eta[k]);
      }
    }
  }
  st.static_valid = true;
  st.static_object = object;
  st.comp.valid = false;
}

// --- 2. The partner frame ------------------------------------------------------

/// The partner frame as the products take it: in the object frame's
/// coordinates (rel: C = A_o^T A_p) or the world's, and its offsets in its
/// own coordinates (u_a, u_b of the information kernels).
template <class S>
inline void partner_for_product(bool rel, const BimanualFrameBlocks<S>& partner, const BimanualFrameBlocks<S>& obj,
                                BimanualFrameBlocks<S>& pf, Vec3<S>& ua, Vec3<S>& ub) noexcept {
  if (rel)
    pf.relative(obj, partner, 0);
  else
    pf = partner;
  partner.local_offsets(ua, ub);
}

// --- 4a. Per component: the hemisphere rule -----------------------------------

/// The hemisphere rule (docs/runtime.md "Hemispheres") for component k: the
/// partner frame's quaternion blocks are negated where its prediction lies
/// opposite to the object frame's, compared in the object frame's
/// coordinates (dot products are invariant under A_o), where the object's
/// prediction is its own mean. pf and partner_b follow: cur_flips are the
/// blocks pf has negated, toggled when the flips change (negation is exact).
/// Returns the component's flips (0 unless rel). When the partner is frame 0
/// (the reference), the rule negates the object frame instead: the same
/// product with the component's output quaternion negated (the caller's).
template <class S, int D_MAX, int K_MAX, int P_MAX>
BIPOSE_ALWAYS_INLINE int partner_hemisphere(const Model<S, D_MAX, K_MAX, P_MAX>& m, int k, bool rel, int jp, int jo,
                                            BimanualFrameBlocks<S>& pf, BlockRotations<S>& partner_b,
                                            int& cur_flips) noexcept {
  int flips = 0;
  if (rel) {
    Quat<S> qp[2];  // the unflipped frame's predictions
    transformed_quaternion_means(pf, m.mu[jp][k], qp);
    if (cur_flips & 1) qp[0] = -qp[0];
    if (cur_flips & 2) qp[1] = -qp[1];
    const S* mo = m.mu[jo][k];
    flips = hemisphere_flips(qp[0].data(), qp[1].data(), mo + bimanual::kLeftQuat, mo + bimanual::kRightQuat);
  }
  if (flips != cur_flips) {
    pf.negate_quaternion_blocks(flips ^ cur_flips);
    partner_b = pf.rotations();
    cur_flips = flips;
  }
  return flips;
}

// --- 4b. Per component: the product of the frames -----------------------------

/// st.lam, st.eta = the product of component k in precision form: the object
/// frame's precision (rel) or the cached object-frame sum, plus each partner
/// frame's C L C^T; the first congruence reads the base directly (no copy),
/// later ones add.
template <class S, int D_MAX, int K_MAX, int P_MAX>
BIPOSE_ALWAYS_INLINE void partner_product(const Model<S, D_MAX, K_MAX, P_MAX>& m, BimanualProductState<S, K_MAX>& st,
                                          int k, bool rel, int jo, const BlockRotations<S>& partner_b,
                                          const Vec3<S>& ua, const Vec3<S>& ub) noexcept {
  constexpr int N = bimanual::D, kP = la::packed_size(N);
  const S* base = rel ? m.mat[jo][k].data() : st.static_lam[k];
  for (int i = 0; i < N; ++i) st.eta[i] = st.static_eta[k][i];
  for (int j = 0; j < m.P; ++j) {
    if (m.kind[j] != FrameKind::partner) continue;
    packed_block_congruence_acc<1>(partner_b, m.mat[j][k].data(), base, st.lam);
    packed_block_information_acc(partner_b, ua, ub, m.lam_mu[j][k], m.mat[j][k].data(), st.eta);
    base = st.lam;
  }
  if (base != st.lam)
    for (int i = 0; i < kP; ++i) st.lam[i] = base[i];
}

// --- 5. After GMR: the mixture's covariance, back to the world -----------------

/// The mixture formed in the object frame's coordinates, mapped to the
/// world: the 14 outputs (out = A_o out) and, with cov, the covariance blocks
/// this tick formed. The components' blocks (cov->comp) stay in the object
/// frame's coordinates, which a rigid motion of the whole scene leaves as
/// they are (the staged policy reuses them).
template <class S, class Cov>
inline void object_to_world(const BimanualFrameBlocks<S>& obj, S* out, Cov cov) noexcept {
  block_rotate<false>(obj, out, out);
  if constexpr (kWithCovariance<Cov>)
    if (cov != nullptr) {
      const S* rot[4] = {obj.Ra.data(), obj.Ea.data(), obj.Rb.data(), obj.Eb.data()};
      rotate_arm_blocks(rot, *cov);
    }
}

/// The last step of both ticks, after the GMR mean of the K components is in
/// out: with cov (want_cov) the mixture's covariance blocks, and, when the
/// products were formed in the object frame's coordinates (rel), the outputs
/// and blocks in the world's.
template <class S, int D_MAX, int K_MAX, int P_MAX, class Cov>
BIPOSE_ALWAYS_INLINE void mixture_to_world(const Model<S, D_MAX, K_MAX, P_MAX>& m, int K,
                                           const BimanualProductState<S, K_MAX>& st, S t, bool rel,
                                           const BimanualFrameBlocks<S>& obj, bool want_cov, S* out, Cov cov) noexcept {
  const ComponentProducts<S, bimanual::D, K_MAX>& comp = st.comp;
  if constexpr (kWithCovariance<Cov>)
    if (want_cov)
      mixture_covariance_blocks(K, st.w, comp.a[0], std::size_t(bimanual::D), comp.g[0], comp.valid, t, out, m.reg,
                                *cov);
  if (rel) object_to_world(obj, out, cov);
}

// --- The ticks ---------------------------------------------------------------

/// regress_product_then_gmr one component at a time (Cortex-M, and
/// builds without the lanes).
template <class S, int D_MAX, int K_MAX, int P_MAX, class Cov>
inline bool regress_product_then_gmr_scalar(const Model<S, D_MAX, K_MAX, P_MAX>& m,
                                            BimanualProductState<S, K_MAX>& st, S t,
                                            const BimanualFrameBlocks<S>& partner, const BimanualFrameBlocks<S>& obj,
                                            const Pose<S>& object, S* out, Cov cov) noexcept {
  constexpr bool kCov = kWithCovariance<Cov>;
  bool want_cov = false;  // a covariance workspace was passed
  if constexpr (kCov) want_cov = cov != nullptr;
  constexpr int N = bimanual::D, O = N - 1;
  const int K = m.K;
  const FirstFrames ff = first_frames(m);
  const int jp = ff.partner, jo = ff.object;
  const bool has_partner = jp >= 0;
  // With a partner and an object frame (P = 2) the products, and the
  // mixture, are formed in the object frame's coordinates (file comment):
  // Lambda_o + C Lambda_p C^T.
  const bool rel = has_partner && jo >= 0;
  ComponentProducts<S, N, K_MAX>& comp = st.comp;
  // 1.
  const bool same_object = st.static_valid && st.static_object.p == object.p && st.static_object.q == object.q;
  if (!same_object) object_frame_terms(m, st, rel, jo, obj, object);
  // 3. Time weights (docs/runtime.md "Time weights"): t is observed, so the
  // weight of component k is its marginal of t (frame 0's; the frames of a
  // bimanual model share t), not the product's, which would also weigh how
  // well the frames' outputs agree. Known first: with a partner frame a
  // component that weighs 0 is not formed and every reader of comp skips it.
  // Nor are its covariance blocks refreshed: they are unused until its weight
  // returns, and then refreshed on the first tick that forms it
  // (CovarianceWorkspace::unformed), whatever the staged policy's turn.
  time_weights(m, 0, t, st.w);
  const bool every = m.forms_every_component();
  // The covariance needs every component's factor: with cov the cached
  // components (no partner frame) are rebuilt.
  if (has_partner || !comp.valid || want_cov) {
    // With a partner frame every component changes every tick: condition it
    // at this t at once (one forward and one back substitution).
    // Without one, the products are cached as y_k(t) = a_k - g_k t.
    comp.valid = false;
    ConditionedComponent<S> cc;
    // 2. The partner frame (rel: in the object frame's coordinates) as the
    // current component needs it (cur_flips: its negated quaternion blocks).
    BimanualFrameBlocks<S> pf;
    Vec3<S> ua, ub;
    partner_for_product(rel, partner, obj, pf, ua, ub);
    BlockRotations<S> partner_b = pf.rotations();
    int cur_flips = 0;
    for (int k = 0; k < K; ++k) {
      if (has_partner && !formed(st.w[k]) && !every) {
        if constexpr (kCov)
          if (want_cov) cov->unformed[k] = true;
        continue;
      }
      // 4a, 4b.
      const int flips = partner_hemisphere(m, k, rel, jp, jo, pf, partner_b, cur_flips);
      partner_product(m, st, k, rel, jo, partner_b, ua, ub);
      // 4c. Conditioning on t: y_k(t), or a_k and g_k (cached).
      S* a = comp.a[k];
      if (has_partner) {
        if (!packed_condition_at_time(st.lam, st.eta, t, cc, a)) return false;
      } else if (!packed_condition_on_time(st.lam, st.eta, cc)) {
        return false;
      }
      if constexpr (kCov)
        if (want_cov && cov->refreshes(k)) {
          conditional_covariance_blocks(st.lam, cc.inv_diag, cov->Z, cov->comp[k]);
          cov->unformed[k] = false;
        }
      if (has_partner) {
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
  // 5.
  mean_from_components(K, O, comp, t, st.w, out);
  mixture_to_world(m, K, st, t, rel, obj, want_cov, out, cov);
  return true;
}

#if BIPOSE_RT_SOA
/// regress_product_then_gmr for D_MAX = 15 with W components at a time
/// (structure of arrays): the same products, factorisations and solves as
/// one component in scalar code, on la::Lanes, from Model::lane_mat. The
/// time weights are computed one by one; with a partner frame the GMR mean
/// is summed on the lanes, otherwise (cached products) and for the
/// covariance the components are read one by one, as in the scalar path.
template <class S, int K_MAX, int P_MAX, class Cov>
inline bool regress_product_then_gmr_lanes(const Model<S, bimanual::D, K_MAX, P_MAX>& m,
                                           BimanualProductState<S, K_MAX>& st, S t,
                                           const BimanualFrameBlocks<S>& partner, const BimanualFrameBlocks<S>& obj,
                                           const Pose<S>& object, S* out, Cov cov) noexcept {
  using L = la::Lanes<S>;
  constexpr int W = L::W;
  constexpr bool kCov = kWithCovariance<Cov>;
  bool want_cov = false;
  if constexpr (kCov) want_cov = cov != nullptr;
  constexpr int N = bimanual::D, O = N - 1, kP = la::packed_size(N);
  const int K = m.K, P = m.P, G = la::lane_groups<S>(K);
  const FirstFrames ff = first_frames(m);  // as in regress_product_then_gmr_scalar
  const int jp = ff.partner, jo = ff.object;
  const bool has_partner = jp >= 0;
  const bool rel = has_partner && jo >= 0;  // in the object frame's coordinates
  ComponentProducts<S, N, K_MAX>& comp = st.comp;
  // 1.
  const bool same_object = st.static_valid && st.static_object.p == object.p && st.static_object.q == object.q;
  if (!same_object) {
    LaneRotations<S> ob(st.lane_rot[0]);
    Vec3<S> ua, ub;
    obj.local_offsets(ua, ub);
    if (rel) {
      BimanualFrameBlocks<S> own;  // the object frame in its own coordinates
      own.set_identity();
      ob.fill(own);
      for (int g = 0; g < G; ++g) {
        for (int i = 0; i < N; ++i) st.lane_static_eta[g][i] = L(S(0));
        lanes_block_information_acc(ob.B, ua, ub, m.lane_lam_mu[jo][g], m.lane_mat[jo][g], st.lane_static_eta[g]);
      }
    } else {
      ob.fill(obj);
      for (int g = 0; g < G; ++g) {
        for (int i = 0; i < kP; ++i) st.lane_static_lam[g][i] = L(S(0));
        for (int i = 0; i < N; ++i) st.lane_static_eta[g][i] = L(S(0));
        for (int j = 0; j < P; ++j) {
          if (m.kind[j] != FrameKind::object) continue;
          lanes_block_congruence_acc(ob.B, m.lane_mat[j][g], st.lane_static_lam[g], st.lane_static_lam[g]);
          lanes_block_information_acc(ob.B, ua, ub, m.lane_lam_mu[j][g], m.lane_mat[j][g], st.lane_static_eta[g]);
        }
      }
    }
    st.static_valid = true;
    st.static_object = object;
    comp.valid = false;
  }
  // With a partner frame the GMR mean runs on the lanes too, y(t) = sum_k
  // w_k y_k(t), with or without the covariance (so asking for it changes no
  // output bit); the covariance also reads the components one by one.
  const bool lane_gmr = has_partner;
  // 3.
  time_weights(m, 0, t, st.w);  // first: see regress_product_then_gmr_scalar
  const bool every = m.forms_every_component();
  bool group_formed[BimanualProductState<S, K_MAX>::uG];  // group g formed this tick (lane_gmr reads it)
  if (has_partner || !comp.valid || want_cov) {
    comp.valid = false;
    // 2.
    BimanualFrameBlocks<S> pf;
    Vec3<S> ua, ub;
    partner_for_product(rel, partner, obj, pf, ua, ub);
    LaneRotations<S> plain(st.lane_rot[0]), flipped(st.lane_rot[1]);
    plain.fill(pf);
    for (int g = 0; g < G; ++g) {
      group_formed[g] = true;
      if (has_partner && !every) {  // a group is formed when one of its components is
        bool weighs = false;
        for (int w = 0; w < W && g * W + w < K; ++w) weighs = weighs || formed(st.w[g * W + w]);
        group_formed[g] = weighs;
        if (!weighs) {
          if constexpr (kCov)
            if (want_cov)
              for (int w = 0; w < W && g * W + w < K; ++w) cov->unformed[g * W + w] = true;
          continue;
        }
      }
      // 4a.
      int flips[unsigned(W)] = {};
      int any = 0;
      if (rel) {  // hemisphere_flips, lane by lane, against the object's own means
        L qp[8];
        lane_quaternion_means(plain, m.lane_quat_mu[jp][g], qp);
        const L* qo = m.lane_quat_mu[jo][g];
        const L dl = qp[0] * qo[0] + qp[1] * qo[1] + qp[2] * qo[2] + qp[3] * qo[3];
        const L dr = qp[4] * qo[4] + qp[5] * qo[5] + qp[6] * qo[6] + qp[7] * qo[7];
        for (int w = 0; w < W; ++w) {
          flips[w] = (dl[w] < S(0) ? 1 : 0) | (dr[w] < S(0) ? 2 : 0);
          any |= flips[w];
        }
      }
      const L* const* B = plain.B;
      if (any != 0) {
        flipped.flip(plain, flips);
        B = flipped.B;
      }
      // 4b.
      const L* base = rel ? m.lane_mat[jo][g] : st.lane_static_lam[g];
      for (int i = 0; i < N; ++i) st.lane_eta[i] = st.lane_static_eta[g][i];
      for (int j = 0; j < P; ++j) {
        if (m.kind[j] != FrameKind::partner) continue;
        lanes_block_congruence_acc(B, m.lane_mat[j][g], base, st.lane_lam);
        lanes_block_information_acc(B, ua, ub, m.lane_lam_mu[j][g], m.lane_mat[j][g], st.lane_eta);
        base = st.lane_lam;
      }
      if (base != st.lane_lam)
        for (int i = 0; i < kP; ++i) st.lane_lam[i] = base[i];
      // 4c.
      ConditionedComponent<L> cc;
      L a[O], gt[O];
      if (has_partner) {
        if (!packed_condition_at_time(st.lane_lam, st.lane_eta, t, cc, a)) return false;
      } else {
        if (!packed_condition_on_time(st.lane_lam, st.lane_eta, cc)) return false;
        for (int i = 0; i < O; ++i) {
          a[i] = cc.v[i];
          gt[i] = cc.u[i];
        }
        packed_back_substitute(st.lane_lam, cc, gt);
      }
      packed_back_substitute(st.lane_lam, cc, a);
      if (has_partner && jp == 0 && any != 0)  // negate_quaternion_outputs, lane by lane
        for (int b = 0; b < 2; ++b) {
          L sign(S(1));
          for (int w = 0; w < W; ++w) sign.set(w, (flips[w] & (1 << b)) != 0 ? S(-1) : S(1));
          const int o = (b == 0 ? bimanual::kLeftQuat : bimanual::kRightQuat) - 1;
          for (int c = 0; c < 4; ++c) a[o + c] = a[o + c] * sign;
        }
      if (lane_gmr) {
        for (int i = 0; i < O; ++i) st.lane_a[g][i] = a[i];
        if (!want_cov) continue;
      }
      for (int w = 0; w < W && g * W + w < K; ++w) {
        const int k = g * W + w;
        for (int i = 0; i < O; ++i) comp.a[k][i] = a[i][w];
        if (!has_partner)
          for (int i = 0; i < O; ++i) comp.g[k][i] = gt[i][w];
        if constexpr (kCov)
          if (want_cov && cov->refreshes(k)) {
            S lam[kP], inv_diag[O];  // this lane's factor
            for (int i = 0; i < kP; ++i) lam[i] = st.lane_lam[i][w];
            for (int i = 0; i < O; ++i) inv_diag[i] = cc.inv_diag[i][w];
            conditional_covariance_blocks(lam, inv_diag, cov->Z, cov->comp[k]);
            cov->unformed[k] = false;
          }
      }
    }
    comp.valid = !has_partner;
  }
  // 5.
  if (lane_gmr) {
    L acc[O];
    for (int i = 0; i < O; ++i) acc[i] = L(S(0));
    for (int g = 0; g < G; ++g) {
      if (!group_formed[g]) continue;  // lane_a[g] is not this tick's; its components weigh 0
      L wg(S(0));                // the spare lanes weigh nothing
      for (int w = 0; w < W && g * W + w < K; ++w) wg.set(w, st.w[g * W + w]);
      for (int i = 0; i < O; ++i) acc[i] += wg * st.lane_a[g][i];
    }
    for (int i = 0; i < O; ++i) {
      S sum = acc[i][0];
      for (int w = 1; w < W; ++w) sum += acc[i][w];
      out[i] = sum;
    }
  } else {
    mean_from_components(K, O, comp, t, st.w, out);
  }
  mixture_to_world(m, K, st, t, rel, obj, want_cov, out, cov);
  return true;
}
#endif

/// The 14 raw outputs (quaternion blocks not yet normalised) into out; with
/// cov the per-component and mixture covariance blocks. False when a
/// product is not SPD in S.
template <class S, int D_MAX, int K_MAX, int P_MAX, class Cov>
inline bool regress_product_then_gmr(const Model<S, D_MAX, K_MAX, P_MAX>& m, BimanualProductState<S, K_MAX>& st,
                                     S t, const BimanualFrameBlocks<S>& partner, const BimanualFrameBlocks<S>& obj,
                                     const Pose<S>& object, S* out, Cov cov) noexcept {
#if BIPOSE_RT_SOA
  if constexpr (D_MAX == bimanual::D)
    return regress_product_then_gmr_lanes(m, st, t, partner, obj, object, out, cov);
  else
#endif
    return regress_product_then_gmr_scalar(m, st, t, partner, obj, object, out, cov);
}

}  // namespace rt
}  // namespace bipose
