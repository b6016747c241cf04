#include <catch2/catch.hpp>
#include <cmath>

#include "bipose/core/attractor.hpp"

using namespace bipose;

namespace {
// A smooth demonstration: position and orientation as analytic functions of t.
Vec3<double> pos(double t) { return Vec3<double>(0.3 * std::sin(t), 0.2 * std::cos(2 * t), 0.1 * t * t); }
Vec3<double> vel(double t) { return Vec3<double>(0.3 * std::cos(t), -0.4 * std::sin(2 * t), 0.2 * t); }
Vec3<double> acc(double t) { return Vec3<double>(-0.3 * std::sin(t), -0.8 * std::cos(2 * t), 0.2); }
Quat<double> ori(double t) {
  return qmul(qexp(Vec3<double>(0.3 * std::sin(t), 0.2 * t, 0.1 * std::cos(1.5 * t))), Quat<double>(0.5, 0.5, -0.5, 0.5));
}
// World-frame angular velocity 2 de/dt * e-bar, by a 4th-order central difference.
Vec3<double> omega(double t) {
  const double h = 1e-3;
  const Quat<double> de = (-ori(t + 2 * h) + 8 * ori(t + h) - 8 * ori(t - h) + ori(t - 2 * h)) / (12 * h);
  return (2.0 * qmul(de, qconj(ori(t)))).tail<3>();
}
Vec3<double> omega_dot(double t) {
  const double h = 1e-3;
  return (-omega(t + 2 * h) + 8 * omega(t + h) - 8 * omega(t - h) + omega(t - 2 * h)) / (12 * h);
}
}  // namespace

TEST_CASE("eq. (5) driven by the eq. (6) attractor reproduces the trajectory", "[attractor]") {
  for (const ArmGains<double>& gains : {paper_gains_left<double>(), paper_gains_right<double>()}) {
    Vec3<double> x = pos(0), v = vel(0);
    const double dt = 1e-3;
    double worst = 0;
    auto f = [&](double t, const Vec3<double>& xx, const Vec3<double>& vv) {
      return position_command(gains, position_attractor(gains, pos(t), vel(t), acc(t)), xx, vv);
    };
    for (int i = 0; i < 3000; ++i) {  // RK4 over 3 s
      const double t = i * dt;
      const Vec3<double> a1 = f(t, x, v);
      const Vec3<double> a2 = f(t + dt / 2, x + dt / 2 * v, v + dt / 2 * a1);
      const Vec3<double> a3 = f(t + dt / 2, x + dt / 2 * (v + dt / 2 * a1), v + dt / 2 * a2);
      const Vec3<double> a4 = f(t + dt, x + dt * (v + dt / 2 * a2), v + dt * a3);
      x += dt / 6 * (v + 2 * (v + dt / 2 * a1) + 2 * (v + dt / 2 * a2) + (v + dt * a3));
      v += dt / 6 * (a1 + 2 * a2 + 2 * a3 + a4);
      worst = std::max(worst, (x - pos(t + dt)).norm());
    }
    REQUIRE(worst < 1e-7);
  }
  // And a wrong gain pair used for the attractor does NOT give the trajectory back.
  ArmGains<double> g = paper_gains_left<double>(), wrong = paper_gains_right<double>();
  const Vec3<double> xh = position_attractor(wrong, pos(1.0), vel(1.0), acc(1.0));
  REQUIRE((position_command(g, xh, pos(1.0), vel(1.0)) - acc(1.0)).norm() > 1e-3);
}

TEST_CASE("eq. (7) driven by the eq. (8) attractor reproduces the orientation", "[attractor]") {
  const ArmGains<double> gains = paper_gains_left<double>();
  // At each instant (7) applied to (8) returns the demonstrated angular acceleration.
  for (double t = 0.0; t < 3.0; t += 0.37) {
    const Quat<double> eh = orientation_attractor(gains, ori(t), omega(t), omega_dot(t));
    REQUIRE(std::abs(eh.norm() - 1.0) < 1e-14);
    REQUIRE((orientation_command(gains, eh, ori(t), omega(t)) - omega_dot(t)).norm() < 1e-9);
  }
  // Closed-loop integration (RK4 on e and w, de/dt = 1/2 [0, w] * e).
  Quat<double> e = ori(0);
  Vec3<double> w = omega(0);
  const double dt = 1e-3;
  double worst = 0;
  auto wdot = [&](double t, const Quat<double>& ee, const Vec3<double>& ww) {
    return orientation_command(gains, orientation_attractor(gains, ori(t), omega(t), omega_dot(t)), ee.normalized(), ww);
  };
  auto edot = [](const Quat<double>& ee, const Vec3<double>& ww) {
    return Quat<double>(0.5 * qmul(Quat<double>(0, ww[0], ww[1], ww[2]), ee));
  };
  for (int i = 0; i < 2000; ++i) {
    const double t = i * dt;
    const Vec3<double> k1w = wdot(t, e, w);
    const Quat<double> k1e = edot(e, w);
    const Vec3<double> k2w = wdot(t + dt / 2, e + dt / 2 * k1e, w + dt / 2 * k1w);
    const Quat<double> k2e = edot(e + dt / 2 * k1e, w + dt / 2 * k1w);
    const Vec3<double> k3w = wdot(t + dt / 2, e + dt / 2 * k2e, w + dt / 2 * k2w);
    const Quat<double> k3e = edot(e + dt / 2 * k2e, w + dt / 2 * k2w);
    const Vec3<double> k4w = wdot(t + dt, e + dt * k3e, w + dt * k3w);
    const Quat<double> k4e = edot(e + dt * k3e, w + dt * k3w);
    w += dt / 6 * (k1w + 2 * k2w + 2 * k3w + k4w);
    e += dt / 6 * (k1e + 2 * k2e + 2 * k3e + k4e);
    e.normalize();
    worst = std::max(worst, quat_angle(e, ori(t + dt)));
  }
  REQUIRE(worst < 1e-6);
}

TEST_CASE("orientation command takes the shortest path for either attractor sign", "[attractor]") {
  const ArmGains<double> g = paper_gains_right<double>();
  const Quat<double> e = qexp(Vec3<double>(0.1, 0.2, -0.3));
  const Quat<double> eh = qexp(Vec3<double>(-0.2, 0.4, 0.1));
  const Vec3<double> w(0.1, 0, 0);
  const Vec3<double> a = orientation_command(g, eh, e, w), b = orientation_command(g, Quat<double>(-eh), e, w);
  REQUIRE((a - b).norm() < 1e-12);
  REQUIRE((orientation_command(g, eh, Quat<double>(-e), w) - a).norm() < 1e-12);
}
