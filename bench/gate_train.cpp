// Driver for the host instruction-count gate (scripts/bench_gate.py): a short,
// fixed training run through bipose_train on synthetic bimanual demonstrations
// (bench/synthetic_demos.hpp, shared with bench_train.cpp):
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
#include <vector>

#include "bipose/train/bimanual.hpp"
#include "bipose/train/tpgmm.hpp"
#include "synthetic_demos.hpp"

int main(int argc, char** argv) {
  if (argc != 5) {
    std::fprintf(stderr, "usage: gate_train DEMOS SECONDS K ITERS\n");
    return 2;
  }
  const int demos = std::atoi(argv[1]);
  const double seconds = std::atof(argv[2]);
  bipose::train::EMOptions o;
  o.K = std::atoi(argv[3]);
  o.max_iter = std::atoi(argv[4]);
  o.min_iter = o.max_iter;
  o.tol = 0.0;  // exactly max_iter iterations
  std::vector<bipose::train::BimanualDemo> d = bipose_bench::synthetic_demos(demos, seconds, 100.0);
  CALLGRIND_TOGGLE_COLLECT;
  bipose::train::HemisphereRefs refs;
  bipose::train::Warnings w;
  const bipose::train::TPData data = bipose::train::preprocess_bimanual(d, bipose::train::BimanualOptions{}, refs, w);
  const bipose::train::EMResult r = bipose::train::train_tpgmm(data, o);
  CALLGRIND_TOGGLE_COLLECT;
  std::printf("samples %d iterations %d loglik %.6f\n", data.N(), r.iterations, r.loglik);
  return std::isfinite(r.loglik) ? 0 : 1;
}
