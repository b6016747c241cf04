// PROTOTYPE, not part of the runtime yet: the GMR weight
// normalisation of core/gmr.hpp (normalise_log_weights: max-subtraction,
// exp, divide by the sum) in fixed point, for boards without an FPU.
// Freestanding: integer arithmetic only (int32/int64), no heap, no libm.
//
// Scaling (CMSIS-DSP style, per stage):
//   input   logw[k]  Q16.16 (int32), any value; INT32_MIN is "weight 0".
//   d_k   = logw[k] - max_j logw[j]       int64, Q16.16, d_k <= 0 (no overflow: 64 bits).
//   d_k   < -22 (nats)                    -> e_k = 0 (e^-22 = 2.8e-10 < 1 LSB of Q1.30).
//   y_k   = d_k * log2(e)                 Q2.30 constant, product >> 16 -> Q.30 in int64,
//                                         |y_k| <= 31.8 (fits 36 bits).
//   n_k   = round(y_k), f_k = y_k - n_k    n_k in [-32, 0], f_k in [-1/2, 1/2) in Q.30.
//   2^f_k                                 degree-6 Taylor polynomial of e^(f ln 2) in Q.30
//                                         (Horner, int64 products >> 30), value in
//                                         [0.707, 1.415), truncation error < 1.3e-7.
//   e_k   = 2^f_k >> -n_k (rounded)        Q1.30 in (0, 1]; the maximum gives exactly 2^30.
//   sum   = sum_k e_k                     Q.30 in uint64, in [1, K] (K <= 2^30).
//   inv   = 2^62 / sum                    1/sum in Q.32 (one 64-bit division per call).
//   w_k   = (e_k * inv) >> 46             Q16.16 in [0, 1]; e_k * inv < 2^63.
// Overflow: none possible for K <= 2^16 (all intermediates bounded above).
// Error (against double softmax of the same Q16.16 inputs, tests/fixed_point):
//   a few LSB of Q16.16 (2^-16 = 1.5e-5) per weight.
#pragma once

#include <climits>
#include <cstdint>

namespace bipose {
namespace fixq {

using q16 = std::int32_t;  ///< Q16.16
constexpr int kFrac = 16;
constexpr q16 kOne = q16(1) << kFrac;

/// e^(d) for d <= 0 given in Q16.16 (int64 so that max-subtracted
/// differences of any two Q16.16 values fit); result in Q1.30, (0, 2^30].
inline std::int64_t exp_neg_q30(std::int64_t d_q16) noexcept {
  constexpr std::int64_t kCut = -(std::int64_t(22) << kFrac);
  if (d_q16 <= kCut) return 0;
  if (d_q16 >= 0) return std::int64_t(1) << 30;
  constexpr std::int64_t kLog2e = 1549082005;  // log2(e) in Q.30 (1.4426950409 * 2^30)
  const std::int64_t y = (d_q16 * kLog2e) >> kFrac;  // Q.30 (arithmetic shift: GCC, C++20)
  const std::int64_t half = std::int64_t(1) << 29;
  const std::int64_t n = (y + half) >> 30;  // round to nearest (arithmetic shift = floor)
  const std::int64_t f = y - n * (std::int64_t(1) << 30);  // [-2^29, 2^29)
  // (ln 2)^i / i! in Q.30
  constexpr std::int64_t c[7] = {1073741824, 744261118, 257941248, 59597083, 10327387, 1431680, 165394};
  std::int64_t p = c[6];
  for (int i = 5; i >= 0; --i) p = c[i] + ((p * f) >> 30);
  const std::int64_t s = -n;  // 0..32
  if (s >= 32) return 0;
  if (s == 0) return p;
  return (p + (std::int64_t(1) << (s - 1))) >> s;
}

/// In place: logw[0..K) (Q16.16 log weights) -> normalised weights (Q16.16,
/// summing to 1 within K LSB). K >= 1. Returns false only for K < 1.
inline bool normalise_weights_q16(int K, q16* logw) noexcept {
  if (K < 1) return false;
  q16 mx = logw[0];
  for (int k = 1; k < K; ++k) mx = logw[k] > mx ? logw[k] : mx;
  std::uint64_t sum = 0;
  for (int k = 0; k < K; ++k) {  // e_k (Q1.30, <= 2^30) overwrites logw[k]
    const std::int64_t ek = exp_neg_q30(std::int64_t(logw[k]) - mx);
    logw[k] = q16(ek);
    sum += std::uint64_t(ek);
  }
  // sum >= 2^30 (the maximum contributes exactly 2^30).
  const std::uint64_t inv = (std::uint64_t(1) << 62) / sum;  // <= 2^32
  for (int k = 0; k < K; ++k)
    logw[k] = q16((std::uint64_t(logw[k]) * inv + (std::uint64_t(1) << 45)) >> 46);
  return true;
}

/// Saturating conversion of a double to Q16.16 (round to nearest); for the
/// load-time / test side, not for the tick.
inline q16 to_q16(double v) noexcept {
  const double s = v * double(kOne);
  if (!(s == s)) return 0;
  if (s >= 2147483647.0) return INT32_MAX;
  if (s <= -2147483648.0) return INT32_MIN;
  return q16(s < 0 ? s - 0.5 : s + 0.5);
}
inline double from_q16(q16 v) noexcept { return double(v) / double(kOne); }

}  // namespace fixq
}  // namespace bipose
