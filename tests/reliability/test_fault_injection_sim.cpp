// Fault injection through the control loop with the Simbody plant (two WAMs
// + broom) behind the HAL: the scenarios of fault_scenarios.hpp, plus the grip
// constraint (the load) held through each of them. Short: about 6 simulated
// seconds in all.
#include <catch2/catch.hpp>

#include "sim_rig.hpp"

using namespace bipose;
using namespace bipose_rel;

namespace {
constexpr double kGripTol = 1e-6;  // m (the closed chain stays assembled)
}

TEST_CASE("fault injection (Simbody): sensor dropout", "[reliability][faults][sim]") {
  SimSession k;
  scenario_dropout(*k.s);
  CHECK(k.max_grip() < kGripTol);
}

TEST_CASE("fault injection (Simbody): a long dropout latches, reset() recovers", "[reliability][faults][sim]") {
  SimSession k;
  scenario_long_dropout_latches(*k.s);
  CHECK(k.max_grip() < kGripTol);
}

TEST_CASE("fault injection (Simbody): NaN/Inf readings", "[reliability][faults][sim]") {
  SimSession k;
  scenario_nan(*k.s);
  CHECK(k.max_grip() < kGripTol);
}

TEST_CASE("fault injection (Simbody): tick overruns", "[reliability][faults][sim]") {
  SimSession k;
  scenario_overrun(*k.s);
  CHECK(k.max_grip() < kGripTol);
}

TEST_CASE("fault injection (Simbody): object-frame jump", "[reliability][faults][sim]") {
  SimSession k;
  scenario_object_jump(*k.s, 0.06);
  CHECK(k.max_grip() < kGripTol);
}

TEST_CASE("fault injection (Simbody): model swap at run time", "[reliability][faults][sim]") {
  SimSession k;
  scenario_model_swap(*k.s);
  CHECK(k.max_grip() < kGripTol);
}

TEST_CASE("fault injection (Simbody): frozen sensor values", "[reliability][faults][sim]") {
  SimSession k;
  double err = 0;
  scenario_frozen(*k.s, err);
  CHECK(k.max_grip() < kGripTol);
}

TEST_CASE("fault injection (Simbody): a task longer than the demonstration holds the end pose, grip held",
          "[reliability][faults][sim][time_range]") {
  SimSession k;
  scenario_past_the_demonstration(*k.s, 10.0, 1.0, 1e-3);
  CHECK(k.max_grip() < kGripTol);
}
