// Synthetic bimanual demonstrations shared by bench/bench_train.cpp and
// bench/gate_train.cpp (one definition, so the wall-clock suite and the
// instruction-count gate train on the same data): smooth sweeping-like motions
// of both end-effectors (the same family as tests/train's generator), one
// object frame per demonstration, shifted and turned a little per demo.
#pragma once

#include <cmath>
#include <vector>

#include "bipose/core/quaternion.hpp"
#include "bipose/train/bimanual.hpp"

namespace bipose_bench {

/// `demos` demonstrations of `duration` seconds sampled at `rate` Hz.
inline std::vector<bipose::train::BimanualDemo> synthetic_demos(int demos = 4, double duration = 8.0,
                                                               double rate = 100.0) {
  using bipose::Pose;
  using bipose::Quat;
  using bipose::Vec3;
  std::vector<bipose::train::BimanualDemo> out;
  const Quat<double> ql0 = bipose::qexp<double>(Vec3<double>(0.0, 0.6, 0.0));
  const Quat<double> qr0 = bipose::qexp<double>(Vec3<double>(0.15, 0.7, 0.0));
  for (int d = 0; d < demos; ++d) {
    bipose::train::BimanualDemo demo;
    const int N = static_cast<int>(std::lround(duration * rate));
    Pose<double> obj;
    obj.p = Vec3<double>(0.9 + 0.05 * d, 0.1 - 0.1 * d, 0.0);
    obj.q = bipose::qexp<double>(Vec3<double>(0.0, 0.0, 0.5 * (0.15 * d - 0.2)));
    for (int n = 0; n < N; ++n) {
      const double t = n / rate;
      const double w = 2.0 * M_PI * t / 4.0 + 0.2 * d, e = 1.0 + 0.1 * d;
      Pose<double> l, r;
      l.p = Vec3<double>(0.5 + 0.15 * std::sin(w) * e, 0.25 + 0.05 * std::cos(w), 0.4 + 0.1 * std::sin(2 * w));
      r.p = Vec3<double>(0.55 + 0.12 * std::sin(w + 0.3), -0.2 + 0.06 * std::cos(w), 0.2 + 0.08 * std::sin(2 * w + 0.2));
      l.q = bipose::qmul(bipose::qexp<double>(0.5 * Vec3<double>(0.3 * std::sin(w), 0.2 * std::cos(w), 0.1 * t)), ql0);
      r.q = bipose::qmul(bipose::qexp<double>(0.5 * Vec3<double>(0.25 * std::cos(w), 0.3 * std::sin(w), -0.1 * t)), qr0);
      demo.t.push_back(t);
      demo.line.push_back(n + 2);
      demo.left.push_back(l);
      demo.right.push_back(r);
      demo.object.push_back(obj);
    }
    out.push_back(std::move(demo));
  }
  return out;
}

}  // namespace bipose_bench
