// Test helper: ideal unit-mass, unit-inertia end-effectors, the system the
// commanded accelerations assume (eqs. 5 and 7), integrated at 1 kHz.
#pragma once

#include "bipose/core/frames.hpp"
#include "bipose/core/quaternion.hpp"
#include "bipose/runtime/types.hpp"

namespace bipose_test {

/// v += a dt, p += v dt, w += alpha dt, q = exp(w dt / 2) q (world-frame angular velocity).
class KinematicPlant {
 public:
  static constexpr double kTick = 1e-3;
  void place(const bipose::Pose<double>& l, const bipose::Pose<double>& r) {
    const bipose::Pose<double> p[2] = {l, r};
    for (int a = 0; a < 2; ++a) {
      arm_[a] = bipose::ArmMeasurement<double>{};
      arm_[a].p = p[a].p;
      arm_[a].q = p[a].q;
    }
  }
  bipose::ArmMeasurement<double> measure(int a) const { return arm_[a]; }
  void command(const bipose::TickOutput<double>& c) {
    acc_[0] = c.left.acc_lin;
    alpha_[0] = c.left.acc_ang;
    acc_[1] = c.right.acc_lin;
    alpha_[1] = c.right.acc_ang;
  }
  void step() {
    for (int a = 0; a < 2; ++a) {
      arm_[a].v += kTick * acc_[a];
      arm_[a].p += kTick * arm_[a].v;
      arm_[a].w += kTick * alpha_[a];
      arm_[a].q = bipose::qmul(bipose::qexp<double>(bipose::Vec3<double>(0.5 * kTick * arm_[a].w)), arm_[a].q).normalized();
    }
    t_ += kTick;
  }
  double time() const { return t_; }
  double grip_error() const { return 0.0; }

 private:
  bipose::ArmMeasurement<double> arm_[2];
  bipose::Vec3<double> acc_[2] = {bipose::Vec3<double>::Zero(), bipose::Vec3<double>::Zero()};
  bipose::Vec3<double> alpha_[2] = {bipose::Vec3<double>::Zero(), bipose::Vec3<double>::Zero()};
  double t_ = 0;
};

}  // namespace bipose_test
