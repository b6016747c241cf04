// Driver for the host instruction-count gate (scripts/bench_gate.py): a short,
// fixed training run through bipose_train on synthetic bimanual demonstrations
// (the smooth sweeping family of bench_train.cpp, object frame per demo):
// preprocessing (differentiation, attractors, task frames) then time-based
// init and EM with tol = 0, so exactly ITERS iterations run. Under
// `valgrind --tool=callgrind --collect-atstart=no` only preprocessing + EM are
// collected (CALLGRIND_TOGGLE_COLLECT): generating the demos is not counted.
//
//   gate_train DEMOS SECONDS K ITERS      (100 Hz, P = 2)
//
// Prints "samples N iterations I loglik L" (exit 0).
#include <valgrind/callgrind.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>

#include "bipose/train/bimanual.hpp"
#include "bipose/train/tpgmm.hpp"

namespace {

using bipose::Pose;
using bipose::Quat;
using bipose::Vec3;

std::vector<bipose_train::BimanualDemo> make_demos(int demos, double duration, double rate) {
  std::vector<bipose_train::BimanualDemo> out;
  const Quat<double> ql0 = bipose::qexp<double>(Vec3<double>(0.0, 0.6, 0.0));
  const Quat<double> qr0 = bipose::qexp<double>(Vec3<double>(0.15, 0.7, 0.0));
  for (int d = 0; d < demos; ++d) {
    bipose_train::BimanualDemo demo;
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

}  // namespace

int main(int argc, char** argv) {
  if (argc != 5) {
    std::fprintf(stderr, "usage: gate_train DEMOS SECONDS K ITERS\n");
    return 2;
  }
  const int demos = std::atoi(argv[1]);
  const double seconds = std::atof(argv[2]);
  bipose_train::EMOptions o;
  o.K = std::atoi(argv[3]);
  o.max_iter = std::atoi(argv[4]);
  o.min_iter = o.max_iter;
  o.tol = 0.0;  // exactly max_iter iterations
  std::vector<bipose_train::BimanualDemo> d = make_demos(demos, seconds, 100.0);
  CALLGRIND_TOGGLE_COLLECT;
  bipose_train::HemisphereRefs refs;
  bipose_train::Warnings w;
  const bipose_train::TPData data = bipose_train::preprocess_bimanual(d, bipose_train::BimanualOptions{}, refs, w);
  const bipose_train::EMResult r = bipose_train::train_tpgmm(data, o);
  CALLGRIND_TOGGLE_COLLECT;
  std::printf("samples %d iterations %d loglik %.6f\n", data.N(), r.iterations, r.loglik);
  return std::isfinite(r.loglik) ? 0 : 1;
}
