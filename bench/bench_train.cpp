// Training speed (issue 3): 4 demonstrations x 8 s at 100 Hz, D = 15, K = 10,
// P = 2, EM to convergence with the default semantics; plus preprocessing and
// one host reproduction step (pbdlib-matlab in Octave: ~3 ms per step).
#include <benchmark/benchmark.h>

#include <cmath>

#include "bipose/train/bimanual.hpp"
#include "bipose/train/reproduce.hpp"
#include "bipose/train/tpgmm.hpp"

namespace {

using bipose::Pose;
using bipose::Quat;
using bipose::Vec3;

// Smooth sweeping-like motions (the same family as tests/train's generator).
std::vector<bipose_train::BimanualDemo> make_demos(int demos = 4, double duration = 8.0, double rate = 100.0) {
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

struct Prepared {
  bipose_train::TPData data;
  bipose_train::HemisphereRefs refs;
  std::vector<bipose_train::BimanualDemo> demos;
  Prepared() {
    demos = make_demos();
    bipose_train::Warnings w;
    data = bipose_train::preprocess_bimanual(demos, bipose_train::BimanualOptions{}, refs, w);
  }
};

const Prepared& prepared() {
  static const Prepared p;
  return p;
}

void BM_TrainBimanual_4x8s_100Hz_K10_P2(benchmark::State& state) {
  const Prepared& p = prepared();
  bipose_train::EMOptions o;
  o.K = 10;
  int iterations = 0;
  for (auto _ : state) {
    bipose_train::EMResult r = bipose_train::train_tpgmm(p.data, o);
    iterations = r.iterations;
    benchmark::DoNotOptimize(r.loglik);
  }
  state.counters["em_iterations"] = iterations;
  state.counters["samples"] = p.data.N();
}
BENCHMARK(BM_TrainBimanual_4x8s_100Hz_K10_P2)->Unit(benchmark::kMillisecond);

void BM_EMIteration_K10_P2(benchmark::State& state) {
  const Prepared& p = prepared();
  bipose_train::TPGMM m = bipose_train::init_time_based(p.data, 10, 1e-4);
  Eigen::MatrixXd gamma;
  for (auto _ : state) {
    benchmark::DoNotOptimize(bipose_train::e_step(p.data, m, &gamma));
    bipose_train::m_step(p.data, gamma, 1e-4, m);
  }
}
BENCHMARK(BM_EMIteration_K10_P2)->Unit(benchmark::kMillisecond);

void BM_PreprocessBimanual_4x8s(benchmark::State& state) {
  const std::vector<bipose_train::BimanualDemo> demos = make_demos();
  for (auto _ : state) {
    std::vector<bipose_train::BimanualDemo> d = demos;
    bipose_train::HemisphereRefs refs;
    bipose_train::Warnings w;
    bipose_train::TPData data = bipose_train::preprocess_bimanual(d, bipose_train::BimanualOptions{}, refs, w);
    benchmark::DoNotOptimize(data.X[0].data());
  }
}
BENCHMARK(BM_PreprocessBimanual_4x8s)->Unit(benchmark::kMillisecond);

void BM_HostReproductionStep_K10_P2(benchmark::State& state) {
  const Prepared& p = prepared();
  bipose_train::EMOptions o;
  o.K = 10;
  const bipose_train::EMResult r = bipose_train::train_tpgmm(p.data, o);
  bipose_train::BimanualOptions bo;
  const bipose::ModelInfo info = bipose_train::bimanual_info(bo, p.refs);
  const auto& d = p.demos[1];
  std::size_t n = 0;
  const auto order = state.range(0) == 0 ? bipose_train::Order::product_then_gmr : bipose_train::Order::gmr_then_product;
  for (auto _ : state) {
    const auto y = bipose_train::reproduce_bimanual(r.model, info, d.t[n], d.left[n], d.right[n], d.object[n], order);
    benchmark::DoNotOptimize(y.mu.data());
    n = (n + 1) % d.size();
  }
  state.SetLabel(bipose_train::order_name(order));
}
BENCHMARK(BM_HostReproductionStep_K10_P2)->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
