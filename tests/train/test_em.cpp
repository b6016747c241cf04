// Step 5-7: initialisation, EM, stopping rules, BIC, and a deliberately
// simple second implementation of TP-GMM EM and GMR (dense, obvious loops,
// explicit inverses and determinants) that the trainer must match to 1e-9.
#include <catch2/catch.hpp>

#include <Eigen/Dense>

#include "bipose/train/reproduce.hpp"
#include "bipose/train/tpgmm.hpp"
#include "property.hpp"
#include "train_helpers.hpp"

using namespace bipose::train;

namespace {

// ---- random TP data: clusters along the input, P random invertible frames per demo ----
struct RandomCase {
  TPData data;
  std::vector<std::vector<TaskFrame>> frames;  // per sample
};

RandomCase random_case(std::mt19937_64& g, int D, int P, int demos, int per_demo) {
  std::normal_distribution<double> nd(0.0, 1.0);
  std::uniform_real_distribution<double> ud(0.5, 1.5);
  RandomCase rc;
  const int N = demos * per_demo;
  for (int d = 0; d < D; ++d) rc.data.vars.push_back("v" + std::to_string(d));
  rc.data.input.resize(N);
  rc.data.X.assign(std::size_t(P), Eigen::MatrixXd(D, N));
  for (int m = 0; m < demos; ++m) {
    std::vector<TaskFrame> fr(static_cast<std::size_t>(P));
    for (int j = 0; j < P; ++j) {
      fr[std::size_t(j)].A = Eigen::MatrixXd::Identity(D, D);
      fr[std::size_t(j)].b = Eigen::VectorXd::Zero(D);
      for (int r = 1; r < D; ++r) {
        for (int c = 1; c < D; ++c) fr[std::size_t(j)].A(r, c) = 0.4 * nd(g) + (r == c ? ud(g) : 0.0);
        fr[std::size_t(j)].b[r] = nd(g);
      }
    }
    for (int n = 0; n < per_demo; ++n) {
      const int col = m * per_demo + n;
      Eigen::VectorXd xi(D);
      xi[0] = static_cast<double>(n) / per_demo;
      for (int r = 1; r < D; ++r) xi[r] = std::sin(3.0 * xi[0] + r + 0.3 * m) + 0.1 * nd(g);
      rc.data.input[col] = xi[0];
      for (int j = 0; j < P; ++j)
        rc.data.X[std::size_t(j)].col(col) = fr[std::size_t(j)].A.inverse() * (xi - fr[std::size_t(j)].b);
      rc.frames.push_back(fr);
    }
  }
  return rc;
}

// ---- the simple implementation --------------------------------------------
struct Simple {
  int K = 0;
  std::vector<double> pi;
  std::vector<std::vector<Eigen::VectorXd>> mu;   // [j][k]
  std::vector<std::vector<Eigen::MatrixXd>> sig;  // [j][k]
};

double simple_log_gauss(const Eigen::VectorXd& x, const Eigen::VectorXd& m, const Eigen::MatrixXd& S) {
  const double D = static_cast<double>(x.size());
  const Eigen::VectorXd d = x - m;
  return -0.5 * (D * std::log(2.0 * M_PI) + std::log(S.determinant()) + d.dot(S.inverse() * d));
}

Simple simple_init(const TPData& data, int K, double reg) {
  const int N = data.N(), P = data.P(), D = data.D();
  double tmin = data.input[0], tmax = data.input[0];
  for (int n = 0; n < N; ++n) {
    tmin = std::min(tmin, data.input[n]);
    tmax = std::max(tmax, data.input[n]);
  }
  Simple s;
  s.K = K;
  s.pi.assign(std::size_t(K), 0.0);
  s.mu.assign(std::size_t(P), std::vector<Eigen::VectorXd>(std::size_t(K)));
  s.sig.assign(std::size_t(P), std::vector<Eigen::MatrixXd>(std::size_t(K)));
  for (int k = 0; k < K; ++k) {
    const double lo = tmin + (tmax - tmin) * k / K, hi = tmin + (tmax - tmin) * (k + 1) / K;
    std::vector<int> idx;
    for (int n = 0; n < N; ++n) {
      const double t = data.input[n];
      if (t >= lo && (t < hi || (k == K - 1 && t <= tmax))) idx.push_back(n);
    }
    s.pi[std::size_t(k)] = static_cast<double>(idx.size()) / N;
    for (int j = 0; j < P; ++j) {
      Eigen::VectorXd m = Eigen::VectorXd::Zero(D);
      for (int n : idx) m += data.X[std::size_t(j)].col(n);
      m /= static_cast<double>(idx.size());
      Eigen::MatrixXd S = Eigen::MatrixXd::Zero(D, D);
      for (int n : idx) S += (data.X[std::size_t(j)].col(n) - m) * (data.X[std::size_t(j)].col(n) - m).transpose();
      S /= static_cast<double>(idx.size()) - 1.0;
      s.mu[std::size_t(j)][std::size_t(k)] = m;
      s.sig[std::size_t(j)][std::size_t(k)] = S + reg * Eigen::MatrixXd::Identity(D, D);
    }
  }
  return s;
}

// Returns the number of iterations; LL history in `ll`.
int simple_em(const TPData& data, Simple& s, double reg, int min_iter, int max_iter, double tol, std::vector<double>& ll) {
  const int N = data.N(), P = data.P(), D = data.D(), K = s.K;
  int it = 0;
  for (it = 1; it <= max_iter; ++it) {
    Eigen::MatrixXd gam(K, N);
    double sum_ll = 0.0;
    for (int n = 0; n < N; ++n) {
      std::vector<double> lp(static_cast<std::size_t>(K));
      double mx = -1e300;
      for (int k = 0; k < K; ++k) {
        lp[std::size_t(k)] = std::log(s.pi[std::size_t(k)]);
        for (int j = 0; j < P; ++j)
          lp[std::size_t(k)] += simple_log_gauss(data.X[std::size_t(j)].col(n), s.mu[std::size_t(j)][std::size_t(k)],
                                                 s.sig[std::size_t(j)][std::size_t(k)]);
        mx = std::max(mx, lp[std::size_t(k)]);
      }
      double z = 0.0;
      for (int k = 0; k < K; ++k) z += std::exp(lp[std::size_t(k)] - mx);
      const double lse = mx + std::log(z);
      sum_ll += lse;
      for (int k = 0; k < K; ++k) gam(k, n) = std::exp(lp[std::size_t(k)] - lse);
    }
    ll.push_back(sum_ll / N);
    for (int k = 0; k < K; ++k) {
      double nk = 0.0;
      for (int n = 0; n < N; ++n) nk += gam(k, n);
      s.pi[std::size_t(k)] = nk / N;
      for (int j = 0; j < P; ++j) {
        Eigen::VectorXd m = Eigen::VectorXd::Zero(D);
        for (int n = 0; n < N; ++n) m += gam(k, n) * data.X[std::size_t(j)].col(n);
        m /= nk;
        Eigen::MatrixXd S = Eigen::MatrixXd::Zero(D, D);
        for (int n = 0; n < N; ++n)
          S += gam(k, n) * (data.X[std::size_t(j)].col(n) - m) * (data.X[std::size_t(j)].col(n) - m).transpose();
        S /= nk;
        s.mu[std::size_t(j)][std::size_t(k)] = m;
        s.sig[std::size_t(j)][std::size_t(k)] = S + reg * Eigen::MatrixXd::Identity(D, D);
      }
    }
    if (tol > 0.0 && it > min_iter && std::fabs(ll[std::size_t(it - 1)] - ll[std::size_t(it - 2)]) < tol) break;
  }
  return std::min(it, max_iter);
}

// Simple product-then-GMR at input t.
Eigen::VectorXd simple_repro(const Simple& s, const std::vector<TaskFrame>& fr, double t) {
  const int P = static_cast<int>(fr.size()), K = s.K;
  const Eigen::Index D = s.mu[0][0].size();
  std::vector<Eigen::VectorXd> M(static_cast<std::size_t>(K));
  std::vector<Eigen::MatrixXd> S(static_cast<std::size_t>(K));
  for (int k = 0; k < K; ++k) {
    Eigen::MatrixXd lam = Eigen::MatrixXd::Zero(D, D);
    Eigen::VectorXd eta = Eigen::VectorXd::Zero(D);
    for (int j = 0; j < P; ++j) {
      const Eigen::MatrixXd Sj = fr[std::size_t(j)].A * s.sig[std::size_t(j)][std::size_t(k)] * fr[std::size_t(j)].A.transpose();
      const Eigen::VectorXd mj = fr[std::size_t(j)].A * s.mu[std::size_t(j)][std::size_t(k)] + fr[std::size_t(j)].b;
      lam += Sj.inverse();
      eta += Sj.inverse() * mj;
    }
    S[std::size_t(k)] = lam.inverse();
    M[std::size_t(k)] = S[std::size_t(k)] * eta;
  }
  std::vector<double> h(static_cast<std::size_t>(K));
  double mx = -1e300;
  for (int k = 0; k < K; ++k) {
    const double v = S[std::size_t(k)](0, 0), d = t - M[std::size_t(k)][0];
    h[std::size_t(k)] = std::log(s.pi[std::size_t(k)]) - 0.5 * (std::log(2 * M_PI * v) + d * d / v);
    mx = std::max(mx, h[std::size_t(k)]);
  }
  double z = 0.0;
  for (double& x : h) z += (x = std::exp(x - mx));
  Eigen::VectorXd out = Eigen::VectorXd::Zero(D - 1);
  for (int k = 0; k < K; ++k) {
    const Eigen::VectorXd cond = M[std::size_t(k)].tail(D - 1) +
                                 S[std::size_t(k)].col(0).tail(D - 1) / S[std::size_t(k)](0, 0) * (t - M[std::size_t(k)][0]);
    out += h[std::size_t(k)] / z * cond;
  }
  return out;
}

double model_diff(const TPGMM& m, const Simple& s) {
  double e = 0.0;
  for (int k = 0; k < m.K; ++k) {
    e = std::max(e, std::fabs(m.priors[std::size_t(k)] - s.pi[std::size_t(k)]));
    for (int j = 0; j < m.P; ++j) {
      e = std::max(e, (m.m(j, k) - s.mu[std::size_t(j)][std::size_t(k)]).cwiseAbs().maxCoeff());
      e = std::max(e, (m.s(j, k) - s.sig[std::size_t(j)][std::size_t(k)]).cwiseAbs().maxCoeff());
    }
  }
  return e;
}

}  // namespace

TEST_CASE("time bins: last bin closed by default, half-open in pbdlib mode", "[train][em]") {
  Eigen::VectorXd t(7);
  t << 0.0, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0;
  const auto b = time_bins(t, 3, Compat::none);
  CHECK(b == std::vector<int>{0, 0, 1, 1, 2, 2, 2});
  const auto p = time_bins(t, 3, Compat::pbdlib);
  CHECK(p == std::vector<int>{0, 0, 1, 1, 2, 2, -1});
}

TEST_CASE("time-based init: per-bin N-1 statistics + reg I, priors = bin share", "[train][em]") {
  auto g = bipose_test::rng(401);
  const RandomCase rc = random_case(g, 3, 2, 3, 40);
  const TPGMM m = init_time_based(rc.data, 4, 1e-3);
  const Simple s = simple_init(rc.data, 4, 1e-3);
  CHECK(model_diff(m, s) < 1e-12);
  double sum = 0.0;
  for (double p : m.priors) sum += p;
  CHECK(sum == Approx(1.0).epsilon(1e-15));
}

TEST_CASE("log-domain E-step agrees with pbdlib's linear one on moderate data", "[train][em]") {
  auto g = bipose_test::rng(402);
  const RandomCase rc = random_case(g, 3, 2, 3, 40);
  const TPGMM m = init_time_based(rc.data, 3, 1e-3);
  Eigen::MatrixXd g1, g2;
  const double a = e_step(rc.data, m, &g1), b = e_step_pbdlib(rc.data, m, &g2);
  CHECK(std::fabs(a - b) < 1e-10);
  CHECK((g1 - g2).cwiseAbs().maxCoeff() < 1e-10);
  for (Eigen::Index n = 0; n < g1.cols(); ++n) CHECK(g1.col(n).sum() == Approx(1.0).epsilon(1e-13));
}

TEST_CASE("the log-domain E-step survives densities that underflow", "[train][em]") {
  auto g = bipose_test::rng(403);
  RandomCase rc = random_case(g, 3, 2, 2, 30);
  rc.data.X[0] *= 1e3;  // far from every component: linear densities are exactly 0
  TPGMM m = init_time_based(rc.data, 3, 1e-3);
  for (int k = 0; k < 3; ++k) m.m(0, k).setZero(), m.s(0, k) = 1e-4 * Eigen::MatrixXd::Identity(3, 3);
  Eigen::MatrixXd gam;
  const double ll = e_step(rc.data, m, &gam);
  CHECK(std::isfinite(ll));
  CHECK(gam.allFinite());
}

TEST_CASE("M-step: tiny responsibilities of far samples count to rounding", "[train][em]") {
  // State 0 owns the first 300 samples; the other 700 are 1e3 away with
  // responsibilities from 1e-8 (must count: ~1e-5 of the covariance) down to
  // 1e-300 (droppable): the result equals a dense weighted scatter of every
  // sample to rounding.
  auto g = bipose_test::rng(404);
  const int D = 4, P = 2, N = 1000;
  RandomCase rc = random_case(g, D, P, 1, N);
  Eigen::MatrixXd gam(2, N);
  const double levels[] = {1e-8, 1e-12, 1e-20, 1e-40, 1e-301};
  for (int n = 0; n < N; ++n) {
    gam(0, n) = n < 300 ? 1.0 : levels[n % 5];
    gam(1, n) = 1.0 - gam(0, n);
    if (n >= 300)
      for (int j = 0; j < P; ++j) rc.data.X[std::size_t(j)].col(n).array() += 1e3;
  }
  const double reg = 1e-4;
  TPGMM m = init_time_based(rc.data, 2, reg);
  m_step(rc.data, gam, reg, m);
  for (int k = 0; k < 2; ++k)
    for (int j = 0; j < P; ++j) {
      const Eigen::MatrixXd& X = rc.data.X[std::size_t(j)];
      const double nk = gam.row(k).sum();
      const Eigen::VectorXd mu = X * gam.row(k).transpose() / nk;
      const Eigen::MatrixXd U = X.colwise() - mu;
      const Eigen::MatrixXd S = U * (gam.row(k).transpose() / nk).asDiagonal() * U.transpose() +
                                reg * Eigen::MatrixXd::Identity(D, D);
      CHECK((m.m(j, k) - mu).cwiseAbs().maxCoeff() <= 1e-12 * mu.cwiseAbs().maxCoeff());
      CHECK((m.s(j, k) - S).cwiseAbs().maxCoeff() <= 1e-12 * S.cwiseAbs().maxCoeff());
    }
}

TEST_CASE("EM: log-likelihood never decreases, tol 0 runs exactly max-iter", "[train][em]") {
  auto g = bipose_test::rng(404);
  const RandomCase rc = random_case(g, 4, 2, 3, 50);
  EMOptions o;
  o.K = 4;
  o.tol = 0.0;
  o.max_iter = 25;
  o.reg = 1e-4;
  int calls = 0;
  o.progress = [&](int it, double, double dll) {
    ++calls;
    CHECK(it == calls);
    if (it == 1) CHECK(std::isnan(dll));
  };
  const EMResult r = train_tpgmm(rc.data, o);
  CHECK(r.iterations == 25);
  CHECK(calls == 25);
  for (std::size_t i = 1; i < r.ll_history.size(); ++i) CHECK(r.ll_history[i] >= r.ll_history[i - 1] - 1e-12);
  CHECK(r.loglik >= r.ll_history.back() - 1e-12);
  // With a tolerance: stops once past min-iter.
  o.progress = nullptr;
  o.tol = 1e-2;
  o.min_iter = 7;
  const EMResult s = train_tpgmm(rc.data, o);
  CHECK(s.iterations >= 8);
  CHECK(s.iterations <= 25);
  if (s.iterations < 25) CHECK(std::fabs(s.ll_history.back() - s.ll_history[s.ll_history.size() - 2]) < 1e-2);
  CHECK(s.capped == (s.iterations == 25 &&
                     !(std::fabs(s.ll_history.back() - s.ll_history[s.ll_history.size() - 2]) < 1e-2)));
  CHECK_FALSE(r.capped);  // tol 0: exactly max-iter iterations were asked for
  // A tolerance no iteration meets: stopped by the cap, and says so.
  o.tol = 1e-300;
  const EMResult c = train_tpgmm(rc.data, o);
  CHECK(c.iterations == 25);
  CHECK(c.capped);
  // One that every iteration meets: converged after min-iter.
  o.tol = 1e300;
  const EMResult m = train_tpgmm(rc.data, o);
  CHECK(m.iterations == 8);
  CHECK_FALSE(m.capped);
}

TEST_CASE("pbdlib stopping rule: stops at max-iter - 1 or on a small/negative gain", "[train][em]") {
  auto g = bipose_test::rng(405);
  const RandomCase rc = random_case(g, 3, 2, 3, 40);
  EMOptions o;
  o.K = 3;
  o.compat = Compat::pbdlib;
  o.tol = -1e300;  // never satisfied: only the iteration rule stops it
  o.max_iter = 12;
  o.min_iter = 5;
  const EMResult capped = train_tpgmm(rc.data, o);
  CHECK(capped.iterations == 11);
  CHECK(capped.capped);
  o.tol = 1e300;  // always satisfied: stops at min-iter + 1
  const EMResult met = train_tpgmm(rc.data, o);
  CHECK(met.iterations == 6);
  CHECK_FALSE(met.capped);
}

TEST_CASE("k-means init is deterministic for a seed", "[train][em]") {
  auto g = bipose_test::rng(406);
  const RandomCase rc = random_case(g, 3, 2, 3, 60);
  const TPGMM a = init_kmeans(rc.data, 5, 1e-4, 42), b = init_kmeans(rc.data, 5, 1e-4, 42);
  CHECK(a.priors == b.priors);
  for (std::size_t i = 0; i < a.mu.size(); ++i) CHECK(a.mu[i] == b.mu[i]);
  for (std::size_t i = 0; i < a.sigma.size(); ++i) CHECK(a.sigma[i] == b.sigma[i]);
  double sum = 0.0;
  for (double p : a.priors) {
    CHECK(p > 0.0);
    sum += p;
  }
  CHECK(sum == Approx(1.0));
  EMOptions o;
  o.K = 5;
  o.init = Init::kmeans;
  o.seed = 42;
  const EMResult r1 = train_tpgmm(rc.data, o), r2 = train_tpgmm(rc.data, o);
  CHECK(r1.loglik == r2.loglik);
  CHECK(r1.model.mu[3] == r2.model.mu[3]);
}

TEST_CASE("BIC parameter count and model selection", "[train][em]") {
  CHECK(parameter_count(10, 2, 15) == 9 + 10 * 2 * (15 + 120));
  CHECK(parameter_count(1, 1, 3) == 9);
  CHECK(parameter_count(3, 2, 3) == 56);
  CHECK(bic(2.0, 100, 3, 2, 3) == Approx(-400.0 + 56.0 * std::log(100.0)));
  auto g = bipose_test::rng(407);
  const RandomCase rc = random_case(g, 3, 2, 3, 60);
  EMOptions o;
  const Selection sel = select_states(rc.data, 2, 6, o);
  REQUIRE(sel.table.size() == 5);
  double best = 1e300;
  int bestK = 0;
  for (const auto& row : sel.table) {
    CHECK(row.bic == Approx(bic(row.loglik, rc.data.N(), row.K, 2, 3)));
    if (row.bic < best) best = row.bic, bestK = row.K;
  }
  CHECK(sel.best.model.K == bestK);
}

TEST_CASE("cross-check: a simple independent EM + GMR agrees to 1e-9", "[train][em][crosscheck][property]") {
  auto g = bipose_test::rng(408);
  const std::uint64_t cases = std::max<std::uint64_t>(3, bipose_test::prop_count() / 40);
  for (std::uint64_t c = 0; c < cases; ++c) {
    const int D = 2 + static_cast<int>(c % 3), P = 1 + static_cast<int>(c % 2), K = 2 + static_cast<int>(c % 3);
    const RandomCase rc = random_case(g, D, P, 3, 40);
    const double reg = 1e-3;
    // Default semantics (tol 1e-5, min 5, max 100).
    EMOptions o;
    o.K = K;
    o.reg = reg;
    const EMResult r = train_tpgmm(rc.data, o);
    Simple s = simple_init(rc.data, K, reg);
    std::vector<double> ll;
    const int its = simple_em(rc.data, s, reg, o.min_iter, o.max_iter, o.tol, ll);
    INFO("case " << c << " D=" << D << " P=" << P << " K=" << K);
    CHECK(its == r.iterations);
    CHECK(model_diff(r.model, s) < 1e-9);
    for (std::size_t i = 0; i < ll.size() && i < r.ll_history.size(); ++i) CHECK(std::fabs(ll[i] - r.ll_history[i]) < 1e-9);
    // Reproduction with new random frames.
    for (int n = 0; n < 20; ++n) {
      const std::vector<TaskFrame>& fr = rc.frames[std::size_t((n * 7) % rc.data.N())];
      const double t = 0.05 * n;
      // simple_repro is the textbook product then GMR: weights from the product's marginal.
      const Eigen::VectorXd a = reproduce(r.model, t, fr, bipose::ReproductionOrder::product_then_gmr, {}, TimeWeights::product_marginal).mu;
      const Eigen::VectorXd b = simple_repro(s, fr, t);
      CHECK((a - b).cwiseAbs().maxCoeff() < 1e-9);
    }
  }
}

TEST_CASE("gmr-then-product equals product-then-gmr for a single frame up to the output regularisation", "[train][em]") {
  auto g = bipose_test::rng(409);
  const RandomCase rc = random_case(g, 3, 1, 3, 40);
  EMOptions o;
  o.K = 3;
  o.reg = 0.0;
  const EMResult r = train_tpgmm(rc.data, o);
  TPGMM m = r.model;
  m.reg = 0.0;
  for (int n = 0; n < 10; ++n) {
    const auto& fr = rc.frames[std::size_t(n)];
    const double t = 0.1 * n;
    const Reproduction a = reproduce(m, t, fr, bipose::ReproductionOrder::product_then_gmr), b = reproduce(m, t, fr, bipose::ReproductionOrder::gmr_then_product);
    CHECK((a.mu - b.mu).cwiseAbs().maxCoeff() < 1e-10);
    CHECK((a.sigma - b.sigma).cwiseAbs().maxCoeff() < 1e-10);
  }
}

TEST_CASE("model selection reports a K that cannot be trained and keeps the others", "[train][em]") {
  auto g = bipose_test::rng(410);
  const RandomCase rc = random_case(g, 3, 1, 1, 12);  // 12 samples: K = 7 leaves a bin with < 2
  EMOptions o;
  o.reg = 1e-3;
  const Selection sel = select_states(rc.data, 2, 7, o);
  REQUIRE(sel.table.size() == 6);
  CHECK(sel.table.back().error.find("too few samples per time bin") != std::string::npos);
  CHECK(std::isnan(sel.table.back().bic));
  CHECK(sel.best.model.K < 7);
  CHECK_THROWS_WITH(select_states(rc.data, 7, 8, o), Catch::StartsWith("no number of states in 7:8 could be trained"));
}

TEST_CASE("blocked E- and M-steps: several blocks, a partial tile, odd and even D agree with the simple EM",
          "[train][em][crosscheck]") {
  // 3 x 175 = 525 samples: two blocks of 256 and one of 13 (a tile of 8 and a
  // padded one); D = 15 (the bimanual size: an odd last row) and D = 10.
  auto g = bipose_test::rng(410);
  for (int D : {15, 10}) {
    const RandomCase rc = random_case(g, D, 2, 3, 175);
    const double reg = 1e-3;
    EMOptions o;
    o.K = 3;
    o.reg = reg;
    o.min_iter = o.max_iter = 4;
    o.tol = 0.0;
    const EMResult r = train_tpgmm(rc.data, o);
    Simple s = simple_init(rc.data, o.K, reg);
    std::vector<double> ll;
    REQUIRE(simple_em(rc.data, s, reg, o.min_iter, o.max_iter, o.tol, ll) == 4);
    INFO("D = " << D);
    CHECK(model_diff(r.model, s) < 1e-9);
    for (std::size_t i = 0; i < ll.size(); ++i) CHECK(std::fabs(ll[i] - r.ll_history[i]) < 1e-9);
    // The responsibilities of one E-step sum to 1 for every sample, padding excluded.
    Eigen::MatrixXd gam;
    e_step(rc.data, r.model, &gam);
    REQUIRE(gam.cols() == 525);
    for (Eigen::Index n = 0; n < gam.cols(); ++n) CHECK(gam.col(n).sum() == Approx(1.0).epsilon(1e-13));
  }
}

TEST_CASE("reproduce: normalise = false leaves the GMR quaternion's norm", "[train][reproduce]") {
  // One frame (identity), two states whose quaternion means differ by 90 degrees
  // about z; midway in time GMR averages them to a norm of cos(45 deg / 2)... < 1.
  TPGMM m = TPGMM::zeros(5, 2, 1);
  m.vars = {"t", "qw", "qx", "qy", "qz"};
  m.priors = {0.5, 0.5};
  m.reg = 1e-4;
  const double c = std::cos(M_PI / 4), s = std::sin(M_PI / 4);
  m.m(0, 0) << 0.0, 1.0, 0.0, 0.0, 0.0;
  m.m(0, 1) << 1.0, c, 0.0, 0.0, s;
  for (int k = 0; k < 2; ++k) m.s(0, k) = Eigen::MatrixXd::Identity(5, 5) * 1e-3;
  TaskFrame f;
  f.A = Eigen::MatrixXd::Identity(5, 5);
  f.b = Eigen::VectorXd::Zero(5);
  const Reproduction raw = reproduce(m, 0.5, {f}, bipose::ReproductionOrder::product_then_gmr, {1}, TimeWeights::input_marginal, false);
  const Reproduction unit = reproduce(m, 0.5, {f}, bipose::ReproductionOrder::product_then_gmr, {1});
  CHECK(raw.mu.head(4).norm() == Approx(std::sqrt((1 + c) * (1 + c) + s * s) / 2).epsilon(1e-6));
  CHECK(raw.mu.head(4).norm() < 0.95);
  CHECK(unit.mu.head(4).norm() == Approx(1.0));
}
