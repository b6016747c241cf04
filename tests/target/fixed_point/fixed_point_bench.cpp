// Target test of the fixed-point GMR weight normalisation (fx::softmax_q30,
// runtime/include/bipose/runtime/fixed/qmath.hpp; docs/fixed-point.md): instructions
// per call of the runtime's float normalise_log_weights (soft-float on the
// Cortex-M3) vs the fixed one (Q16 log weights, Q30 weights), K = 10,
// under QEMU -icount (SysTick, calibrated; the timer reads are included), and
// agreement of the two (exit 1 if any weight differs by more than 1e-4).
#include <cstdint>
#include "bipose/runtime/evaluate.hpp"
#include "bipose/runtime/fixed/qmath.hpp"
#include "replay_hal.hpp"
#include "replay_io.hpp"
using namespace bipose;
namespace {
constexpr int kReps = 1000, K = 10;
volatile float g_sink_f;
volatile fx::i32 g_sink_q;
const float kLw[K] = {-3.2f, -0.4f, -15.0f, -1.1f, -40.0f, -0.9f, -7.5f, -2.2f, -120.0f, -0.05f};
}
int main() {
  bipose_target::io_init();
  float lf[K];
  fx::i64 lq[K], kq[K];
  fx::i32 wq[K];
  for (int k = 0; k < K; ++k) kq[k] = fx::i64(kLw[k] * 65536.0f);
  std::uint64_t cyc = 0; std::uint32_t worst = 0;
  for (int r = 0; r < kReps; ++r) {
    for (int k = 0; k < K; ++k) lf[k] = kLw[k] - float(r & 7) * 0.01f;
    const std::uint32_t c0 = bipose_target::cycles_now();
    normalise_log_weights<float>(K, lf, kNoLogWeightFloor<float>);
    const std::uint32_t u = bipose_target::cycles_now() - c0;
    cyc += u; worst = u > worst ? u : worst;
    g_sink_f = lf[0];
  }
  bipose_target::report_metrics("float_normalise_weights_k10", kReps, cyc, worst);
  cyc = 0; worst = 0;
  for (int r = 0; r < kReps; ++r) {
    for (int k = 0; k < K; ++k) lq[k] = kq[k] - (r & 7) * 655;
    const std::uint32_t c0 = bipose_target::cycles_now();
    fx::softmax_q30(K, lq, wq);
    const std::uint32_t u = bipose_target::cycles_now() - c0;
    cyc += u; worst = u > worst ? u : worst;
    g_sink_q = wq[0];
  }
  bipose_target::report_metrics("q30_softmax_k10", kReps, cyc, worst);
  // Last repetition (r = kReps - 1) in both: same inputs up to Q16 rounding.
  int bad = 0;
  for (int k = 0; k < K; ++k) {
    const float d = float(wq[k]) / 1073741824.0f - lf[k];
    bad += d > 1e-4f || d < -1e-4f;
  }
  bipose_target::put_str(bad ? "fixed_point: q30 weights differ from float\n" : "fixed_point: q30 weights agree with float\n");
  return bad ? 1 : 0;
}
