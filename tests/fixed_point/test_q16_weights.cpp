// The fixed-point runtime's GMR weight normalisation (fx::exp_neg_q30 and
// fx::softmax_q30, runtime/include/bipose/runtime/fixed/qmath.hpp: Q16 log
// weights in int64, Q30 weights out) against double, SNR-style as CMSIS-DSP's
// tests against float references, and its exact properties: the largest
// weight's e^0, ties, shift and permutation invariance, no overflow at the
// extremes of the int64 log weights the tick can form.
#include <catch2/catch.hpp>

#include <algorithm>
#include <climits>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <numeric>
#include <random>

#include "bipose/runtime/fixed/qmath.hpp"
#include "property.hpp"

using bipose::fx::exp_neg_q30;
using bipose::fx::i32;
using bipose::fx::i64;
using bipose::fx::softmax_q30;

namespace {
constexpr double kQ16 = 65536.0;
constexpr double kQ30 = 1073741824.0;
constexpr i64 kOne30 = i64(1) << 30;
constexpr int kMaxK = 16;

i64 to_q16(double v) { return i64(std::llround(v * kQ16)); }

// Double reference: softmax of the SAME (quantised) inputs.
void softmax_ref(int K, const i64* lw, double* w) {
  double mx = -1e300;
  for (int k = 0; k < K; ++k) mx = std::fmax(mx, double(lw[k]) / kQ16);
  double s = 0;
  for (int k = 0; k < K; ++k) s += (w[k] = std::exp(double(lw[k]) / kQ16 - mx));
  for (int k = 0; k < K; ++k) w[k] /= s;
}

i64 sum(int K, const i32* w) { return std::accumulate(w, w + K, i64(0)); }
}  // namespace

TEST_CASE("exp_neg_q30 matches exp on [-22, 0] and never increases as d falls", "[fixed_point]") {
  double worst = 0;
  i64 prev = exp_neg_q30(0);
  bool monotone = true;
  for (i64 d = 0; d >= -(i64(23) << 16); d -= 7) {
    const i64 e = exp_neg_q30(d);
    monotone = monotone && e <= prev && e >= 0;
    prev = e;
    worst = std::fmax(worst, std::fabs(double(e) / kQ30 - std::exp(double(d) / kQ16)));
  }
  INFO("max |exp_q30 - exp| = " << worst);
  CHECK(worst < 4e-7);  // degree-6 polynomial 1.3e-7 + rounding of the Q30 stages
  CHECK(monotone);
  CHECK(exp_neg_q30(0) == kOne30);
  CHECK(exp_neg_q30(12345) == kOne30);  // d > 0 (not produced by max-subtraction) saturates at e^0
  CHECK(exp_neg_q30(-(i64(22) << 16)) == 0);  // the cut: e^-22 is below one Q30 LSB
  // The differences the tick can form: int64 Q16 log weights far below int32.
  CHECK(exp_neg_q30(i64(INT32_MIN) - INT32_MAX) == 0);
  CHECK(exp_neg_q30(-(i64(1) << 62)) == 0);
  CHECK(exp_neg_q30(INT64_MIN) == 0);
}

TEST_CASE("softmax_q30 against double softmax over GMR-like log weights", "[fixed_point]") {
  std::mt19937_64 g = bipose_test::rng(0x5f7a);
  std::uniform_real_distribution<double> lw0(-5.0, 5.0), dt(-8.0, 8.0), inv_stt(0.1, 100.0), pos(-1.0, 1.0);
  const std::uint64_t trials = std::max<std::uint64_t>(20000, bipose_test::prop_count());
  double worst = 0, sig = 0, err = 0, worst_mean_mm = 0;
  i64 worst_sum = 0;
  for (std::uint64_t trial = 0; trial < trials; ++trial) {
    const int K = 1 + int(trial % kMaxK);
    const double t = dt(g);
    i64 lw[kMaxK];
    i32 w[kMaxK];
    double mu[kMaxK], ref[kMaxK];
    for (int k = 0; k < K; ++k) {
      const double c = dt(g) * 0.25;  // component centres spread in time
      lw[k] = to_q16(lw0(g) - 0.5 * (t - c) * (t - c) * inv_stt(g));
      mu[k] = pos(g);  // a position (m)
    }
    softmax_ref(K, lw, ref);
    softmax_q30(K, lw, w);
    double m_ref = 0, m_fix = 0;
    for (int k = 0; k < K; ++k) {
      REQUIRE(w[k] >= 0);
      REQUIRE(w[k] <= kOne30);
      const double e = double(w[k]) / kQ30 - ref[k];
      worst = std::fmax(worst, std::fabs(e));
      sig += ref[k] * ref[k];
      err += e * e;
      m_ref += ref[k] * mu[k];
      m_fix += double(w[k]) / kQ30 * mu[k];
    }
    worst_sum = std::max(worst_sum, std::abs(sum(K, w) - kOne30) - K);  // > 0: more than K LSB off
    worst_mean_mm = std::fmax(worst_mean_mm, 1e3 * std::fabs(m_fix - m_ref));
  }
  const double snr_db = 10.0 * std::log10(sig / err);
  INFO("max |w - w_ref| = " << worst << " (" << worst * kQ30 << " Q30 LSB), SNR = " << snr_db
                            << " dB, max weighted-mean error = " << worst_mean_mm << " mm");
  CHECK(worst < 1e-6);  // 16 x finer than one Q16 LSB (1.5e-5)
  CHECK(snr_db > 110.0);
  CHECK(worst_sum <= 0);  // the weights sum to 2^30 within K LSB
  // The GMR mean sum_k w_k mu_k of +-1 m means: far inside the 1 mm goal.
  CHECK(worst_mean_mm < 1e-3);
}

TEST_CASE("softmax_q30 is exact where it can be and invariant where it must be", "[fixed_point]") {
  SECTION("one component takes all") {
    const i64 one[1] = {to_q16(-1234.5)};
    i32 w[1];
    softmax_q30(1, one, w);
    CHECK(w[0] == kOne30);
  }
  SECTION("equal log weights share equally") {
    i64 eq[10];
    i32 w[10];
    std::fill(eq, eq + 10, to_q16(-3.0));
    softmax_q30(10, eq, w);
    for (i32 v : w) CHECK(std::abs(v - kOne30 / 10) <= 1);
  }
  SECTION("two tied maxima and one below the exp cut-off (-22 nats)") {
    const i64 tie[3] = {to_q16(2.0), to_q16(2.0), to_q16(-30.0)};
    i32 w[3];
    softmax_q30(3, tie, w);
    CHECK(w[0] == kOne30 / 2);
    CHECK(w[1] == kOne30 / 2);
    CHECK(w[2] == 0);
  }
  SECTION("extremes of the int64 log weights: no overflow, the maximum takes all") {
    // -2^62: the lowest a saturated log weight of the tick reaches; +2^40 far above any trained one.
    const i64 ext[5] = {-(i64(1) << 62), i64(1) << 40, -(i64(1) << 62), 0, INT32_MIN};
    i32 w[5];
    softmax_q30(5, ext, w);
    CHECK(w[0] == 0);
    CHECK(w[1] == kOne30);
    CHECK(w[2] == 0);
    CHECK(w[3] == 0);
    CHECK(w[4] == 0);
  }
  SECTION("a common shift and a permutation of the log weights change nothing") {
    std::mt19937_64 g = bipose_test::rng(0x5f7b);
    std::uniform_real_distribution<double> lw(-25.0, 3.0), shift(-1e4, 1e4);
    bool shifted_same = true, permuted_same = true;
    for (int trial = 0; trial < 2000; ++trial) {
      const int K = 1 + trial % kMaxK;
      i64 a[kMaxK], b[kMaxK], c[kMaxK];
      i32 wa[kMaxK], wb[kMaxK], wc[kMaxK];
      const i64 s = to_q16(shift(g));
      int perm[kMaxK];
      for (int k = 0; k < K; ++k) {
        a[k] = to_q16(lw(g));
        b[k] = a[k] + s;
        perm[k] = k;
      }
      std::shuffle(perm, perm + K, g);
      for (int k = 0; k < K; ++k) c[k] = a[perm[k]];
      softmax_q30(K, a, wa);
      softmax_q30(K, b, wb);
      softmax_q30(K, c, wc);
      for (int k = 0; k < K; ++k) {
        shifted_same = shifted_same && wa[k] == wb[k];
        permuted_same = permuted_same && wc[k] == wa[perm[k]];
      }
    }
    CHECK(shifted_same);
    CHECK(permuted_same);
  }
}
