#include <catch2/catch.hpp>
#include <Eigen/Dense>
#include <cmath>

#include "bipose/core/gaussian.hpp"
#include "bipose/core/gmr.hpp"
#include "property.hpp"
#include "bipose/testkit/random_draws.hpp"

using namespace bipose;
constexpr int DM = 16;
using V = VecN<double, DM>;
using M = MatN<double, DM>;

namespace {
// Dense textbook density: (2 pi)^-D/2 |S|^-1/2 exp(-1/2 d^T S^-1 d).
double dense_log_pdf(const Eigen::VectorXd& x, const Eigen::VectorXd& mu, const Eigen::MatrixXd& S) {
  const Eigen::VectorXd d = x - mu;
  return -0.5 * (double(x.size()) * std::log(2 * M_PI) + std::log(S.determinant()) + d.dot(S.inverse() * d));
}
V random_vec(std::mt19937_64& g, int n) {
  std::normal_distribution<double> nd(0.0, 1.0);
  V v(n);
  for (int i = 0; i < n; ++i) v[i] = nd(g);
  return v;
}
}  // namespace

TEST_CASE("Cholesky and precision log-densities equal the dense formula", "[gauss][property]") {
  auto g = bipose_test::rng(30);
  for (std::uint64_t i = 0; i < bipose_test::prop_count(); ++i) {
    const int n = 1 + int(i % 15);
    const M S = bipose_test::random_spd<Eigen::Dynamic>(g, n, 0.05, 3.0);
    const V mu = random_vec(g, n), x = random_vec(g, n);
    const double ref = dense_log_pdf(x, mu, S);
    Eigen::LLT<M> llt(S);
    REQUIRE(log_gauss_llt(x, mu, llt) == Approx(ref).epsilon(1e-11));
    const M Lam = S.inverse();
    REQUIRE(log_gauss_precision(x, mu, Lam, -llt_logdet(llt)) == Approx(ref).epsilon(1e-10));
  }
}

TEST_CASE("product of Gaussians equals the dense formula", "[gauss][property]") {
  auto g = bipose_test::rng(31);
  for (std::uint64_t i = 0; i < bipose_test::prop_count(); ++i) {
    const int n = 2 + int(i % 14), P = 1 + int(i % 3);
    V mus[3];
    M precs[3];
    Eigen::MatrixXd sum_inv = Eigen::MatrixXd::Zero(n, n);
    Eigen::VectorXd sum_eta = Eigen::VectorXd::Zero(n);
    for (int j = 0; j < P; ++j) {
      const M S = bipose_test::random_spd<Eigen::Dynamic>(g, n, 0.1, 2.0);
      mus[j] = random_vec(g, n);
      precs[j] = S.inverse();
      sum_inv += S.inverse();
      sum_eta += S.inverse() * mus[j];
    }
    V mu;
    M sig, lam;
    REQUIRE(gaussian_product<double, DM>(P, mus, precs, mu, sig, lam));
    const Eigen::MatrixXd Sref = sum_inv.inverse();
    REQUIRE((sig - Sref).norm() < 1e-10 * Sref.norm());
    REQUIRE((mu - Sref * sum_eta).norm() < 1e-10 * (1 + mu.norm()));
    // Two-Gaussian closed form (Kalman-gain form), independent of precisions.
    if (P == 2) {
      const Eigen::MatrixXd S1 = precs[0].inverse(), S2 = precs[1].inverse();
      const Eigen::MatrixXd Kg = S1 * (S1 + S2).inverse();
      const Eigen::VectorXd m12 = mus[0] + Kg * (mus[1] - mus[0]);
      REQUIRE((mu - m12).norm() < 1e-9 * (1 + m12.norm()));
      REQUIRE((sig - (S1 - Kg * S1)).norm() < 1e-9 * Sref.norm());
    }
  }
}

TEST_CASE("orthogonal-A fast path: A Lambda A^T is the precision of A Sigma A^T", "[gauss][property]") {
  auto g = bipose_test::rng(32);
  for (std::uint64_t i = 0; i < bipose_test::prop_count(); ++i) {
    const int n = 2 + int(i % 14);
    const M S = bipose_test::random_spd<Eigen::Dynamic>(g, n, 0.1, 2.0);
    const M A = Eigen::HouseholderQR<M>(bipose_test::random_spd<Eigen::Dynamic>(g, n, 0.1, 2.0) + M::Identity(n, n))
                    .householderQ();
    const M fast = transformed_precision_orthogonal(A, M(S.inverse()));
    const M slow = (A * S * A.transpose()).inverse();
    REQUIRE((fast - slow).norm() < 1e-10 * slow.norm());
  }
}

TEST_CASE("GMR on a single Gaussian equals the closed-form conditional", "[gmr][property]") {
  auto g = bipose_test::rng(33);
  for (std::uint64_t i = 0; i < bipose_test::prop_count(); ++i) {
    const int n = 2 + int(i % 14);
    const M S = bipose_test::random_spd<Eigen::Dynamic>(g, n, 0.1, 2.0);
    const V mu = random_vec(g, n);
    const double t = random_vec(g, 1)[0];
    const double prior = 1.0;
    V out;
    M cov;
    double w[1];
    REQUIRE(gmr_on_first<double, DM>(1, &prior, &mu, &S, t, 0.0, out, cov, w));
    REQUIRE(w[0] == Approx(1.0));
    // Closed form through the joint precision: mu_y|t = mu_y - Lyy^-1 Lyt (t - mu_t), cov = Lyy^-1.
    const Eigen::MatrixXd L = S.inverse();
    const Eigen::MatrixXd Lyy = L.bottomRightCorner(n - 1, n - 1);
    const Eigen::VectorXd ref = mu.tail(n - 1) - Lyy.inverse() * L.col(0).tail(n - 1) * (t - mu[0]);
    REQUIRE((out - ref).norm() < 1e-10 * (1 + ref.norm()));
    REQUIRE((cov - Lyy.inverse()).norm() < 1e-10 * (1 + cov.norm()));
  }
}

TEST_CASE("GMR mixture: log-domain weights, mean and total covariance", "[gmr][property]") {
  auto g = bipose_test::rng(34);
  for (std::uint64_t i = 0; i < bipose_test::prop_count(); ++i) {
    const int n = 3, K = 4;
    V mus[K];
    M sigs[K];
    double pri[K] = {0.1, 0.2, 0.3, 0.4};
    for (int k = 0; k < K; ++k) {
      mus[k] = random_vec(g, n);
      sigs[k] = bipose_test::random_spd<Eigen::Dynamic>(g, n, 0.1, 1.0);
    }
    const double t = 0.3;
    V out;
    M cov;
    double w[K];
    REQUIRE(gmr_on_first<double, DM>(K, pri, mus, sigs, t, 1e-4, out, cov, w));
    // Linear-domain reference weights.
    double h[K], hs = 0;
    for (int k = 0; k < K; ++k) {
      h[k] = pri[k] * std::exp(-0.5 * (t - mus[k][0]) * (t - mus[k][0]) / sigs[k](0, 0)) /
             std::sqrt(2 * M_PI * sigs[k](0, 0));
      hs += h[k];
    }
    Eigen::VectorXd mref = Eigen::VectorXd::Zero(n - 1);
    for (int k = 0; k < K; ++k) {
      REQUIRE(w[k] == Approx(h[k] / hs).epsilon(1e-12));
      mref += h[k] / hs * (mus[k].tail(n - 1) + sigs[k].col(0).tail(n - 1) / sigs[k](0, 0) * (t - mus[k][0]));
    }
    REQUIRE((out - mref).norm() < 1e-12);
    REQUIRE(cov.ldlt().isPositive());
  }
  // Far from every component the linear-domain weights underflow to 0/0; the
  // log-domain ones still pick the nearest component.
  V mus[2];
  M sigs[2];
  const double pri[2] = {0.5, 0.5};
  mus[0] = V::Zero(2);
  mus[1] = V::Zero(2);
  mus[1][0] = 1.0;
  mus[1][1] = 5.0;
  sigs[0] = M::Identity(2, 2) * 1e-4;
  sigs[1] = M::Identity(2, 2) * 1e-4;
  V out;
  M cov;
  double w[2];
  REQUIRE(gmr_on_first<double, DM>(2, pri, mus, sigs, 40.0, 0.0, out, cov, w));
  REQUIRE(out.allFinite());
  REQUIRE(out[0] == Approx(5.0));
}
