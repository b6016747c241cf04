// One control tick of the Simbody plant (sim/): control law
// (damped pseudo-inverse, null-space posture PD, loop-consistent inverse
// dynamics of the closed chain with the broom) plus the error-controlled
// integration of 1 ms, for both integrators. The arms hold their start poses
// of the nominal sweep under the paper's gains (commands computed from the
// measured state each tick, as the control loop does), after 20 warm-up ticks.
//
// This is the only bench file that touches the plant: it includes only the
// Simbody-free facade bipose/sim/plant.hpp; Simbody itself is compiled into
// bipose_sim_plant (sim/src/plant.cpp, with bipose_simbody's -UNDEBUG).
//
//   build/h-bench/bench/bench_sim --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>

#include "bench_common.hpp"
#include "bipose/core/attractor.hpp"
#include "bipose/sim/plant.hpp"
#include "bipose/sim/sweep_task.hpp"

namespace {

using namespace bipose;
using namespace bipose::sim;

void BM_PlantStep(benchmark::State& state) {
  PlantConfig cfg;
  cfg.integrator = state.range(0) == 0 ? IntegratorKind::runge_kutta_merson : IntegratorKind::semi_explicit_euler2;
  Plant plant(cfg);
  const SweepTask task(cfg.geometry);
  Vec7 ql, qr;
  if (!task.start_configuration(cfg.geometry.nominal_object, ql, qr) || !plant.set_configuration(ql, qr)) {
    state.SkipWithError("cannot place the arms at the start of the nominal sweep");
    return;
  }
  const ArmGains<double> gains[2] = {paper_gains_left<double>(), paper_gains_right<double>()};
  const ArmState s0[2] = {plant.arm(ArmId::left), plant.arm(ArmId::right)};
  const Pose<double> hold[2] = {{s0[0].p, s0[0].q}, {s0[1].p, s0[1].q}};
  auto control_tick = [&] {
    command_toward(plant, gains, hold);
    plant.step();
  };
  for (int i = 0; i < 20; ++i) control_tick();  // warm-up: the first steps realise Simbody's caches
  const std::int64_t steps0 = plant.integrator_steps();
  for (auto _ : state) control_tick();
  state.counters["integrator_steps_per_tick"] =
      benchmark::Counter(double(plant.integrator_steps() - steps0), benchmark::Counter::kAvgIterations);
  bipose_bench::worst_call(state, 200, [&](int) { control_tick(); });
  state.counters["constraint_error"] = plant.constraint_error();
  state.SetLabel(state.range(0) == 0 ? "runge-kutta-merson" : "semi-explicit-euler2");
}
BENCHMARK(BM_PlantStep)->ArgName("integrator")->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond)->Apply(bipose_bench::add_max);

}  // namespace

BENCHMARK_MAIN();
