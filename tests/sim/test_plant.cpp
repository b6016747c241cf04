// Done-when tests of the plant (docs/simulation.md): gravity compensation holds still,
// the free-space step follows the ideal unit-mass system, the closed chain
// stays assembled through a perturbation.
#include <catch2/catch.hpp>

#include <cmath>

#include "bipose/core/attractor.hpp"
#include "bipose/sim/plant.hpp"

using namespace bipose;
using namespace bipose::sim;

namespace {

PlantConfig pure_gravity_comp() {
  PlantConfig c;
  c.posture_kp = 0.0;  // no posture servo: only the loop-consistent gravity compensation
  c.posture_kd = 0.0;
  return c;
}

bool place_nominal(Plant& plant) {
  const SweepTask task(plant.config().geometry);
  Vec7 ql, qr;
  if (!task.start_configuration(plant.config().geometry.nominal_object, ql, qr)) return false;
  return plant.set_configuration(ql, qr);
}

// Ideal unit-mass response x'' = kp (xh - x) - kv x' to a unit step, Euler-free
// (fine RK4), sampled every `dt`.
struct StepMetrics {
  double overshoot = 0;  // max(x) - 1
  double settling = 0;   // last time |x - 1| > 2 %
};
template <class F>
StepMetrics metrics_of(F&& x_at, double T, double dt) {
  StepMetrics m;
  for (double t = 0; t <= T; t += dt) {
    const double x = x_at(t);
    m.overshoot = std::max(m.overshoot, x - 1.0);
    if (std::abs(x - 1.0) > 0.02) m.settling = t;
  }
  return m;
}
std::vector<double> ideal_step(double kp, double kv, double T, double dt) {
  std::vector<double> out;
  double x = 0, v = 0;
  const int sub = 100;
  const double h = dt / sub;
  for (double t = 0; t <= T + 1e-12; t += dt) {
    out.push_back(x);
    for (int i = 0; i < sub; ++i) {
      auto f = [&](double xx, double vv) { return kp * (1 - xx) - kv * vv; };
      const double k1x = v, k1v = f(x, v);
      const double k2x = v + 0.5 * h * k1v, k2v = f(x + 0.5 * h * k1x, v + 0.5 * h * k1v);
      const double k3x = v + 0.5 * h * k2v, k3v = f(x + 0.5 * h * k2x, v + 0.5 * h * k2v);
      const double k4x = v + h * k3v, k4v = f(x + h * k3x, v + h * k3v);
      x += h / 6 * (k1x + 2 * k2x + 2 * k3x + k4x);
      v += h / 6 * (k1v + 2 * k2v + 2 * k3v + k4v);
    }
  }
  return out;
}

}  // namespace

TEST_CASE("gravity compensation holds both arms and the broom still", "[sim]") {
  Plant plant(pure_gravity_comp());
  REQUIRE(place_nominal(plant));
  const ArmState l0 = plant.arm(ArmId::left), r0 = plant.arm(ArmId::right);
  const Vec3<double> h0 = plant.broom_head();
  double drift = 0;
  while (plant.time() < 5.0 - 1e-9) {
    plant.step();
    if (plant.ticks() % 100 == 0) {
      drift = std::max({drift, (plant.arm(ArmId::left).p - l0.p).norm(), (plant.arm(ArmId::right).p - r0.p).norm(),
                        (plant.broom_head() - h0).norm()});
    }
  }
  drift = std::max({drift, (plant.arm(ArmId::left).p - l0.p).norm(), (plant.arm(ArmId::right).p - r0.p).norm(),
                    (plant.broom_head() - h0).norm()});
  const double ang = std::max(quat_angle(plant.arm(ArmId::left).q, l0.q), quat_angle(plant.arm(ArmId::right).q, r0.q));
  WARN("gravity-compensation drift over 5 s: " << drift * 1e3 << " mm (hands and broom head), " << ang << " rad");
  CHECK(drift < 1e-3);
  CHECK(ang < 1e-3);
  CHECK(plant.constraint_error() < 1e-6);
}

TEST_CASE("free-space attractor step follows the ideal unit-mass system (paper gains)", "[sim]") {
  PlantConfig cfg;
  cfg.broom = false;  // free space: two free arms
  Plant plant(cfg);
  REQUIRE(place_nominal(plant));
  const ArmGains<double> gains[2] = {paper_gains_left<double>(), paper_gains_right<double>()};
  const ArmState s0[2] = {plant.arm(ArmId::left), plant.arm(ArmId::right)};
  // Attractor steps: 5 cm along x2 (left) / x1 (right), 0.2 rad about x3 (both).
  const Vec3<double> dir[2] = {Vec3<double>(0, 1, 0), Vec3<double>(1, 0, 0)};
  const double step_p = 0.05, step_a = 0.2;
  Pose<double> step_to[2];
  for (int a = 0; a < 2; ++a) {
    step_to[a].p = s0[a].p + step_p * dir[a];
    step_to[a].q = qmul(qexp<double>(Vec3<double>(0, 0, 0.5 * step_a)), s0[a].q);
  }
  const double T = 1.5, dt = 1e-3;
  std::vector<double> pos[2], ang[2];
  while (plant.time() < T - 1e-9) {
    for (int a = 0; a < 2; ++a) {
      const ArmState s = plant.arm(ArmId(a));
      pos[a].push_back((s.p - s0[a].p).dot(dir[a]) / step_p);
      ang[a].push_back(quat_error(s.q, s0[a].q)[2] / step_a);
    }
    command_toward(plant, gains, step_to);
    plant.step();
  }
  for (int a = 0; a < 2; ++a) {
    const auto ip = ideal_step(gains[a].kp[0], gains[a].kv[0], T, dt);
    const auto io = ideal_step(gains[a].ko[0], gains[a].kw[0], T, dt);
    auto at = [&](const std::vector<double>& v) { return [&v, dt](double t) { return v[std::min(v.size() - 1, size_t(t / dt + 0.5))]; }; };
    const StepMetrics mp = metrics_of(at(pos[a]), T - dt, dt), ip_m = metrics_of(at(ip), T - dt, dt);
    const StepMetrics mo = metrics_of(at(ang[a]), T - dt, dt), io_m = metrics_of(at(io), T - dt, dt);
    double err_p = 0, err_o = 0;
    for (size_t i = 0; i < pos[a].size(); ++i) {
      err_p = std::max(err_p, std::abs(pos[a][i] - ip[i]));
      err_o = std::max(err_o, std::abs(ang[a][i] - io[i]));
    }
    WARN((a == 0 ? "left" : "right") << " step: position overshoot " << mp.overshoot << " (ideal " << ip_m.overshoot
                                     << "), settling " << mp.settling << " s (ideal " << ip_m.settling
                                     << "), max |x - ideal| " << err_p << "; orientation overshoot " << mo.overshoot
                                     << " (ideal " << io_m.overshoot << "), settling " << mo.settling << " s (ideal "
                                     << io_m.settling << "), max err " << err_o);
    CHECK(std::abs(mp.overshoot - ip_m.overshoot) < 0.1);
    CHECK(std::abs(mp.settling - ip_m.settling) < 0.1 * ip_m.settling);
    CHECK(std::abs(mo.overshoot - io_m.overshoot) < 0.1);
    CHECK(std::abs(mo.settling - io_m.settling) < 0.1 * io_m.settling);
    CHECK(err_p < 0.1);
    CHECK(err_o < 0.1);
  }
}

TEST_CASE("the closed chain stays assembled through a perturbation", "[sim]") {
  Plant plant;  // posture servo on, broom on
  REQUIRE(place_nominal(plant));
  const ArmGains<double> gains[2] = {paper_gains_left<double>(), paper_gains_right<double>()};
  const ArmState s0[2] = {plant.arm(ArmId::left), plant.arm(ArmId::right)};
  // The paper's perturbation: a force along -x2 and a torque about x3 on the right end-effector.
  Perturbation p;
  p.arm = ArmId::right;
  p.t0 = 0.2;
  p.t1 = 1.0;
  p.force = Vec3<double>(0, -30, 0);
  p.torque = Vec3<double>(0, 0, 0.05);
  p.mode = PerturbMode::physical;  // a real force on the end-effector body
  plant.set_perturbations({p});
  double max_err = 0, max_disp = 0;
  const Pose<double> hold[2] = {{s0[0].p, s0[0].q}, {s0[1].p, s0[1].q}};
  while (plant.time() < 1.5 - 1e-9) {
    command_toward(plant, gains, hold);
    plant.step();
    max_err = std::max(max_err, plant.constraint_error());
    max_disp = std::max(max_disp, (plant.arm(ArmId::right).p - s0[1].p).norm());
  }
  WARN("perturbation: right end-effector displaced up to " << max_disp * 1e3 << " mm, grip constraint error up to "
                                                          << max_err << " m");
  CHECK(max_disp > 0.005);  // the perturbation did something
  CHECK(max_err < 1e-6);
}
