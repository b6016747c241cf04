// Every core call allocates nothing: counted through global operator new and
// (outside ASan) malloc itself.
#include <catch2/catch.hpp>

#include <cstdlib>
#include <new>

#include "bipose/testkit/alloc_counter.hpp"
#include "bipose/core/attractor.hpp"
#include "bipose/core/frames.hpp"
#include "bipose/core/linalg.hpp"
#include "bipose/core/mixture.hpp"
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
    // The Gaussian operations on la:: (a product's precision factored and
    // solved, then conditioned on the input) and the mixture weights.
    constexpr int nd = bimanual::D;
    la::PackedSym<double, nd> lam{};
    double eta[nd], inv_diag[nd], u[nd - 1], v[nd - 1], schur = 0.0, uv = 0.0;
    for (int r = 0; r < nd; ++r) {
      lam.v[la::pidx(r, r)] = 3.0;
      eta[r] = 0.1 * r;
    }
    la::PackedSym<double, nd> cond = lam;
    REQUIRE(la::condition_on_first<0>(cond.data(), eta, nd - 1, inv_diag, u, v, schur, &uv));
    REQUIRE(la::cholesky<nd>(lam.data(), nd, inv_diag));
    la::solve<nd>(lam.data(), inv_diag, nd, eta);
    double lw[2] = {-1.0, -2.0};
    normalise_log_weights(2, lw);
    sink += eta[1] + schur + lw[0] + la::log_det(lam.data(), nd);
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
