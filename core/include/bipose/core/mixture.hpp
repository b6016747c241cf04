// What GMR on the input needs besides the kernels of la:: (linalg.hpp): the
// normalisation of the mixture weights from their logarithms, with its floor,
// and the input (time) range the mixture was trained on. Plain scalars: the
// runtime, the model reader, the trainer's host reproduction and the tests
// share these, for float and double.
#pragma once

#include <cmath>
#include <limits>

namespace bipose {

/// The time weights' default floor relative to the largest weight: epsilon
/// of S. Below it the K - 1 smallest weights together move the mixture by
/// less than the rounding of its sum, and a tick need not form their
/// components (docs/runtime.md "Time weights").
template <typename S>
constexpr S kTimeWeightFloor = std::numeric_limits<S>::epsilon();

/// log kTimeWeightFloor, the form normalise_log_weights compares (the
/// runtime's default): epsilon = 2^(1 - digits), so log epsilon =
/// (1 - digits) ln 2, a constant expression.
template <typename S>
constexpr S kLogEpsilon = S(1 - std::numeric_limits<S>::digits) * S(0.69314718055994530941723212145818);

/// No floor: every weight is kept and every component formed.
template <typename S>
constexpr S kNoLogWeightFloor = -std::numeric_limits<S>::infinity();

/// A component is formed on a tick when its normalised time weight is not
/// zero: the floor sets the negligible weights to exactly 0 and every reader
/// skips their components. One rule for float weights and the fixed point's
/// Q30 weights (a NaN weight is formed: it propagates, it is not hidden).
template <typename W>
constexpr bool formed(W weight) noexcept {
  return weight != W(0);
}

/// Normalised mixture weights from log-weights, in place (log-sum-exp; one
/// reciprocal, then products: the runtime's per-tick form, host and runtime alike).
/// A weight below exp(log_floor) times the largest is set to exactly 0
/// (without its exp). The default floor is the runtime's, kLogEpsilon;
/// kNoLogWeightFloor keeps every weight.
template <typename S>
inline void normalise_log_weights(int K, S* logw, S log_floor = kLogEpsilon<S>) noexcept {
  S m = logw[0];
  for (int k = 1; k < K; ++k) m = logw[k] > m ? logw[k] : m;
  S sum = S(0);
  for (int k = 0; k < K; ++k) {
    const S d = logw[k] - m;
    logw[k] = d < log_floor ? S(0) : std::exp(d);
    sum += logw[k];
  }
  const S inv = S(1) / sum;
  for (int k = 0; k < K; ++k) logw[k] *= inv;
}

/// The input (time) range a mixture was trained on, [begin, end]
/// (docs/runtime.md "Past the trained time range").
template <typename S>
struct InputRange {
  S begin = -std::numeric_limits<S>::infinity();
  S end = std::numeric_limits<S>::infinity();
};

/// Trained range from the mixture's marginal of its input, sum_k pi_k
/// N(mu_k, var_k): mean m and variance v, range m -+ sqrt(3 v), the support of
/// the uniform distribution with those two moments. Every M-step gives the
/// mixture exactly the data's mean and variance of t (plus reg), and
/// demonstrations sampled at a fixed rate from 0 to T have t uniform on
/// [0, T]: the range is then [-dt/2, T + dt/2] to within reg. prior(k),
/// mean(k), var(k) read component k. A range that is not finite in S (absurd
/// models) is the whole line: nothing is clamped.
template <typename S, class Prior, class Mean, class Var>
inline InputRange<S> trained_input_range(int K, const Prior& prior, const Mean& mean, const Var& var) noexcept {
  S m = S(0);
  for (int k = 0; k < K; ++k) m += prior(k) * mean(k);
  S v = S(0);
  for (int k = 0; k < K; ++k) {
    const S d = mean(k) - m;
    v += prior(k) * (var(k) + d * d);
  }
  const S h = std::sqrt(S(3) * v);
  InputRange<S> r;
  if (std::isfinite(m - h) && std::isfinite(m + h)) {
    r.begin = m - h;
    r.end = m + h;
  }
  return r;
}

/// Frame-local range mapped to the world by the input row x = a00 x' + b0 of
/// a frame that leaves the input apart.
template <typename S>
inline InputRange<S> map_input_range(const InputRange<S>& local, S a00, S b0) noexcept {
  if (!std::isfinite(local.begin) || !std::isfinite(local.end)) return InputRange<S>{};
  const S x0 = a00 * local.begin + b0, x1 = a00 * local.end + b0;
  InputRange<S> r;
  if (std::isfinite(x0) && std::isfinite(x1)) {
    r.begin = x0 < x1 ? x0 : x1;
    r.end = x0 < x1 ? x1 : x0;
  }
  return r;
}

/// t clamped into the range (GMR holds the end of the range instead of
/// extrapolating linearly past it); `clamped` tells whether t moved.
template <typename S>
inline S clamp_input(S t, const InputRange<S>& r, bool& clamped) noexcept {
  clamped = t < r.begin || t > r.end;
  return t < r.begin ? r.begin : (t > r.end ? r.end : t);
}

}  // namespace bipose
