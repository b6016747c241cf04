// Model: the read-only, load-time-precomputed form of a model file
// (docs/conventions.md "Runtime shape"). Parsed and validated once by load(); every
// array has compile-time capacity (D_MAX, K_MAX, P_MAX), nothing allocates.
// All arithmetic is in S (float or double); with S = float no double
// arithmetic is involved, so a single-precision FPU suffices.
#pragma once

#include <cstddef>
#include <cstdint>

#include "bipose/core/attractor.hpp"
#include "bipose/core/gaussian.hpp"
#include "bipose/core/gmr.hpp"
#include "bipose/core/model_file.hpp"
#include "bipose/core/linalg.hpp"
#include "bipose/runtime/types.hpp"

namespace bipose {

/// Members are public for zero-cost access from the evaluators; treat them as
/// read-only. Precomputed per frame j and component k (frame-local):
///  - product_then_gmr: precision Lambda = Sigma^-1 (D x D) in `mat`, Lambda mu in `lam_mu`;
///  - gmr_then_product: conditional covariance Sigma_yy - Sigma_yt Sigma_ty / Sigma_tt
///    ((D-1) x (D-1)) in `mat`, regression Sigma_yt / Sigma_tt in `gain_t`;
///  - `mat` is packed symmetric in the one convention of core/linalg.hpp;
///  - both: mu, log det Sigma, and the marginal of the input t:
///    log(pi_k) - 1/2 log(2 pi Sigma_tt) in `lw0`, 1 / Sigma_tt in `inv_stt`;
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
    Eigen::Matrix<S, D_MAX, D_MAX> sig;  // fixed storage
    S fac[uPacked], inv[uPacked], inv_diag[uD];
    const int O = D - 1;
    for (int j = 0; j < P; ++j)
      for (int k = 0; k < K; ++k) {
        for (int r = 0; r < D; ++r) {
          mu[j][k][r] = v.template mu_as<S>(j, k, r);
          for (int c = 0; c < D; ++c) sig(r, c) = v.template sigma_as<S>(j, k, r, c);
        }
        for (int r = 0; r < D; ++r)
          for (int c = 0; c <= r; ++c) fac[la::pidx(r, c)] = sig(r, c);
        if (!la::cholesky<0>(fac, D, inv_diag)) return Status::covariance_not_spd;
        logdet_sigma[j][k] = la::log_det(fac, D);
        // The component's marginal of the input (time), both orders: the GMR
        // weights of product_then_gmr come from it too (docs/runtime.md
        // "Time weights").
        const S stt = sig(0, 0);
        inv_stt[j][k] = S(1) / stt;
        lw0[j][k] = log_prior[k] - S(0.5) * (kLog2Pi<S> + std::log(stt));
        S* mat_jk = mat[j][k].data();
        if (ord == ReproductionOrder::product_then_gmr) {
          la::lower_inverse<0>(fac, inv_diag, D, inv);  // L^-1
          la::lower_gram(inv, D, mat_jk);             // Lambda = L^-T L^-1
          la::sym_mv(mat_jk, D, mu[j][k], lam_mu[j][k]);
        } else {
          for (int r = 0; r < O; ++r) gain_t[j][k][r] = sig(r + 1, 0) / stt;
          // Conditional covariance, packed (D-1) x (D-1).
          for (int r = 0; r < O; ++r)
            for (int c = 0; c <= r; ++c)
              mat_jk[la::pidx(r, c)] =
                  S(0.5) * (sig(r + 1, c + 1) + sig(c + 1, r + 1)) - sig(r + 1, 0) * sig(0, c + 1) / stt;
        }
      }
    // Trained range of the input, frame 0's (frame-local: a bimanual frame
    // leaves t as it is); past it the regression holds the end of the range.
    input_range = trained_input_range<S>(
        K, [&v](int k) { return v.template prior_as<S>(k); }, [this](int k) { return mu[0][k][0]; },
        [&v](int k) { return v.template sigma_as<S>(0, k, 0, 0); });
    is_loaded = true;
    return Status::ok;
  }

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
  S log_prior[uK] = {};
  S mu[uP][uK][uD] = {};
  S lam_mu[uP][uK][uD] = {};
  S gain_t[uP][uK][uD] = {};
  la::PackedSym<S, D_MAX> mat[uP][uK] = {};
  S logdet_sigma[uP][uK] = {};
  S lw0[uP][uK] = {};
  S inv_stt[uP][uK] = {};
  InputRange<S> input_range;  ///< trained_input_range of frame 0 (core/gmr.hpp)
};

}  // namespace bipose
