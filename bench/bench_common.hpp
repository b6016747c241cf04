// Helpers shared by the Google Benchmark suites of bench/: every benchmark
// reports, over --benchmark_repetitions=N, the median (Google Benchmark's
// default aggregates) AND the maximum ("max", registered here): in a control
// loop the worst case matters. Suites whose iterations are short (the tick)
// also measure the worst single call (worst_call -> counter "worst_us"), so
// the maximum is per call, not only per repetition mean.
#pragma once

#include <benchmark/benchmark.h>

#include <algorithm>
#include <ctime>
#include <vector>

namespace bipose_bench {

inline double stat_max(const std::vector<double>& v) { return v.empty() ? 0.0 : *std::max_element(v.begin(), v.end()); }

/// Adds the "max" aggregate (next to mean, median, stddev, cv):
/// BENCHMARK(f)->Apply(bipose_bench::add_max).
inline void add_max(benchmark::internal::Benchmark* b) { b->ComputeStatistics("max", stat_max); }

/// Worst single call in thread CPU time (CLOCK_THREAD_CPUTIME_ID: time the
/// thread was preempted on this shared machine is not counted, interrupts
/// are), measured in a separate pass AFTER the timed loop, so the clock reads
/// (one clock_gettime system call, ~0.1-0.3 us, included in each sample) do not
/// disturb Google Benchmark's mean. f(i) performs call i; the pass should
/// start from the state a control loop starts from (e.g. after a reset), so the
/// cache-rebuilding first call is part of it. Publishes counter "worst_us".
template <class F>
void worst_call(benchmark::State& state, int calls, F&& f) {
  double worst = 0.0;
  for (int i = 0; i < calls; ++i) {
    timespec a{}, b{};
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &a);
    f(i);
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &b);
    const double us = double(b.tv_sec - a.tv_sec) * 1e6 + double(b.tv_nsec - a.tv_nsec) * 1e-3;
    if (us > worst) worst = us;
  }
  state.counters["worst_us"] = worst;
}

}  // namespace bipose_bench
