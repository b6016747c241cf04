// Accuracy of the Q16.16 prototype of the GMR weight normalisation
// (q16_weights.hpp) against double, SNR-style as CMSIS-DSP's tests
// against float references.
#include <catch2/catch.hpp>

#include <climits>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <random>

#include "q16_weights.hpp"

using namespace bipose::fixq;

namespace {
constexpr double kLsb = 1.0 / 65536.0;

// Double reference: softmax of the SAME (quantised) inputs.
void softmax(int K, const q16* lw, double* w) {
  double mx = -1e300;
  for (int k = 0; k < K; ++k) mx = std::fmax(mx, from_q16(lw[k]));
  double s = 0;
  for (int k = 0; k < K; ++k) s += (w[k] = std::exp(from_q16(lw[k]) - mx));
  for (int k = 0; k < K; ++k) w[k] /= s;
}
}  // namespace

TEST_CASE("exp_neg_q30 matches exp on [-22, 0]", "[fixed_point]") {
  double worst = 0;
  for (std::int64_t d = -(std::int64_t(22) << 16); d <= 0; d += 7) {
    const double ref = std::exp(double(d) / 65536.0);
    const double got = double(exp_neg_q30(d)) / double(1 << 30);
    worst = std::fmax(worst, std::fabs(got - ref));
  }
  INFO("max |exp_q30 - exp| = " << worst);
  CHECK(worst < 4e-7);  // Taylor truncation 1.3e-7 + rounding of the Q.30 stages
  CHECK(exp_neg_q30(0) == (std::int64_t(1) << 30));
  CHECK(exp_neg_q30(-(std::int64_t(23) << 16)) == 0);
  CHECK(exp_neg_q30(std::int64_t(INT32_MIN) - INT32_MAX) == 0);
}

TEST_CASE("normalise_weights_q16 against double softmax over GMR-like log weights", "[fixed_point]") {
  std::mt19937 rng(20150928u);
  std::uniform_real_distribution<double> lw0(-5.0, 5.0), dt(-8.0, 8.0), inv_stt(0.1, 100.0);
  double worst = 0, sig = 0, err = 0, worst_sum = 0, worst_mean_mm = 0;
  for (int trial = 0; trial < 20000; ++trial) {
    const int K = 1 + trial % 16;
    const double t = dt(rng);
    q16 lw[16], w[16];
    double mu[16], ref[16];
    for (int k = 0; k < K; ++k) {
      const double c = dt(rng) * 0.25;  // component centres spread in time
      lw[k] = to_q16(lw0(rng) - 0.5 * (t - c) * (t - c) * inv_stt(rng));
      mu[k] = std::uniform_real_distribution<double>(-1.0, 1.0)(rng);  // a position (m)
    }
    softmax(K, lw, ref);
    for (int k = 0; k < K; ++k) w[k] = lw[k];
    REQUIRE(normalise_weights_q16(K, w));
    double sum = 0, m_ref = 0, m_fix = 0;
    for (int k = 0; k < K; ++k) {
      const double e = from_q16(w[k]) - ref[k];
      worst = std::fmax(worst, std::fabs(e));
      sig += ref[k] * ref[k];
      err += e * e;
      sum += from_q16(w[k]);
      m_ref += ref[k] * mu[k];
      m_fix += from_q16(w[k]) * mu[k];
    }
    worst_sum = std::fmax(worst_sum, std::fabs(sum - 1.0));
    worst_mean_mm = std::fmax(worst_mean_mm, 1e3 * std::fabs(m_fix - m_ref));
  }
  const double snr_db = 10.0 * std::log10(sig / err);
  INFO("max |w - w_ref| = " << worst / kLsb << " LSB, SNR = " << snr_db << " dB, max |sum - 1| = "
       << worst_sum / kLsb << " LSB, max weighted-mean error = " << worst_mean_mm << " mm");
  CHECK(worst <= 1.0 * kLsb);
  CHECK(snr_db > 90.0);
  CHECK(worst_sum <= 16.0 * kLsb);
  // The GMR mean sum_k w_k mu_k of +-1 m means: far inside the 1 mm goal.
  CHECK(worst_mean_mm < 0.1);
}

TEST_CASE("normalise_weights_q16 edge cases", "[fixed_point]") {
  q16 one[1] = {to_q16(-1234.5)};
  REQUIRE(normalise_weights_q16(1, one));
  CHECK(one[0] == kOne);
  CHECK_FALSE(normalise_weights_q16(0, one));

  q16 eq[10];
  for (q16& v : eq) v = to_q16(-3.0);
  REQUIRE(normalise_weights_q16(10, eq));
  for (q16 v : eq) CHECK(std::abs(v - kOne / 10) <= 1);

  // Extremes of the Q16.16 range: no overflow, the maximum takes all.
  q16 ext[4] = {INT32_MIN, INT32_MAX, INT32_MIN, 0};
  REQUIRE(normalise_weights_q16(4, ext));
  CHECK(ext[0] == 0);
  CHECK(ext[1] == kOne);
  CHECK(ext[2] == 0);
  CHECK(ext[3] == 0);

  // Two tied maxima and one below the exp cut-off (-22 nats).
  q16 tie[3] = {to_q16(2.0), to_q16(2.0), to_q16(-30.0)};
  REQUIRE(normalise_weights_q16(3, tie));
  CHECK(tie[0] == kOne / 2);
  CHECK(tie[1] == kOne / 2);
  CHECK(tie[2] == 0);
}
