// Every core call allocates nothing: counted through global operator new and
// (outside ASan) malloc itself.
#include <catch2/catch.hpp>

#include <cstdlib>
#include <new>

#include "bipose/testkit/alloc_counter.hpp"
#include "bipose/core/attractor.hpp"
#include "bipose/core/frames.hpp"
#include "bipose/core/gaussian.hpp"
#include "bipose/core/gmr.hpp"
#include "bipose/core/model_file.hpp"

using namespace bipose;

TEST_CASE("the allocation counter sees allocations", "[alloc]") {
  bipose_test::AllocationScope scope;
  // Direct operator-new calls through a volatile pointer: a new-expression
  // pair may legally be elided by the optimiser.
  void* volatile p = ::operator new(16);
  ::operator delete(p);
  REQUIRE(scope.count() >= 1);
  if (bipose_test::malloc_hooked()) {
    const std::size_t before = scope.count();
    void* volatile m = std::malloc(8);
    std::free(m);
    REQUIRE(scope.count() == before + 1);
  }
}

TEST_CASE("core math allocates nothing", "[alloc]") {
  constexpr int DM = 15;
  using V = VecN<double, DM>;
  using M = MatN<double, DM>;
  std::uint8_t file[8192];
  bipose_test::AllocationScope scope;
  double sink = 0;
  {
    const Quat<double> a(0.5, 0.5, 0.5, 0.5), b = qexp(Vec3<double>(0.1, 0.2, 0.3));
    sink += qlog(qmul(a, b)).sum() + quat_angle(a, b) + slerp(a, b, 0.3).sum();
    sink += rotation_to_quat(quat_to_rotation(b)).sum() + qmatrix(a).sum();
    Pose<double> L, R, O;
    Frame<double, bimanual::D> f[2];
    bimanual_task_frames(2, L, R, O, f);
    sink += f[0].A.sum();
    V mus[2] = {V::Ones(DM), V::Zero(DM)};
    M precs[2] = {M::Identity(DM, DM), M::Identity(DM, DM) * 2.0};
    V mu;
    M sig, lam;
    gaussian_product<double, DM>(2, mus, precs, mu, sig, lam);
    double pri[2] = {0.5, 0.5}, w[2];
    V out;
    M cov;
    gmr_on_first<double, DM>(2, pri, mus, precs, 0.2, 1e-4, out, cov, w);
    Eigen::LLT<M> llt(sig);
    sink += log_gauss_llt(mu, mus[0], llt) + out.sum();
    const ArmGains<double> g = paper_gains_left<double>();
    sink += orientation_command(g, orientation_attractor(g, a, Vec3<double>::Ones(), Vec3<double>::Ones()), b,
                                Vec3<double>::Zero())
                .sum();
    // Model file write + read.
    ModelInfo info;
    info.D = 3;
    info.K = 2;
    info.P = 1;
    const double priors[2] = {0.25, 0.75};
    double mus3[6] = {0, 1, 2, 3, 4, 5};
    double sig3[18] = {};
    for (int k = 0; k < 2; ++k)
      for (int d = 0; d < 3; ++d) sig3[k * 9 + d * 3 + d] = 1.0 + d;
    std::size_t n = 0;
    REQUIRE(write_model(info, nullptr, priors, mus3, sig3, file, sizeof file, &n) == Status::ok);
    ModelView view;
    REQUIRE(read_model<16, 16, 4>(file, n, view) == Status::ok);
    sink += view.sigma(0, 1, 2, 2);
  }
  REQUIRE(scope.count() == 0);
  REQUIRE(sink != 0.0);
}
