// The GMR weights of a tick (docs/runtime.md "Time weights"): t is observed,
// so component k weighs by its Gaussian marginal of t, normalised; weights
// below the floor are exactly 0 and the paths skip those components.
#pragma once

#include "bipose/core/mixture.hpp"
#include "bipose/runtime/model.hpp"

namespace bipose {
namespace rt {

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

}  // namespace rt
}  // namespace bipose
