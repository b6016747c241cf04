// Regression tests of the plant findings of the reliability work
// (docs/reliability.md, "Findings"), in the Simbody plant.
#include <catch2/catch.hpp>
#include <cmath>
#include <stdexcept>

#include "sim_rig.hpp"

using namespace bipose;
using namespace bipose_rel;

// R8 (found by the long run): with the sweep area at (0.7769, -0.0034) and yaw
// 12.5 deg (inside the demonstrations' spread), the end of the sweep takes the
// left hand to the edge of the left WAM's reach: the smallest singular value
// of its end-effector Jacobian falls from ~0.09 to 0.004 at 6.87 s. The plant's
// task-space controller used a practically undamped pseudo-inverse (1e-10),
// so the bounded commanded accelerations became joint accelerations ~ 1/s_min:
// joint speeds 1 -> 418 rad/s within 10 ms, and Simbody stopped with "Unable to
// advance time past 6.88". Fixed in sim/src/plant.cpp: a singularity-robust
// (damped least-squares) inverse, damping only singular values below
// PlantConfig::singular_eps. Was: `bipose sim tests/reliability/data/sweep_k10p2.bpm
// --object-pose 0.7769,-0.0034,0,0.994075,0,0,0.108697`.
TEST_CASE("R8: the sweep that reaches the left arm's workspace boundary completes, grip held, tracking bounded",
          "[reliability][regression][sim]") {
  const Pose<double> obj{Vec3<double>(0.7769, -0.0034, 0.0), Quat<double>(0.994075, 0, 0, 0.108697).normalized()};
  SimSession k(obj);
  Session<SimPlant>& s = *k.s;
  int failed_at = -1;
  try {
    s.run(8000);
  } catch (const std::exception& e) {
    failed_at = int(s.rec.size());
    INFO("plant failure at tick " << failed_at << ": " << e.what());
    CHECK(false);
  }
  REQUIRE(failed_at < 0);
  int not_ok = 0;
  for (const TickRecord& r : s.rec) not_ok += r.status != Status::ok || r.state != LoopState::running;
  CHECK(not_ok == 0);
  // The window that used to fail (6.8-7.1 s): the hand lags its attractor at
  // the boundary, by at most a few cm (measured 4.1 cm; 1.3 cm before it).
  const double worst = s.max_track(0, 8000), late = s.max_track(6800, 7100);
  INFO("max tracking error " << worst << " m (6.8-7.1 s: " << late << " m)");
  CHECK(worst < 0.05);
  CHECK(k.max_grip() < 1e-6);
  s.expect_never_nan();
}
