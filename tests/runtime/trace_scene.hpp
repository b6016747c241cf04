// Test helpers of the covariance and impedance tests: a scene from the
// target trace and a bitwise comparison of tick outputs.
#pragma once

#include <cstring>

#include "bipose/runtime/types.hpp"
#include "bipose/testkit/trace.hpp"

namespace bipose_test {

struct Scene {
  double t = 0;
  bipose::Pose<double> left, right, object;
};

inline Scene trace_scene(int row) {
  const bipose::TickInput<double> in = bipose_target::trace_input<double>(row);
  Scene s;
  s.t = in.t;
  s.left = bipose::Pose<double>{in.left.p, in.left.q.normalized()};
  s.right = bipose::Pose<double>{in.right.p, in.right.q.normalized()};
  s.object = bipose::Pose<double>{in.object.p, in.object.q.normalized()};
  return s;
}

/// A tick input at the scene, with a left linear and a right angular velocity
/// (the other velocities zero): the velocities enter only the commands.
inline bipose::TickInput<double> scene_input(const Scene& s, const bipose::Vec3<double>& left_v,
                                             const bipose::Vec3<double>& right_w) {
  bipose::TickInput<double> in;
  in.t = s.t;
  in.left.p = s.left.p;
  in.left.q = s.left.q;
  in.right.p = s.right.p;
  in.right.q = s.right.q;
  in.left.v = left_v;
  in.right.w = right_w;
  in.object = s.object;
  return in;
}

/// Every attractor, acceleration and the status, bit for bit.
template <class S>
inline bool bitwise_equal(const bipose::TickOutput<S>& a, const bipose::TickOutput<S>& b) {
  const bipose::ArmOutput<S>* x[2] = {&a.left, &a.right};
  const bipose::ArmOutput<S>* y[2] = {&b.left, &b.right};
  bool same = a.status == b.status;
  for (int i = 0; i < 2; ++i) {
    same = same && std::memcmp(x[i]->attractor_p.data(), y[i]->attractor_p.data(), 3 * sizeof(S)) == 0;
    same = same && std::memcmp(x[i]->attractor_q.data(), y[i]->attractor_q.data(), 4 * sizeof(S)) == 0;
    same = same && std::memcmp(x[i]->acc_lin.data(), y[i]->acc_lin.data(), 3 * sizeof(S)) == 0;
    same = same && std::memcmp(x[i]->acc_ang.data(), y[i]->acc_ang.data(), 3 * sizeof(S)) == 0;
  }
  return same;
}

}  // namespace bipose_test
