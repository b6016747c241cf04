// Fault injection through the real control loop and runtime on the
// ideal unit-mass plant (fault_rig.hpp): fast and deterministic, so it also
// runs under ASan+UBSan. Every scenario runs with the double runtime and
// with the fixed-point one (Runtime, FixedRuntime). The same scenarios run in
// the Simbody plant in test_fault_injection_sim.cpp.
#include <catch2/catch.hpp>

#include "fault_scenarios.hpp"

using namespace bipose;
using namespace bipose_rel;

namespace {

template <class R>
struct KinSession {
  KinematicPlant plant;
  Pose<double> object{Vec3<double>(0.76, 0.0, 0.0), Quat<double>(1, 0, 0, 0)};
  std::unique_ptr<Session<KinematicPlant, R>> s;
  KinSession() {
    // Start guesses: the arms above the sweep area; refined to the model's start attractors.
    const Pose<double> l{Vec3<double>(0.45, 0.15, 0.45), Quat<double>(0, 1, 0, 0)};
    const Pose<double> r{Vec3<double>(0.45, -0.15, 0.65), Quat<double>(0, 1, 0, 0)};
    s = std::make_unique<Session<KinematicPlant, R>>(plant, object, l, r, [&](const Pose<double>& a, const Pose<double>& b) {
      plant.place(a, b);
      return true;
    });
  }
};

}  // namespace

TEMPLATE_TEST_CASE("fault injection (unit-mass plant): sensor dropout -> hold command at once, stale reading, recovery", "[reliability][faults]", Runtime, FixedRuntime) {
  KinSession<TestType> k;
  scenario_dropout(*k.s);
}

TEMPLATE_TEST_CASE("fault injection (unit-mass plant): a long dropout latches, reset() recovers", "[reliability][faults]", Runtime, FixedRuntime) {
  KinSession<TestType> k;
  scenario_long_dropout_latches(*k.s);
}

TEMPLATE_TEST_CASE("fault injection (unit-mass plant): NaN/Inf readings -> runtime safe output at once, recovery", "[reliability][faults]", Runtime, FixedRuntime) {
  KinSession<TestType> k;
  scenario_nan(*k.s);
}

TEMPLATE_TEST_CASE("fault injection (unit-mass plant): tick overruns are counted, reported and survived", "[reliability][faults]", Runtime, FixedRuntime) {
  KinSession<TestType> k;
  scenario_overrun(*k.s);
}

TEMPLATE_TEST_CASE("fault injection (unit-mass plant): object-frame jump -> safe output for the settle ticks, then the new frame", "[reliability][faults]", Runtime, FixedRuntime) {
  KinSession<TestType> k;
  scenario_object_jump(*k.s, 0.1);
}

TEMPLATE_TEST_CASE("fault injection (unit-mass plant): object frame missing -> the last one is reused", "[reliability][faults]", Runtime, FixedRuntime) {
  KinSession<TestType> k;
  scenario_object_missing(*k.s);
}

TEMPLATE_TEST_CASE("fault injection (unit-mass plant): model swap at run time (valid, corrupt, valid again)", "[reliability][faults]", Runtime, FixedRuntime) {
  KinSession<TestType> k;
  scenario_model_swap(*k.s);
}

TEMPLATE_TEST_CASE("fault injection (unit-mass plant): frozen sensor values are survived", "[reliability][faults]", Runtime, FixedRuntime) {
  KinSession<TestType> k;
  double err = 0;
  scenario_frozen(*k.s, err);
}

TEMPLATE_TEST_CASE("fault injection (unit-mass plant): NaN readings while latched: accelerations stay finite", "[reliability][faults]", Runtime, FixedRuntime) {
  KinSession<TestType> k;
  std::uint64_t nan_att = 0;
  scenario_nan_while_latched(*k.s, nan_att);
  CHECK(nan_att == 0);  // finding R5
}

TEMPLATE_TEST_CASE("fault injection (unit-mass plant): a task longer than the demonstration holds the end pose, no fault", "[reliability][faults][time_range]", Runtime, FixedRuntime) {
  KinSession<TestType> k;
  scenario_past_the_demonstration(*k.s, 20.0, 5.0, RuntimeFacts<TestType>::rest_tol);
}
