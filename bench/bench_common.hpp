// Helpers shared by the Google Benchmark suites of bench/: every benchmark
// reports, over --benchmark_repetitions=N, the median (Google Benchmark's
// default aggregates) AND the maximum ("max", registered here): in a control
// loop the worst case matters. Suites whose iterations are short (the tick)
// also measure the worst single iteration (WorstIteration -> counter
// "worst_us"), so the maximum is per call, not only per repetition mean.
#pragma once

#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <vector>

namespace bipose_bench {

inline double stat_max(const std::vector<double>& v) { return v.empty() ? 0.0 : *std::max_element(v.begin(), v.end()); }

/// Adds the "max" aggregate (next to mean, median, stddev, cv):
/// BENCHMARK(f)->Apply(bipose_bench::add_max).
inline void add_max(benchmark::internal::Benchmark* b) { b->ComputeStatistics("max", stat_max); }

/// Worst wall-clock duration of one iteration, measured with steady_clock
/// around the measured call only (two clock reads per iteration, ~20-50 ns,
/// are included in Google Benchmark's mean but not in worst()).
class WorstIteration {
 public:
  using clock = std::chrono::steady_clock;
  void start() noexcept { t0_ = clock::now(); }
  void stop() noexcept {
    const auto d = clock::now() - t0_;
    if (d > worst_) worst_ = d;
  }
  /// Microseconds.
  double worst_us() const noexcept { return std::chrono::duration<double, std::micro>(worst_).count(); }
  /// Publishes it as counter "worst_us" (aggregated over repetitions like time: median, max).
  void report(benchmark::State& state) const { state.counters["worst_us"] = worst_us(); }

 private:
  clock::time_point t0_{};
  clock::duration worst_ = clock::duration::zero();
};

}  // namespace bipose_bench
