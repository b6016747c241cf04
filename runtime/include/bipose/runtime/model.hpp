// Model: the read-only, load-time-precomputed form of a model file
// (docs/conventions.md "Runtime shape"). Parsed and validated once by load(); every
// array has compile-time capacity (D_MAX, K_MAX, P_MAX), nothing allocates.
// All arithmetic is in S (float or double); with S = float no double
// arithmetic is involved, so a single-precision FPU suffices.
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>

#include "bipose/core/attractor.hpp"
#include "bipose/core/frames.hpp"
#include "bipose/core/linalg.hpp"
#include "bipose/core/mixture.hpp"
#include "bipose/core/model_file.hpp"
#include "bipose/runtime/types.hpp"

namespace bipose {

namespace rt {

/// The load-time terms of component (j, k) of a file validated by read_model,
/// in S. Shared by Model::load and the fixed-point load (fixed/reproducer_q.hpp),
/// so that both precompute the same numbers from the same bytes.
///
/// The marginal of the input (time), both orders (the GMR weights of
/// product_then_gmr come from it too, docs/runtime.md "Time weights"):
/// 1 / Sigma_tt and log(pi_k) - 1/2 log(2 pi Sigma_tt).
template <class S>
inline void time_marginal(const ModelView& v, int j, int k, S log_prior, S& inv_stt, S& lw0) noexcept {
  const S stt = v.template sigma_as<S>(j, k, 0, 0);
  inv_stt = S(1) / stt;
  lw0 = log_prior - S(0.5) * (la::kLog2Pi<S> + std::log(stt));
}

/// GMR on the input (gmr_then_product): the regression Sigma_yt / Sigma_tt into
/// gain (D-1) and the conditional covariance Sigma_yy - Sigma_yt Sigma_ty / Sigma_tt,
/// packed (D-1) x (D-1) in core/linalg.hpp's convention, into cond.
template <class S>
inline void condition_on_time(const ModelView& v, int j, int k, S* gain, S* cond) noexcept {
  const int O = v.info.D - 1;
  auto sig = [&](int r, int c) noexcept { return v.template sigma_as<S>(j, k, r, c); };
  const S stt = sig(0, 0);
  for (int r = 0; r < O; ++r) gain[r] = sig(r + 1, 0) / stt;
  for (int r = 0; r < O; ++r)
    for (int c = 0; c <= r; ++c)
      cond[la::pidx(r, c)] = S(0.5) * (sig(r + 1, c + 1) + sig(c + 1, r + 1)) - sig(r + 1, 0) * sig(0, c + 1) / stt;
}

/// Trained range of the input, frame 0's (frame-local: a bimanual frame
/// leaves t as it is); past it the regression holds the end of the range.
template <class S>
inline InputRange<S> trained_time_range(const ModelView& v) noexcept {
  return trained_input_range<S>(
      v.info.K, [&v](int k) { return v.template prior_as<S>(k); }, [&v](int k) { return v.template mu_as<S>(0, k, 0); },
      [&v](int k) { return v.template sigma_as<S>(0, k, 0, 0); });
}

}  // namespace rt

/// Members are public for zero-cost access from the evaluators; treat them as
/// read-only. Precomputed per frame j and component k (frame-local):
///  - product_then_gmr: precision Lambda = Sigma^-1 (D x D) in `mat`, Lambda mu in `lam_mu`;
///  - gmr_then_product: conditional covariance Sigma_yy - Sigma_yt Sigma_ty / Sigma_tt
///    ((D-1) x (D-1)) in `mat`, regression Sigma_yt / Sigma_tt in `gain_t`;
///  - `mat` is packed symmetric in the one convention of core/linalg.hpp;
///  - both: mu, log det Sigma, and the marginal of the input t:
///    log(pi_k) - 1/2 log(2 pi Sigma_tt) in `lw0`, 1 / Sigma_tt in `inv_stt`, and
///    its mean (mu's first entry) again in `mu_t`, so that the time weights
///    read three arrays of one stride;
///  - the trained range of the input (frame 0, frame-local) in `input_range`.
template <class S, int D_MAX, int K_MAX, int P_MAX>
class Model {
  static_assert(D_MAX >= 2 && K_MAX >= 1 && P_MAX >= 1 && P_MAX <= kMaxFramesInFile, "capacities");

 public:
  static constexpr int kDMax = D_MAX, kKMax = K_MAX, kPMax = P_MAX;
  static constexpr int kPacked = la::packed_size(D_MAX);
  static constexpr std::size_t uD = std::size_t(D_MAX), uK = std::size_t(K_MAX), uP = std::size_t(P_MAX),
                               uPacked = std::size_t(kPacked);

  /// Validates the file (read_model with S arithmetic) and precomputes. On any
  /// failure the model is left unloaded and the reader's status is returned.
  Status load(const std::uint8_t* bytes, std::size_t size,
              ReproductionOrder ord = ReproductionOrder::product_then_gmr) noexcept {
    is_loaded = false;
    ModelView v;
    const Status st = read_model<D_MAX, K_MAX, P_MAX, S>(bytes, size, v);
    if (st != Status::ok) return st;
    return load(v, ord);
  }

  /// Precomputes from a file already validated by read_model (the view of
  /// its bytes, which must outlive this call only).
  Status load(const ModelView& v, ReproductionOrder ord = ReproductionOrder::product_then_gmr) noexcept {
    is_loaded = false;
    if (v.info.D > D_MAX || v.info.K > K_MAX || v.info.P > P_MAX) return Status::dims_exceed_capacity;
    info = v.info;
    order = ord;
    D = v.info.D;
    K = v.info.K;
    P = v.info.P;
    Q = v.info.Q;
    for (int j = 0; j < P; ++j) kind[j] = v.info.frame_kind[j];
    for (int q = 0; q < kMaxQuatBlocks; ++q) {
      quat_start[q] = v.info.quat_start[q];
      for (int c = 0; c < 4; ++c) quat_ref[q][c] = v.template quat_ref_as<S>(q, c);
    }
    for (int a = 0; a < 2; ++a) {
      for (int i = 0; i < 3; ++i) {
        gains[a].kp[i] = v.template gain_as<S>(a, 0, i);
        gains[a].kv[i] = v.template gain_as<S>(a, 1, i);
        gains[a].ko[i] = v.template gain_as<S>(a, 2, i);
        gains[a].kw[i] = v.template gain_as<S>(a, 3, i);
      }
    }
    reg = v.template reg_as<S>();
    for (int k = 0; k < K; ++k) log_prior[k] = std::log(v.template prior_as<S>(k));
    S fac[uPacked], inv[uPacked], inv_diag[uD];
    for (int j = 0; j < P; ++j)
      for (int k = 0; k < K; ++k) {
        for (int r = 0; r < D; ++r) {
          mu[j][k][r] = v.template mu_as<S>(j, k, r);
          for (int c = 0; c <= r; ++c) fac[la::pidx(r, c)] = v.template sigma_as<S>(j, k, r, c);
        }
        if (!la::cholesky<0>(fac, D, inv_diag)) return Status::covariance_not_spd;
        logdet_sigma[j][k] = la::log_det(fac, D);
        rt::time_marginal(v, j, k, log_prior[k], inv_stt[j][k], lw0[j][k]);
        mu_t[j][k] = mu[j][k][0];
        S* mat_jk = mat[j][k].data();
        if (ord == ReproductionOrder::product_then_gmr) {
          la::lower_inverse<0>(fac, inv_diag, D, inv);  // L^-1
          la::lower_gram(inv, D, mat_jk);             // Lambda = L^-T L^-1
          la::sym_mv(mat_jk, D, mu[j][k], lam_mu[j][k]);
        } else {
          rt::condition_on_time(v, j, k, gain_t[j][k], mat_jk);
        }
      }
    time_marginal_shared = true;
    for (int j = 1; j < P; ++j)
      for (int k = 0; k < K; ++k)
        time_marginal_shared = time_marginal_shared && mu_t[j][k] == mu_t[0][k] && lw0[j][k] == lw0[0][k] &&
                               inv_stt[j][k] == inv_stt[0][k];
    input_range = rt::trained_time_range<S>(v);
#if BIPOSE_RT_SOA
    if constexpr (kLanes)
      if (ord == ReproductionOrder::product_then_gmr && info.schema == Schema::bimanual) {
        constexpr int W = la::Lanes<S>::W;
        for (int j = 0; j < P; ++j)
          for (int g = 0; g < la::lane_groups<S>(K); ++g)
            for (int w = 0; w < W; ++w) {
              const int k = g * W + w < K ? g * W + w : K - 1;  // padding lanes repeat the last component
              for (int i = 0; i < kLanePacked; ++i) lane_mat[j][g][i].set(w, mat[j][k].v[i]);
              for (int i = 0; i < D; ++i) lane_lam_mu[j][g][i].set(w, lam_mu[j][k][i]);
              for (int c = 0; c < 4; ++c) {
                lane_quat_mu[j][g][c].set(w, mu[j][k][bimanual::kLeftQuat + c]);
                lane_quat_mu[j][g][4 + c].set(w, mu[j][k][bimanual::kRightQuat + c]);
              }
            }
      }
#endif
    is_loaded = true;
    return Status::ok;
  }

  /// Sets the time weights' floor relative to the largest weight, in
  /// [0, 1): 0 (or NaN) forms every component on every tick, which makes
  /// every tick cost the worst case (docs/runtime.md "Time weights").
  void set_time_weight_floor(S relative) noexcept {
    log_weight_floor = relative > S(0) ? std::log(relative) : kNoLogWeightFloor<S>;
  }

  /// With the floor at 0 every component is formed on every tick, even one
  /// whose weight underflows to 0.
  bool forms_every_component() const noexcept { return !(log_weight_floor > kNoLogWeightFloor<S>); }

  void unload() noexcept { is_loaded = false; }
  bool loaded() const noexcept { return is_loaded; }

  ModelInfo info;  ///< header as read (binary64 fields kept as stored bits)
  ReproductionOrder order = ReproductionOrder::product_then_gmr;
  bool is_loaded = false;
  int D = 0, K = 0, P = 0, Q = 0;
  FrameKind kind[uP] = {};
  int quat_start[kMaxQuatBlocks] = {};
  Quat<S> quat_ref[kMaxQuatBlocks];
  ArmGains<S> gains[2];  ///< 0 left, 1 right
  S reg = S(0);          ///< added to every per-frame GMR covariance (gmr_then_product)
  /// log of the time weights' floor relative to the largest (time_weights):
  /// by default epsilon, below which a component changes the mixture by less
  /// than its rounding and a tick does not form it. Kept across loads.
  S log_weight_floor = kLogEpsilon<S>;
  S log_prior[uK] = {};
  S mu[uP][uK][uD] = {};
  S lam_mu[uP][uK][uD] = {};
  S gain_t[uP][uK][uD] = {};
  la::PackedSym<S, D_MAX> mat[uP][uK] = {};
#if BIPOSE_RT_SOA
  /// Bimanual product_then_gmr: mat, lam_mu and mu's quaternion blocks (left
  /// then right) with the components side by side (lane w of group g holds
  /// component g W + w; the last group's spare lanes repeat component K - 1),
  /// for the structure-of-arrays tick.
  static constexpr bool kLanes = D_MAX == bimanual::D;
  static constexpr int kLaneGroups = kLanes ? la::lane_groups<S>(K_MAX) : 1, kLanePacked = kLanes ? kPacked : 1;
  la::Lanes<S> lane_mat[uP][std::size_t(kLaneGroups)][std::size_t(kLanePacked)];
  la::Lanes<S> lane_lam_mu[uP][std::size_t(kLaneGroups)][uD];
  la::Lanes<S> lane_quat_mu[uP][std::size_t(kLaneGroups)][8];
#endif
  S logdet_sigma[uP][uK] = {};
  S lw0[uP][uK] = {};
  S inv_stt[uP][uK] = {};
  S mu_t[uP][uK] = {};
  bool time_marginal_shared = false;  ///< every frame's (mu_t, lw0, inv_stt) is frame 0's, bit for bit
  InputRange<S> input_range;  ///< trained_input_range of frame 0 (core/mixture.hpp)
};

}  // namespace bipose
