// The kernel layer (core/linalg.hpp) against Eigen's dense decompositions, an
// independent implementation: Cholesky, solves, log-determinant, inverse,
// congruences, the dense inverse, and the compile-time sizes (NC > 0)
// against the run-time ones bit for bit.
#include <catch2/catch.hpp>

#include <Eigen/Cholesky>
#include <Eigen/LU>
#include <random>

#include "bipose/core/linalg.hpp"
#include "bipose/testkit/packed.hpp"
#include "bipose/testkit/random_draws.hpp"

namespace {

using Mat = Eigen::MatrixXd;
using Vec = Eigen::VectorXd;

Mat random_spd(std::mt19937_64& g, int n) { return bipose_test::random_spd<Eigen::Dynamic>(g, n, 0.1, 3.0); }

using bipose_test::pack_lower;
using bipose_test::unpack_symmetric;

double rel(const Mat& a, const Mat& b) { return (a - b).norm() / b.norm(); }

}  // namespace

TEST_CASE("la: Cholesky, solves, log det and inverse agree with Eigen", "[linalg]") {
  std::mt19937_64 g(7);
  for (int n = 1; n <= 16; ++n) {
    const Mat A = random_spd(g, n);
    std::vector<double> a = pack_lower(A);
    std::vector<double> inv_diag(static_cast<std::size_t>(n));
    REQUIRE(bipose::la::cholesky<0>(a.data(), n, inv_diag.data()));
    const Eigen::LLT<Mat> llt(A);
    Mat L = Mat::Zero(n, n);
    for (int r = 0; r < n; ++r)
      for (int c = 0; c <= r; ++c) L(r, c) = a[std::size_t(bipose::la::pidx(r, c))];
    CHECK(rel(L, Mat(llt.matrixL())) < 1e-12);
    CHECK(bipose::la::log_det(a.data(), n) == Approx(std::log(A.determinant())).epsilon(1e-10));
    Vec b = Vec::LinSpaced(n, -1.0, 2.0), x = b;
    bipose::la::solve<0>(a.data(), inv_diag.data(), n, x.data());
    CHECK((A * x - b).norm() / b.norm() < 1e-10);
    std::vector<double> Z(a.size()), Ai(a.size());
    bipose::la::lower_inverse<0>(a.data(), inv_diag.data(), n, Z.data());
    bipose::la::lower_gram(Z.data(), n, Ai.data());
    CHECK(rel(unpack_symmetric(Ai.data(), n), A.inverse()) < 1e-10);
    Vec y(n);
    bipose::la::sym_mv(pack_lower(A).data(), n, b.data(), y.data());
    CHECK((y - A * b).norm() < 1e-12 * (A.norm() * b.norm()));
  }
}

TEST_CASE("la: compile-time sizes equal run-time sizes bit for bit, also on a trailing block", "[linalg]") {
  std::mt19937_64 g(11);
  constexpr int n = 14;
  const Mat A = random_spd(g, n + 1);
  std::vector<double> a0 = pack_lower(A), a1 = a0;
  double d0[n], d1[n];
  REQUIRE(bipose::la::cholesky<0, 1>(a0.data(), n, d0));
  REQUIRE(bipose::la::cholesky<n, 1>(a1.data(), n, d1));
  CHECK(a0 == a1);
  double x0[n], x1[n];
  for (int i = 0; i < n; ++i) x0[i] = x1[i] = std::sin(1.0 + i);
  bipose::la::solve<0, 1>(a0.data(), d0, n, x0);
  bipose::la::solve<n, 1>(a1.data(), d1, n, x1);
  for (int i = 0; i < n; ++i) CHECK(x0[i] == x1[i]);
  double z0[bipose::la::packed_size(n)], z1[bipose::la::packed_size(n)];
  bipose::la::lower_inverse<0, 1>(a0.data(), d0, n, z0);
  bipose::la::lower_inverse<n, 1>(a1.data(), d1, n, z1);
  for (int i = 0; i < bipose::la::packed_size(n); ++i) CHECK(z0[i] == z1[i]);
  // The trailing block's factor is that of A[1:, 1:].
  const Eigen::LLT<Mat> llt(A.bottomRightCorner(n, n));
  for (int r = 0; r < n; ++r)
    for (int c = 0; c <= r; ++c) CHECK(a0[std::size_t(bipose::la::pidx(1 + r, 1 + c))] == Approx(Mat(llt.matrixL())(r, c)).margin(1e-12));
}

TEST_CASE("la: refuses non-SPD, NaN and overflowing pivots", "[linalg]") {
  double inv[2];
  double neg[3] = {1.0, 2.0, 1.0};  // [[1, 2], [2, 1]]: indefinite
  CHECK_FALSE(bipose::la::cholesky<0>(neg, 2, inv));
  double nan[3] = {1.0, 0.0, std::nan("")};
  CHECK_FALSE(bipose::la::cholesky<2>(nan, 2, inv));
  double big[3] = {1e300, 0.0, 1.0};
  CHECK_FALSE(bipose::la::cholesky<0>(big, 2, inv));
}

TEST_CASE("la: congruences and the dense inverse agree with Eigen", "[linalg]") {
  std::mt19937_64 g(13);
  std::normal_distribution<double> nd(0.0, 1.0);
  for (int n = 1; n <= 15; ++n) {
    const Mat A = random_spd(g, n);
    Mat B(n, n);
    for (int r = 0; r < n; ++r)
      for (int c = 0; c < n; ++c) B(r, c) = nd(g);
    // Row-major copies of B.
    std::vector<double> Br(std::size_t(n * n)), W(std::size_t(n * n)), out(std::size_t(bipose::la::packed_size(n)));
    for (int r = 0; r < n; ++r)
      for (int c = 0; c < n; ++c) Br[std::size_t(r * n + c)] = B(r, c);
    bipose::la::congruence_t(pack_lower(A).data(), Br.data(), n, n, W.data(), out.data());
    CHECK(rel(unpack_symmetric(out.data(), n), B.transpose() * A * B) < 1e-12);
    // The same from A's lower-triangular factor Z = L^-1, L the Cholesky
    // factor of A^-1 (A = Z^T Z, as Model::load factors a precision), and Z x.
    {
      const Mat Zd = Mat(Eigen::LLT<Mat>(A.inverse()).matrixL()).inverse();  // lower, Z^T Z = A
      const std::vector<double> Z = pack_lower(Zd);  // the lower triangle
      const std::size_t un = static_cast<std::size_t>(n);
      std::vector<double> Y(un * un), fout(out.size()), x(un), y(un);
      bipose::la::factor_congruence(Z.data(), Br.data(), n, n, Y.data(), fout.data());
      CHECK(rel(unpack_symmetric(fout.data(), n), B.transpose() * A * B) < 1e-12);
      for (int i = 0; i < n; ++i) x[std::size_t(i)] = B(i, 0);  // no draw: the later cases keep their numbers
      bipose::la::lower_mv(Z.data(), n, x.data(), y.data());
      const Eigen::VectorXd yr = Zd * Eigen::Map<const Eigen::VectorXd>(x.data(), n);
      for (int i = 0; i < n; ++i) CHECK(std::abs(y[std::size_t(i)] - yr[i]) < 1e-12 * (1 + yr.norm()));
    }
    // W = L^-1 B, then W^T W = B^T A^-1 B.
    std::vector<double> a = pack_lower(A), inv_diag(static_cast<std::size_t>(n));
    REQUIRE(bipose::la::cholesky<0>(a.data(), n, inv_diag.data()));
    std::vector<double> Wl = Br;
    bipose::la::forward_rows(a.data(), inv_diag.data(), n, Wl.data(), n, n);
    bipose::la::gram_rows(Wl.data(), Wl.data(), n, n, n, out.data());
    CHECK(rel(unpack_symmetric(out.data(), n), B.transpose() * A.inverse() * B) < 1e-10);
    // Gauss-Jordan inverse against FullPivLU.
    std::vector<double> Bi(std::size_t(n * n)), G(std::size_t(2 * n * n));
    REQUIRE(bipose::la::invert(Br.data(), n, n, Bi.data(), G.data()));
    const Mat ref = Eigen::FullPivLU<Mat>(B).inverse();
    Mat got(n, n);
    for (int r = 0; r < n; ++r)
      for (int c = 0; c < n; ++c) got(r, c) = Bi[std::size_t(r * n + c)];
    CHECK(rel(got, ref) < 1e-9);
  }
  // Singular: a zero row, and rank-deficient by a repeated row.
  double S1[4] = {1.0, 2.0, 0.0, 0.0}, S2[9] = {1, 2, 3, 2, 4, 6, 0, 1, 1}, I[9], G[18];
  CHECK_FALSE(bipose::la::invert(S1, 2, 2, I, G));
  CHECK_FALSE(bipose::la::invert(S2, 3, 3, I, G));
  double Nn[4] = {1.0, std::nan(""), 0.0, 1.0};
  CHECK_FALSE(bipose::la::invert(Nn, 2, 2, I, G));
}

TEST_CASE("la: conditioning at a known first variable gives Eigen's conditional mean", "[linalg]") {
  std::mt19937_64 g(23);
  for (int o : {1, 3, 14}) {
    const Mat A = random_spd(g, o + 1);
    const Vec eta = Vec::LinSpaced(o + 1, -0.7, 1.3);
    const double t = 0.37;
    // y(t) = Lambda_yy^-1 (eta_y - Lambda_yt t), by Eigen's LLT.
    const Vec want = A.bottomRightCorner(o, o).llt().solve(eta.tail(o) - A.col(0).tail(o) * t);
    std::vector<double> a = pack_lower(A), b = a;
    const std::size_t uo = static_cast<std::size_t>(o);
    std::vector<double> z(uo), d(uo);
    REQUIRE(bipose::la::condition_at_first<0>(a.data(), eta.data(), o, t, d.data(), z.data()));
    bipose::la::backward<0, 1>(a.data(), d.data(), o, z.data());
    CHECK((Eigen::Map<const Vec>(z.data(), o) - want).norm() < 1e-12 * (1.0 + want.norm()));
    // The two-right-hand-side form, y = L^-T (v - u t), agrees at rounding level.
    std::vector<double> u(uo), v(uo), d2(uo);
    double schur = 0.0;
    REQUIRE(bipose::la::condition_on_first<0>(b.data(), eta.data(), o, d2.data(), u.data(), v.data(), schur,
                                              static_cast<double*>(nullptr)));
    for (int i = 0; i < o; ++i) v[std::size_t(i)] -= u[std::size_t(i)] * t;
    bipose::la::backward<0, 1>(b.data(), d2.data(), o, v.data());
    for (int i = 0; i < o; ++i) CHECK(v[std::size_t(i)] == Approx(z[std::size_t(i)]).margin(1e-12));
  }
  double neg[6] = {1.0, 0.5, 1.0, 0.0, 2.0, 1.0};  // Lambda_yy = [[1, 2], [2, 1]]: indefinite
  const double eta[3] = {0.0, 1.0, 1.0};
  double z[2], d[2];
  CHECK_FALSE(bipose::la::condition_at_first<2>(neg, eta, 2, 0.5, d, z));
}
