// The Gaussian operations the runtime builds from la:: (core/linalg.hpp) and
// core/mixture.hpp, each against the textbook dense formula in Eigen (an
// independent computation): the log-density from a factor, the product of
// Gaussians, the precision of an orthogonally transformed Gaussian, the
// conditional on the first variable (GMR of one component) and the mixture
// weights. Dynamic Eigen types only, the ones test_linalg.cpp instantiates.
#include <catch2/catch.hpp>

#include <Eigen/Cholesky>
#include <Eigen/LU>
#include <cmath>
#include <vector>

#include "bipose/core/linalg.hpp"
#include "bipose/core/mixture.hpp"
#include "bipose/testkit/packed.hpp"
#include "bipose/testkit/random_draws.hpp"
#include "property.hpp"

namespace la = bipose::la;

namespace {
using Mat = Eigen::MatrixXd;
using Vec = Eigen::VectorXd;

// (2 pi)^-D/2 |S|^-1/2 exp(-1/2 d^T S^-1 d), in the log.
double dense_log_pdf(const Vec& x, const Vec& mu, const Mat& S) {
  const Vec d = x - mu;
  return -0.5 * (double(x.size()) * std::log(2 * M_PI) + std::log(S.determinant()) + d.dot(S.inverse() * d));
}
Vec random_vec(std::mt19937_64& g, int n) {
  std::normal_distribution<double> nd(0.0, 1.0);
  Vec v(n);
  for (int i = 0; i < n; ++i) v[i] = nd(g);
  return v;
}
Mat spd(std::mt19937_64& g, int n, double lo, double hi) { return bipose_test::random_spd<Eigen::Dynamic>(g, n, lo, hi); }
using bipose_test::pack_lower;
using bipose_test::unpack_symmetric;
// A^-1 from the packed factor of A (block SKIP.. of a), as the runtime forms a covariance.
template <int SKIP = 0>
Mat inverse_from_factor(const double* a, const double* inv_diag, int n) {
  std::vector<double> Z(std::size_t(la::packed_size(n))), out(Z.size());
  la::lower_inverse<0, SKIP>(a, inv_diag, n, Z.data());
  la::lower_gram(Z.data(), n, out.data());
  return unpack_symmetric(out.data(), n);
}
}  // namespace

TEST_CASE("log-densities from the factor of the covariance and of the precision equal the dense formula",
          "[gauss][property]") {
  auto g = bipose_test::rng(30);
  for (std::uint64_t i = 0; i < bipose_test::prop_count(); ++i) {
    const int n = 1 + int(i % 15);
    const Mat S = spd(g, n, 0.05, 3.0);
    const Vec mu = random_vec(g, n), x = random_vec(g, n);
    const double ref = dense_log_pdf(x, mu, S);
    std::vector<double> a = pack_lower(S), inv_diag(static_cast<std::size_t>(n));
    REQUIRE(la::cholesky<0>(a.data(), n, inv_diag.data()));
    Vec z = x - mu;
    la::forward<0>(a.data(), inv_diag.data(), n, z.data());
    const double from_factor = -0.5 * (n * la::kLog2Pi<double> + la::log_det(a.data(), n) + z.squaredNorm());
    REQUIRE(from_factor == Approx(ref).epsilon(1e-11));
    // Precision form: log det Lambda = -log det Sigma, quadratic d^T Lambda d.
    const std::vector<double> lam = pack_lower(S.inverse());
    std::vector<double> l = lam, ld(static_cast<std::size_t>(n));
    REQUIRE(la::cholesky<0>(l.data(), n, ld.data()));
    const Vec d = x - mu;
    Vec ldv(n);
    la::sym_mv(lam.data(), n, d.data(), ldv.data());
    const double from_precision = -0.5 * (n * la::kLog2Pi<double> - la::log_det(l.data(), n) + d.dot(ldv));
    REQUIRE(from_precision == Approx(ref).epsilon(1e-10));
  }
}

TEST_CASE("product of Gaussians from summed precisions equals the dense formula", "[gauss][property]") {
  auto g = bipose_test::rng(31);
  for (std::uint64_t i = 0; i < bipose_test::prop_count(); ++i) {
    const int n = 2 + int(i % 14), P = 1 + int(i % 3);
    Vec mus[3];
    Mat sig[3];
    Mat sum_inv = Mat::Zero(n, n);
    Vec sum_eta = Vec::Zero(n);
    std::vector<double> lam(std::size_t(la::packed_size(n)), 0.0), eta(std::size_t(n), 0.0), l(static_cast<std::size_t>(n));
    for (int j = 0; j < P; ++j) {
      sig[j] = spd(g, n, 0.1, 2.0);
      mus[j] = random_vec(g, n);
      const Mat Lj = sig[j].inverse();
      sum_inv += Lj;
      sum_eta += Lj * mus[j];
      // la: Lambda += Lambda_j, eta += Lambda_j mu_j.
      const std::vector<double> pj = pack_lower(Lj);
      for (std::size_t e = 0; e < pj.size(); ++e) lam[e] += pj[e];
      std::vector<double> ej(static_cast<std::size_t>(n));
      la::sym_mv(pj.data(), n, mus[j].data(), ej.data());
      for (int r = 0; r < n; ++r) eta[std::size_t(r)] += ej[std::size_t(r)];
    }
    REQUIRE(la::cholesky<0>(lam.data(), n, l.data()));
    Vec mu = Eigen::Map<const Vec>(eta.data(), n);
    la::solve<0>(lam.data(), l.data(), n, mu.data());
    const Mat S = inverse_from_factor(lam.data(), l.data(), n);
    const Mat Sref = sum_inv.inverse();
    REQUIRE((S - Sref).norm() < 1e-10 * Sref.norm());
    REQUIRE((mu - Sref * sum_eta).norm() < 1e-10 * (1 + mu.norm()));
    // Two Gaussians in the Kalman-gain form, without precisions.
    if (P == 2) {
      const Mat Kg = sig[0] * (sig[0] + sig[1]).inverse();
      const Vec m12 = mus[0] + Kg * (mus[1] - mus[0]);
      REQUIRE((mu - m12).norm() < 1e-9 * (1 + m12.norm()));
      REQUIRE((S - (sig[0] - Kg * sig[0])).norm() < 1e-9 * Sref.norm());
    }
  }
}

TEST_CASE("orthogonal A: the congruence A Lambda A^T is the precision of A Sigma A^T", "[gauss][property]") {
  auto g = bipose_test::rng(32);
  for (std::uint64_t i = 0; i < bipose_test::prop_count(); ++i) {
    const int n = 2 + int(i % 14);
    const Mat S = spd(g, n, 0.1, 2.0);
    const Mat A = bipose_test::random_orthogonal(g, n);
    // congruence_t forms B^T Lambda B: B = A^T, row-major, is A's column-major storage.
    std::vector<double> W(std::size_t(n * n)), out(std::size_t(la::packed_size(n)));
    la::congruence_t(pack_lower(S.inverse()).data(), A.data(), n, n, W.data(), out.data());
    const Mat slow = (A * S * A.transpose()).inverse();
    REQUIRE((unpack_symmetric(out.data(), n) - slow).norm() < 1e-10 * slow.norm());
  }
}

TEST_CASE("conditioning the joint precision on the first variable is the closed-form conditional",
          "[gauss][gmr][property]") {
  auto g = bipose_test::rng(33);
  for (std::uint64_t i = 0; i < bipose_test::prop_count(); ++i) {
    const int n = 2 + int(i % 14), o = n - 1;
    const Mat S = spd(g, n, 0.1, 2.0);
    const Vec mu = random_vec(g, n);
    const double t = random_vec(g, 1)[0];
    std::vector<double> M = pack_lower(S.inverse()), inv_diag(static_cast<std::size_t>(o)), u(static_cast<std::size_t>(o)), v(static_cast<std::size_t>(o));
    const Vec eta = S.inverse() * mu;
    double schur = 0.0, uv = 0.0;
    REQUIRE(la::condition_on_first<0>(M.data(), eta.data(), o, inv_diag.data(), u.data(), v.data(), schur, &uv));
    // The marginal of t: precision 1 / S_tt, mean (eta_t - u.v) / schur.
    REQUIRE(schur == Approx(1.0 / S(0, 0)).epsilon(1e-10));
    REQUIRE((eta[0] - uv) / schur == Approx(mu[0]).margin(1e-10 * (1 + std::abs(mu[0]))));
    // y | t = L^-T (v - u t); covariance Lambda_yy^-1.
    for (int r = 0; r < o; ++r) v[std::size_t(r)] -= u[std::size_t(r)] * t;
    la::backward<0, 1>(M.data(), inv_diag.data(), o, v.data());
    const Vec ref = mu.tail(o) + S.col(0).tail(o) * ((t - mu[0]) / S(0, 0));
    const Mat cref = S.bottomRightCorner(o, o) - S.col(0).tail(o) * S.row(0).tail(o) / S(0, 0);
    REQUIRE((Eigen::Map<const Vec>(v.data(), o) - ref).norm() < 1e-10 * (1 + ref.norm()));
    REQUIRE((inverse_from_factor<1>(M.data(), inv_diag.data(), o) - cref).norm() < 1e-10 * (1 + cref.norm()));
  }
}

TEST_CASE("mixture weights: log-domain normalisation equals the linear domain and survives underflow",
          "[gauss][gmr][property]") {
  auto g = bipose_test::rng(34);
  for (std::uint64_t i = 0; i < bipose_test::prop_count(); ++i) {
    constexpr int K = 4;
    const double pri[K] = {0.1, 0.2, 0.3, 0.4}, t = 0.3;
    double lw[K], h[K], hs = 0.0;
    for (int k = 0; k < K; ++k) {
      const double m = random_vec(g, 1)[0], s = 0.1 + 0.9 * std::abs(random_vec(g, 1)[0]);
      lw[k] = std::log(pri[k]) - 0.5 * (la::kLog2Pi<double> + std::log(s) + (t - m) * (t - m) / s);
      h[k] = pri[k] * std::exp(-0.5 * (t - m) * (t - m) / s) / std::sqrt(2 * M_PI * s);
      hs += h[k];
    }
    bipose::normalise_log_weights(K, lw, bipose::kNoLogWeightFloor<double>);
    for (int k = 0; k < K; ++k) REQUIRE(lw[k] == Approx(h[k] / hs).epsilon(1e-12));
  }
  // Far from every component the linear-domain weights underflow to 0/0; the
  // log-domain ones still pick the nearest component.
  double far[2] = {-0.5 * 40.0 * 40.0 / 1e-4, -0.5 * 39.0 * 39.0 / 1e-4};
  REQUIRE(std::exp(far[0]) + std::exp(far[1]) == 0.0);
  bipose::normalise_log_weights(2, far);
  REQUIRE(far[0] == 0.0);
  REQUIRE(far[1] == 1.0);
}
