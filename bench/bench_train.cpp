// Training speed, host, wall clock (Google Benchmark):
//   - EM to convergence on 4 demonstrations x 8 s at 100 Hz, K = 10, P = 2
//     (the paper's setting, default semantics);
//   - the cost of training versus the data and the model size, with a FIXED
//     number of EM iterations (tol = 0, exactly 10) so that only the
//     per-iteration cost varies: versus the number of demonstrations (4 s
//     each), the samples per demonstration (4 demos, 2..16 s at 100 Hz) and
//     K; preprocessing is measured separately (BM_Preprocess);
//   - one EM iteration, also against the number of samples up to 10^6
//     (BM_EMIteration_vs_samples: linear, sample-iterations per second), and
//     one host reproduction step (pbdlib-matlab in Octave: ~3 ms per step).
// Every benchmark reports the median and the max over the repetitions:
//   build/h-bench/bench/bench_train --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
// Demonstrations: bench/synthetic_demos.hpp (shared with gate_train.cpp).
#include <benchmark/benchmark.h>

#include <map>
#include <utility>

#include "bench_common.hpp"
#include "bipose/train/bimanual.hpp"
#include "bipose/train/reproduce.hpp"
#include "bipose/train/tpgmm.hpp"
#include "synthetic_demos.hpp"

namespace {

using bipose_bench::add_max;

struct Prepared {
  bipose::train::TPData data;
  bipose::train::HemisphereRefs refs;
  std::vector<bipose::train::BimanualDemo> demos;
  Prepared(int n_demos, double seconds) {
    demos = bipose_bench::synthetic_demos(n_demos, seconds, 100.0);
    bipose::train::Warnings w;
    data = bipose::train::preprocess_bimanual(demos, bipose::train::BimanualOptions{}, refs, w);
  }
};

/// Preprocessed data per (demos, seconds), built once outside the timed loops.
const Prepared& prepared(int n_demos = 4, int seconds = 8) {
  static std::map<std::pair<int, int>, Prepared> cache;
  auto it = cache.find({n_demos, seconds});
  if (it == cache.end()) it = cache.emplace(std::make_pair(n_demos, seconds), Prepared(n_demos, seconds)).first;
  return it->second;
}

void BM_TrainBimanual_4x8s_100Hz_K10_P2(benchmark::State& state) {
  const Prepared& p = prepared();
  bipose::train::EMOptions o;
  o.K = 10;
  int iterations = 0;
  for (auto _ : state) {
    bipose::train::EMResult r = bipose::train::train_tpgmm(p.data, o);
    iterations = r.iterations;
    benchmark::DoNotOptimize(r.loglik);
  }
  state.counters["em_iterations"] = iterations;
  state.counters["samples"] = p.data.N();
}
BENCHMARK(BM_TrainBimanual_4x8s_100Hz_K10_P2)->Unit(benchmark::kMillisecond)->Apply(add_max);

/// Time-based init + exactly 10 EM iterations, P = 2, 100 Hz.
/// args: demos, seconds per demo, K.
void BM_TrainEM10(benchmark::State& state) {
  const Prepared& p = prepared(int(state.range(0)), int(state.range(1)));
  bipose::train::EMOptions o;
  o.K = int(state.range(2));
  o.max_iter = o.min_iter = 10;
  o.tol = 0.0;
  for (auto _ : state) {
    bipose::train::EMResult r = bipose::train::train_tpgmm(p.data, o);
    benchmark::DoNotOptimize(r.loglik);
  }
  state.counters["samples"] = p.data.N();
}
BENCHMARK(BM_TrainEM10)
             ->ArgNames({"demos", "seconds", "K"})
             // versus the number of demonstrations (4 s each, K = 10)
             ->Args({1, 4, 10})->Args({2, 4, 10})->Args({4, 4, 10})->Args({8, 4, 10})
             // versus samples per demonstration (4 demos, K = 10)
             ->Args({4, 2, 10})->Args({4, 8, 10})->Args({4, 16, 10})
             // versus K (4 demos x 4 s)
             ->Args({4, 4, 2})->Args({4, 4, 5})->Args({4, 4, 15})->Args({4, 4, 20})
             ->Unit(benchmark::kMillisecond)->Apply(add_max);

void BM_EMIteration_K10_P2(benchmark::State& state) {
  const Prepared& p = prepared();
  bipose::train::TPGMM m = bipose::train::init_time_based(p.data, 10, 1e-4);
  Eigen::MatrixXd gamma;
  for (auto _ : state) {
    benchmark::DoNotOptimize(bipose::train::e_step(p.data, m, &gamma));
    bipose::train::m_step(p.data, gamma, 1e-4, m);
  }
}
BENCHMARK(BM_EMIteration_K10_P2)->Unit(benchmark::kMillisecond)->Apply(add_max);

/// One EM iteration (E-step + M-step) against the number of samples, K = 10,
/// P = 2: 4 demonstrations at 100 Hz of 8 s (3200 samples) up to 2500 s (10^6
/// samples). The cost must be linear in the samples (counter
/// sample_iterations_per_s: samples x iterations per CPU second, goal >= 10^6;
/// measured figures and the command in docs/training.md "Performance"). The
/// 10^6 case overlaps every state, so few M-step tiles are skipped there.
void BM_EMIteration_vs_samples(benchmark::State& state) {
  const Prepared& p = prepared(4, int(state.range(0)));
  bipose::train::TPGMM m = bipose::train::init_time_based(p.data, 10, 1e-4);
  Eigen::MatrixXd gamma;
  for (auto _ : state) {
    benchmark::DoNotOptimize(bipose::train::e_step(p.data, m, &gamma));
    bipose::train::m_step(p.data, gamma, 1e-4, m);
  }
  state.counters["samples"] = p.data.N();
  state.counters["sample_iterations_per_s"] =
      benchmark::Counter(double(p.data.N()), benchmark::Counter::kIsIterationInvariantRate);
}
BENCHMARK(BM_EMIteration_vs_samples)
    ->ArgName("seconds_x4_demos")
    ->Arg(8)->Arg(80)->Arg(800)->Arg(2500)
    ->Unit(benchmark::kMillisecond)->Apply(add_max);

/// Preprocessing (differentiation, attractors, task frames). args: demos, seconds.
void BM_Preprocess(benchmark::State& state) {
  const std::vector<bipose::train::BimanualDemo> demos =
      bipose_bench::synthetic_demos(int(state.range(0)), double(state.range(1)), 100.0);
  for (auto _ : state) {
    std::vector<bipose::train::BimanualDemo> d = demos;
    bipose::train::HemisphereRefs refs;
    bipose::train::Warnings w;
    bipose::train::TPData data = bipose::train::preprocess_bimanual(d, bipose::train::BimanualOptions{}, refs, w);
    benchmark::DoNotOptimize(data.X[0].data());
  }
}
BENCHMARK(BM_Preprocess)
             ->ArgNames({"demos", "seconds"})
             ->Args({1, 4})->Args({2, 4})->Args({4, 4})->Args({8, 4})->Args({4, 8})
             ->Unit(benchmark::kMillisecond)->Apply(add_max);

void BM_HostReproductionStep_K10_P2(benchmark::State& state) {
  const Prepared& p = prepared();
  bipose::train::EMOptions o;
  o.K = 10;
  const bipose::train::EMResult r = bipose::train::train_tpgmm(p.data, o);
  bipose::train::BimanualOptions bo;
  const bipose::ModelInfo info = bipose::train::bimanual_info(bo, p.refs);
  const auto& d = p.demos[1];
  std::size_t n = 0;
  const auto order = state.range(0) == 0 ? bipose::ReproductionOrder::product_then_gmr : bipose::ReproductionOrder::gmr_then_product;
  for (auto _ : state) {
    const auto y = bipose::train::reproduce_bimanual(r.model, info, d.t[n], d.left[n], d.right[n], d.object[n], order);
    benchmark::DoNotOptimize(y.mu.data());
    n = (n + 1) % d.size();
  }
  state.SetLabel(bipose::order_name(order));
}
BENCHMARK(BM_HostReproductionStep_K10_P2)->ArgName("order")->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond)->Apply(add_max);

}  // namespace

BENCHMARK_MAIN();
