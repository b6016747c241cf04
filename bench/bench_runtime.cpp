// Runtime benchmarks, float and double, both orders:
//   BM_tick             one tick, D = 15, K = 10, P = 2, the object frame static
//                       (the common case: frame 2 cached) and moving every tick;
//   BM_straightforward  in the same run the straightforward tick
//                       (testkit/include/bipose/testkit/straightforward.hpp: dynamic Eigen, an
//                       inverse per frame and component every tick);
//   BM_tick_KP          the bimanual tick versus K (1..16) and P (1, 2): the
//                       schema's frames (P = 1: object alone, static);
//   BM_generic_KP       the generic path bipose::evaluate (D = 15, dense frames)
//                       versus K and P = 1, 2, 3: frame 0 moves every call
//                       (so every component is recomputed), the others static;
//   BM_straightforward_generic  the straightforward evaluation of the same
//                       generic models (K = 10, P = 1..3);
//   BM_load             model load: validation (size, CRC, dims, SPD) + the
//                       precomputation (Cholesky, precisions, log-dets).
// Every benchmark reports the median and the max over the repetitions; the
// tick benchmarks also the worst single call in thread CPU time, in a
// separate pass after the timed loop starting from a reset (counter worst_us,
// bench_common.hpp). Counters:
// allocs = heap allocations per call. At the end the ratios straightforward /
// runtime are printed.
//
//   build/h-bench/bench/bench_runtime --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>

#include <cstdio>
#include <map>
#include <memory>
#include <string>

#include "bipose/testkit/alloc_counter.hpp"
#include "bench_common.hpp"
#include "bipose/runtime/evaluate.hpp"
#include "bipose/runtime/reproducer.hpp"
#include "bipose/testkit/model_factory.hpp"
#include "bipose/testkit/straightforward.hpp"

using namespace bipose;

namespace {

using bipose_bench::add_max;

constexpr int kK = 10, kP = 2;
constexpr int kKMax = 16, kPMaxGeneric = 3;

/// Factory model files (testkit/include/bipose/testkit/model_factory.hpp), seed 20150928, per (K, P, generic).
const std::vector<std::uint8_t>& factory_bytes(int K, int P, bool generic) {
  static std::map<int, std::vector<std::uint8_t>> cache;
  const int key = (K * 16 + P) * 2 + (generic ? 1 : 0);
  auto it = cache.find(key);
  if (it == cache.end()) {
    std::mt19937_64 g(20150928);
    bipose_test::FactoryOptions o;
    o.K = K;
    o.P = P;
    it = cache.emplace(key, bipose_test::make_model_file(g, o, !generic, 15)).first;
  }
  return it->second;
}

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

/// Call n of a benchmark: its time t (1 ms steps, wrapping every 8 s) and a shift d of up to 1 mm that
/// moves both arms from base_input's positions, so the partner frame changes every call.
template <class S>
struct Step {
  S t, d;
  explicit Step(std::uint32_t n) : t(S(n % 8000u) * S(1e-3)), d(S(1e-6) * S(n % 1000u)) {}
  void move_arms(Vec3<S>& left_p, Vec3<S>& right_p) const {
    left_p[0] = S(0.5) + d;
    right_p[1] = S(-0.3) - d;
  }
};

/// Loads bytes into m (a Reproducer or a Model); false, the benchmark marked skipped, if that fails.
template <class M>
bool load_or_skip(benchmark::State& state, M& m, const std::vector<std::uint8_t>& bytes, ReproductionOrder order) {
  if (m.load(bytes.data(), bytes.size(), order) == Status::ok) return true;
  state.SkipWithError("load failed");
  return false;
}

/// The timed loop of call(), with the heap allocations per call as counter "allocs".
template <class F>
void timed_loop(benchmark::State& state, F&& call) {
  const bipose_test::AllocationScope scope;
  for (auto _ : state) call();
  state.counters["allocs"] = benchmark::Counter(double(scope.count()), benchmark::Counter::kAvgIterations);
}

template <class S>
void BM_tick(benchmark::State& state) {
  const auto order = static_cast<ReproductionOrder>(state.range(0));
  const bool object_moves = state.range(1) != 0;
  static Reproducer<S, kK, kP> rep;  // static storage: nothing on the heap
  if (!load_or_skip(state, rep, model_bytes(), order)) return;
  TickInput<S> in = base_input<S>();
  TickOutput<S> out;
  std::uint32_t n = 0;
  auto call = [&] {
    const Step<S> step(n);
    in.t = step.t;
    if (in.t == S(0)) rep.reset();
    step.move_arms(in.left.p, in.right.p);  // frame 1 changes every tick
    if (object_moves) in.object.p[2] = S(-0.1) + step.d;  // frame 2 recomputed every tick
    rep.tick(in, out);
    benchmark::DoNotOptimize(out);
    ++n;
  };
  timed_loop(state, call);
  if (!outputs_valid(out.status)) state.SkipWithError(status_name(out.status));
  n = 0;  // worst-call pass from a reset (first tick rebuilds the caches)
  bipose_bench::worst_call(state, 2000, [&](int) { call(); });
}

/// The bimanual tick versus K and P. args: order, K, P (object frame static).
template <class S>
void BM_tick_KP(benchmark::State& state) {
  const auto order = static_cast<ReproductionOrder>(state.range(0));
  const int K = int(state.range(1)), P = int(state.range(2));
  static Reproducer<S, kKMax, 2> rep;
  if (!load_or_skip(state, rep, factory_bytes(K, P, false), order)) return;
  TickInput<S> in = base_input<S>();
  TickOutput<S> out;
  std::uint32_t n = 0;
  Status bad = Status::ok;
  auto call = [&] {
    const Step<S> step(n);
    in.t = step.t;
    if (in.t == S(0)) rep.reset();
    step.move_arms(in.left.p, in.right.p);
    const Status st = rep.tick(in, out);
    if (!outputs_valid(st)) bad = st;  // time_clamped: valid outputs past the trained range
    benchmark::DoNotOptimize(out);
    ++n;
  };
  for (auto _ : state) call();
  n = 0;
  bipose_bench::worst_call(state, 2000, [&](int) { call(); });
  if (bad != Status::ok) state.SkipWithError(status_name(bad));
}

/// Generic frames for the P sweep: frame 0 the partner frame of the (moving)
/// arms, frame 1 the object frame, frame 2 a second object-like frame (both static).
template <class S>
void generic_frames(const TickInput<S>& in, int P, TaskFrame<S, 15>* f) {
  const Pose<S> l{in.left.p, in.left.q}, r{in.right.p, in.right.q};
  Pose<S> obj2 = in.object;
  obj2.p = Vec3<S>(S(0.7), S(0.2), S(0.05));
  obj2.q = Quat<S>(S(0.9), S(0.1), S(0.0), S(0.42)).normalized();
  const Frame<S, 15> fr[3] = {partner_frame(l, r), object_frame(in.object), object_frame(obj2)};
  for (int j = 0; j < P; ++j) {
    f[j].A = fr[j].A;
    f[j].b = fr[j].b;
  }
}

/// bipose::evaluate (generic path) versus K and P. args: order, K, P.
template <class S>
void BM_generic_KP(benchmark::State& state) {
  const auto order = static_cast<ReproductionOrder>(state.range(0));
  const int K = int(state.range(1)), P = int(state.range(2));
  static Model<S, 15, kKMax, kPMaxGeneric> m;
  static GenericWorkspace<S, 15, kKMax, kPMaxGeneric> ws;
  if (!load_or_skip(state, m, factory_bytes(K, P, true), order)) return;
  ws.reset();
  TickInput<S> in = base_input<S>();
  TaskFrame<S, 15> frames[kPMaxGeneric];
  S out[15];
  std::uint32_t n = 0;
  Status bad = Status::ok;
  auto call = [&] {
    const Step<S> step(n);
    step.move_arms(in.left.p, in.right.p);  // frame 0 changes every call
    generic_frames(in, P, frames);
    const Status st = evaluate(m, ws, frames, step.t, out);
    if (!outputs_valid(st)) bad = st;
    benchmark::DoNotOptimize(out);
    ++n;
  };
  timed_loop(state, call);
  ws.reset();
  n = 0;
  bipose_bench::worst_call(state, 1000, [&](int) { call(); });
  if (bad != Status::ok) state.SkipWithError(status_name(bad));
}

/// The straightforward evaluation of the generic models (frames as BM_generic_KP). args: order, P.
template <class S>
void BM_straightforward_generic(benchmark::State& state) {
  const bool gmr_first = state.range(0) != 0;
  const int P = int(state.range(1));
  ModelView v;
  const auto& bytes = factory_bytes(kK, P, true);
  if (read_model<15, kKMax, kPMaxGeneric>(bytes.data(), bytes.size(), v) != Status::ok) {
    state.SkipWithError("read failed");
    return;
  }
  const auto dm = bipose_test::dense_model<S>(v);
  TickInput<S> in = base_input<S>();
  TaskFrame<S, 15> frames[kPMaxGeneric];
  std::vector<Eigen::Matrix<S, Eigen::Dynamic, Eigen::Dynamic>> A(static_cast<std::size_t>(P));
  std::vector<Eigen::Matrix<S, Eigen::Dynamic, 1>> b(static_cast<std::size_t>(P));
  std::uint32_t n = 0;
  for (auto _ : state) {
    const Step<S> step(n);
    step.move_arms(in.left.p, in.right.p);
    generic_frames(in, P, frames);
    for (int j = 0; j < P; ++j) {
      A[std::size_t(j)] = frames[j].A;
      b[std::size_t(j)] = frames[j].b;
    }
    const auto y = bipose_test::straightforward_eval<S>(dm, gmr_first, A, b, step.t);
    benchmark::DoNotOptimize(y.data());
    ++n;
  }
}

/// Model load: read_model validation + precomputation. args: order, K (P = 2).
template <class S>
void BM_load(benchmark::State& state) {
  const auto order = static_cast<ReproductionOrder>(state.range(0));
  const auto& bytes = factory_bytes(int(state.range(1)), 2, false);
  static Reproducer<S, kKMax, 2> rep;
  Status bad = Status::ok;
  auto call = [&] {
    const Status st = rep.load(bytes.data(), bytes.size(), order);
    if (st != Status::ok) bad = st;
    benchmark::ClobberMemory();
  };
  timed_loop(state, call);
  state.counters["bytes"] = double(bytes.size());
  bipose_bench::worst_call(state, 20, [&](int) { call(); });
  if (bad != Status::ok) state.SkipWithError(status_name(bad));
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
    const Step<S> step(n);
    step.move_arms(l.p, r.p);
    const auto xi = bipose_test::straightforward_bimanual<S>(dm, gmr_first, step.t, l, r, in0.object);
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
BENCHMARK_TEMPLATE(BM_tick, double)->ArgNames({"order", "obj_moves"})->ArgsProduct({{0, 1}, {0, 1}})->Unit(benchmark::kMicrosecond)->Apply(add_max);
BENCHMARK_TEMPLATE(BM_tick, float)->ArgNames({"order", "obj_moves"})->ArgsProduct({{0, 1}, {0, 1}})->Unit(benchmark::kMicrosecond)->Apply(add_max);
BENCHMARK_TEMPLATE(BM_straightforward, double)->ArgName("order")->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond)->Apply(add_max);
BENCHMARK_TEMPLATE(BM_straightforward, float)->ArgName("order")->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond)->Apply(add_max);
// K = 1..16 (every K for P = 2 ptg, the common case; a subset otherwise, to keep the run short).
#define BIPOSE_KP_ARGS ArgNames({"order", "K", "P"})->ArgsProduct({{0, 1}, {1, 2, 4, 6, 8, 10, 12, 14, 16}, {1, 2}})
BENCHMARK_TEMPLATE(BM_tick_KP, double)->BIPOSE_KP_ARGS->Unit(benchmark::kMicrosecond)->Apply(add_max);
BENCHMARK_TEMPLATE(BM_tick_KP, float)->BIPOSE_KP_ARGS->Unit(benchmark::kMicrosecond)->Apply(add_max);
#define BIPOSE_GKP_ARGS ArgNames({"order", "K", "P"})->ArgsProduct({{0, 1}, {1, 4, 10, 16}, {1, 2, 3}})
BENCHMARK_TEMPLATE(BM_generic_KP, double)->BIPOSE_GKP_ARGS->Unit(benchmark::kMicrosecond)->Apply(add_max);
BENCHMARK_TEMPLATE(BM_generic_KP, float)->BIPOSE_GKP_ARGS->Unit(benchmark::kMicrosecond)->Apply(add_max);
BENCHMARK_TEMPLATE(BM_straightforward_generic, double)->ArgNames({"order", "P"})->ArgsProduct({{0, 1}, {1, 2, 3}})->Unit(benchmark::kMicrosecond)->Apply(add_max);
BENCHMARK_TEMPLATE(BM_straightforward_generic, float)->ArgNames({"order", "P"})->ArgsProduct({{0, 1}, {1, 2, 3}})->Unit(benchmark::kMicrosecond)->Apply(add_max);
BENCHMARK_TEMPLATE(BM_load, double)->ArgNames({"order", "K"})->ArgsProduct({{0, 1}, {10, 16}})->Unit(benchmark::kMicrosecond)->Apply(add_max);
BENCHMARK_TEMPLATE(BM_load, float)->ArgNames({"order", "K"})->ArgsProduct({{0, 1}, {10, 16}})->Unit(benchmark::kMicrosecond)->Apply(add_max);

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
                      order_name(ReproductionOrder(o)), mv ? "moving" : "static", times_[rt],
                      times_[sf], times_[sf] / times_[rt]);
        }
    std::printf("\nspeed-up of bipose::evaluate (generic path, K = 10, frame 0 moving) over the straightforward evaluation:\n");
    for (const char* s : {"double", "float"})
      for (int o = 0; o < 2; ++o)
        for (int P = 1; P <= 3; ++P) {
          const std::string rt = std::string("BM_generic_KP<") + s + ">/order:" + std::to_string(o) + "/K:10/P:" + std::to_string(P);
          const std::string sf = std::string("BM_straightforward_generic<") + s + ">/order:" + std::to_string(o) + "/P:" + std::to_string(P);
          if (!times_.count(rt) || !times_.count(sf)) continue;
          std::printf("  %-6s %-16s P %d  runtime %8.3f us  straightforward %8.3f us (CPU)  ratio %6.1fx\n", s,
                      order_name(ReproductionOrder(o)), P, times_[rt], times_[sf], times_[sf] / times_[rt]);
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
