// One runtime tick for D = 15, K = 10, P = 2 (issue 4): float and double, both
// orders, the object frame static (the common case: frame 2 cached) and moving
// every tick (worst case), and in the same run the straightforward tick
// (tests/runtime/straightforward.hpp: dynamic Eigen, an inverse per frame and
// component every tick). Counters: allocs = heap allocations per tick. At the
// end the ratios straightforward / runtime are printed.
//
//   build/rt/bench/bench_runtime --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>

#include <cstdio>
#include <map>
#include <memory>
#include <string>

#include "alloc_counter.hpp"
#include "bipose/runtime/reproducer.hpp"
#include "model_factory.hpp"
#include "straightforward.hpp"

using namespace bipose;

namespace {

constexpr int kK = 10, kP = 2;

const std::vector<std::uint8_t>& model_bytes() {
  static const std::vector<std::uint8_t> bytes = [] {
    std::mt19937_64 g(20150928);
    bipose_test::FactoryOptions o;
    o.K = kK;
    o.P = kP;
    return bipose_test::make_model_file(g, o);
  }();
  return bytes;
}

template <class S>
TickInput<S> base_input() {
  TickInput<S> in;
  in.left.p = Vec3<S>(S(0.5), S(0.3), S(0.2));
  in.left.q = Quat<S>(S(0.1), S(0.9), S(0.3), S(0.3)).normalized();
  in.right.p = Vec3<S>(S(0.5), S(-0.3), S(0.25));
  in.right.q = Quat<S>(S(0.2), S(0.1), S(0.95), S(0.2)).normalized();
  in.left.v = Vec3<S>(S(0.01), S(0.02), S(0));
  in.object.p = Vec3<S>(S(0.9), S(0), S(-0.1));
  return in;
}

template <class S>
void BM_tick(benchmark::State& state) {
  const auto order = static_cast<ReproductionOrder>(state.range(0));
  const bool object_moves = state.range(1) != 0;
  static Reproducer<S, kK, kP> rep;  // static storage: nothing on the heap
  const auto& bytes = model_bytes();
  if (rep.load(bytes.data(), bytes.size(), order) != Status::ok) {
    state.SkipWithError("load failed");
    return;
  }
  TickInput<S> in = base_input<S>();
  TickOutput<S> out;
  std::uint32_t n = 0;
  const bipose_test::AllocationScope scope;
  for (auto _ : state) {
    in.t = S(n % 8000u) * S(1e-3);
    if (in.t == S(0)) rep.reset();
    const S d = S(1e-6) * S(n % 1000u);
    in.left.p[0] = S(0.5) + d;  // the arms move every tick: frame 1 changes
    in.right.p[1] = S(-0.3) - d;
    if (object_moves) in.object.p[2] = S(-0.1) + d;  // frame 2 recomputed every tick
    rep.tick(in, out);
    benchmark::DoNotOptimize(out);
    ++n;
  }
  state.counters["allocs"] = benchmark::Counter(double(scope.count()), benchmark::Counter::kAvgIterations);
  if (out.status != Status::ok) state.SkipWithError(status_name(out.status));
}

template <class S>
void BM_straightforward(benchmark::State& state) {
  const bool gmr_first = state.range(0) != 0;
  ModelView v;
  const auto& bytes = model_bytes();
  if (read_model<15, kK, kP>(bytes.data(), bytes.size(), v) != Status::ok) {
    state.SkipWithError("read failed");
    return;
  }
  const auto dm = bipose_test::dense_model<S>(v);
  const TickInput<S> in0 = base_input<S>();
  Pose<S> l{in0.left.p, in0.left.q}, r{in0.right.p, in0.right.q};
  const ArmGains<S> gl = paper_gains_left<S>(), gr = paper_gains_right<S>();
  std::uint32_t n = 0;
  const bipose_test::AllocationScope scope;
  for (auto _ : state) {
    const S t = S(n % 8000u) * S(1e-3);
    const S d = S(1e-6) * S(n % 1000u);
    l.p[0] = S(0.5) + d;
    r.p[1] = S(-0.3) - d;
    const auto xi = bipose_test::straightforward_bimanual<S>(dm, gmr_first, t, l, r, in0.object);
    // Same DS outputs as the tick (eqs. 5, 7).
    const Vec3<S> xl = xi.template segment<3>(0), xr = xi.template segment<3>(7);
    const Quat<S> ql = xi.template segment<4>(3), qr = xi.template segment<4>(10);
    Vec3<S> a[4] = {position_command(gl, xl, l.p, in0.left.v), orientation_command(gl, ql, l.q, in0.left.w),
                    position_command(gr, xr, r.p, in0.right.v), orientation_command(gr, qr, r.q, in0.right.w)};
    benchmark::DoNotOptimize(a);
    ++n;
  }
  state.counters["allocs"] = benchmark::Counter(double(scope.count()), benchmark::Counter::kAvgIterations);
}

// args: {order (0 product_then_gmr, 1 gmr_then_product), object moves}
BENCHMARK_TEMPLATE(BM_tick, double)->ArgNames({"order", "obj_moves"})->ArgsProduct({{0, 1}, {0, 1}})->Unit(benchmark::kMicrosecond);
BENCHMARK_TEMPLATE(BM_tick, float)->ArgNames({"order", "obj_moves"})->ArgsProduct({{0, 1}, {0, 1}})->Unit(benchmark::kMicrosecond);
BENCHMARK_TEMPLATE(BM_straightforward, double)->ArgName("order")->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond);
BENCHMARK_TEMPLATE(BM_straightforward, float)->ArgName("order")->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond);

/// Console output plus the speed-up table at the end.
class RatioReporter : public benchmark::ConsoleReporter {
 public:
  void ReportRuns(const std::vector<Run>& runs) override {
    for (const Run& r : runs) {
      if (r.run_type == Run::RT_Aggregate && r.aggregate_name != "median") continue;
      std::string name = r.run_name.function_name + "/" + r.run_name.args;
      times_[name] = r.GetAdjustedCPUTime();  // CPU time: the machine is shared
    }
    ConsoleReporter::ReportRuns(runs);
  }
  void Finalize() override {
    ConsoleReporter::Finalize();
    std::printf("\nspeed-up of the runtime tick over the straightforward tick (same run, same scalar):\n");
    for (const char* s : {"double", "float"})
      for (int o = 0; o < 2; ++o)
        for (int mv = 0; mv < 2; ++mv) {
          const std::string rt = std::string("BM_tick<") + s + ">/order:" + std::to_string(o) + "/obj_moves:" + std::to_string(mv);
          const std::string sf = std::string("BM_straightforward<") + s + ">/order:" + std::to_string(o);
          if (!times_.count(rt) || !times_.count(sf)) continue;
          std::printf("  %-6s %-16s object %-7s  runtime %8.3f us  straightforward %8.3f us (CPU)  ratio %6.1fx\n", s,
                      o == 0 ? "product-then-gmr" : "gmr-then-product", mv ? "moving" : "static", times_[rt],
                      times_[sf], times_[sf] / times_[rt]);
        }
  }

 private:
  std::map<std::string, double> times_;
};

}  // namespace

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  RatioReporter reporter;
  benchmark::RunSpecifiedBenchmarks(&reporter);
  benchmark::Shutdown();
  return 0;
}
