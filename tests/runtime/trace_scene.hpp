// Test helpers of the covariance and impedance tests: a scene from the
// target trace and a bitwise comparison of tick outputs.
#pragma once

#include <cstring>

#include "bipose/runtime/types.hpp"
#include "trace.hpp"

namespace bipose_test {

struct Scene {
  double t = 0;
  bipose::Pose<double> left, right, object;
};

inline Scene trace_scene(int row) {
  const float* r = bipose_target::kTrace + row * bipose_target::kTraceCols;
  Scene s;
  s.t = r[0];
  s.left.p = bipose::Vec3<double>(r[1], r[2], r[3]);
  s.left.q = bipose::Quat<double>(r[4], r[5], r[6], r[7]).normalized();
  s.right.p = bipose::Vec3<double>(r[14], r[15], r[16]);
  s.right.q = bipose::Quat<double>(r[17], r[18], r[19], r[20]).normalized();
  s.object.p = bipose::Vec3<double>(r[27], r[28], r[29]);
  s.object.q = bipose::Quat<double>(r[30], r[31], r[32], r[33]).normalized();
  return s;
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
