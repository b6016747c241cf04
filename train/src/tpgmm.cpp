#include "bipose/train/tpgmm.hpp"

#include <Eigen/Cholesky>
#include <Eigen/LU>
#include <cfloat>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "bipose/train/csv.hpp"

namespace bipose_train {

namespace {
constexpr double kLog2Pi = 1.8378770664093454835606594728112;

std::string num(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.6g", v);
  return b;
}

void require_data(const TPData& d, int K) {
  if (d.P() < 1 || d.D() < 1 || d.N() < 1) throw std::runtime_error("training data is empty");
  if (K < 1) throw std::runtime_error("number of states must be at least 1");
  for (const auto& x : d.X)
    if (x.rows() != d.D() || x.cols() != d.N()) throw std::runtime_error("training data: inconsistent frame matrices");
}

Eigen::LLT<Eigen::MatrixXd> factor(const Eigen::MatrixXd& S, int j, int k, const char* when) {
  Eigen::LLT<Eigen::MatrixXd> llt(S);
  if (llt.info() != Eigen::Success)
    throw std::runtime_error(std::string(when) + ": covariance of state " + std::to_string(k) + " in frame " +
                             std::to_string(j) + " is not positive definite; increase --reg or use fewer states");
  return llt;
}

// Sample mean and N-1 covariance of the columns `idx` of X, + reg I.
void sample_stats(const Eigen::MatrixXd& X, const std::vector<int>& idx, double reg, Eigen::VectorXd& mu,
                  Eigen::MatrixXd& S) {
  const Eigen::Index D = X.rows();
  const double n = static_cast<double>(idx.size());
  mu = Eigen::VectorXd::Zero(D);
  for (int i : idx) mu += X.col(i);
  mu /= n;
  S = Eigen::MatrixXd::Zero(D, D);
  if (idx.size() >= 2) {
    Eigen::MatrixXd C(D, static_cast<Eigen::Index>(idx.size()));
    for (std::size_t c = 0; c < idx.size(); ++c) C.col(static_cast<Eigen::Index>(c)) = X.col(idx[c]) - mu;
    S = C * C.transpose() / (n - 1.0);
    S = 0.5 * (S + S.transpose()).eval();
  }
  S += reg * Eigen::MatrixXd::Identity(D, D);
}

std::uint64_t splitmix64(std::uint64_t& s) {
  std::uint64_t z = (s += 0x9E3779B97F4A7C15ull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}
}  // namespace

TPGMM TPGMM::zeros(int D, int K, int P) {
  TPGMM m;
  m.D = D;
  m.K = K;
  m.P = P;
  m.priors.assign(std::size_t(K), 0.0);
  m.mu.assign(std::size_t(K * P), Eigen::VectorXd::Zero(D));
  m.sigma.assign(std::size_t(K * P), Eigen::MatrixXd::Zero(D, D));
  return m;
}

std::vector<int> time_bins(const Eigen::VectorXd& input, int K, Compat compat) {
  const double tmin = input.minCoeff(), tmax = input.maxCoeff();
  std::vector<double> edge(static_cast<std::size_t>(K) + 1);
  for (int i = 0; i <= K; ++i) edge[std::size_t(i)] = tmin + (tmax - tmin) * static_cast<double>(i) / K;
  edge[std::size_t(K)] = tmax;
  std::vector<int> bin(std::size_t(input.size()), -1);
  for (Eigen::Index n = 0; n < input.size(); ++n) {
    const double t = input[n];
    for (int i = 0; i < K; ++i) {
      const bool last = i == K - 1;
      const bool in = t >= edge[std::size_t(i)] &&
                      (t < edge[std::size_t(i) + 1] || (last && compat == Compat::none && t <= tmax));
      if (in) {
        bin[std::size_t(n)] = i;
        break;
      }
    }
  }
  return bin;
}

void check_time_bins(const TPData& data, int K, Compat compat) {
  require_data(data, K);
  const std::vector<int> bin = time_bins(data.input, K, compat);
  std::vector<int> count(static_cast<std::size_t>(K), 0);
  for (int b : bin)
    if (b >= 0) ++count[std::size_t(b)];
  const double tmin = data.input.minCoeff(), tmax = data.input.maxCoeff();
  for (int i = 0; i < K; ++i)
    if (count[std::size_t(i)] < 2)
      throw InputError("too few samples per time bin: bin " + std::to_string(i + 1) + " of " + std::to_string(K) +
                       " [" + num(tmin + (tmax - tmin) * i / K) + ", " + num(tmin + (tmax - tmin) * (i + 1) / K) +
                       ") holds " + std::to_string(count[std::size_t(i)]) +
                       " sample(s), at least 2 are needed; use fewer states or more data");
}

TPGMM init_time_based(const TPData& data, int K, double reg, Compat compat) {
  check_time_bins(data, K, compat);
  const std::vector<int> bin = time_bins(data.input, K, compat);
  std::vector<std::vector<int>> members(static_cast<std::size_t>(K));
  for (std::size_t n = 0; n < bin.size(); ++n)
    if (bin[n] >= 0) members[std::size_t(bin[n])].push_back(static_cast<int>(n));
  const double r = compat == Compat::pbdlib ? 1e-4 : reg;
  TPGMM m = TPGMM::zeros(data.D(), K, data.P());
  m.vars = data.vars;
  m.reg = reg;
  double total = 0.0;
  for (const auto& mem : members) total += static_cast<double>(mem.size());
  for (int k = 0; k < K; ++k) {
    m.priors[std::size_t(k)] = static_cast<double>(members[std::size_t(k)].size()) / total;
    for (int j = 0; j < data.P(); ++j) sample_stats(data.X[std::size_t(j)], members[std::size_t(k)], r, m.m(j, k), m.s(j, k));
  }
  return m;
}

TPGMM init_kmeans(const TPData& data, int K, double reg, std::uint64_t seed) {
  require_data(data, K);
  const int N = data.N(), P = data.P(), D = data.D();
  if (N < K) throw InputError("k-means init: " + std::to_string(N) + " samples for " + std::to_string(K) + " states");
  Eigen::MatrixXd Z(D * P, N);
  for (int j = 0; j < P; ++j) Z.middleRows(j * D, D) = data.X[std::size_t(j)];
  // K distinct samples as centres (partial Fisher-Yates on a splitmix64 stream).
  std::vector<int> perm(static_cast<std::size_t>(N));
  for (int n = 0; n < N; ++n) perm[std::size_t(n)] = n;
  std::uint64_t s = seed;
  for (int i = 0; i < K; ++i) {
    const std::uint64_t span = static_cast<std::uint64_t>(N - i);
    const int r = i + static_cast<int>(splitmix64(s) % span);
    std::swap(perm[std::size_t(i)], perm[std::size_t(r)]);
  }
  Eigen::MatrixXd C(D * P, K);
  for (int k = 0; k < K; ++k) C.col(k) = Z.col(perm[std::size_t(k)]);
  std::vector<int> assign(static_cast<std::size_t>(N), -1);
  for (int it = 0; it < 200; ++it) {
    bool changed = false;
    for (int n = 0; n < N; ++n) {
      int best = 0;
      double bd = (Z.col(n) - C.col(0)).squaredNorm();
      for (int k = 1; k < K; ++k) {
        const double d = (Z.col(n) - C.col(k)).squaredNorm();
        if (d < bd) {
          bd = d;
          best = k;
        }
      }
      if (assign[std::size_t(n)] != best) changed = true;
      assign[std::size_t(n)] = best;
    }
    std::vector<int> count(static_cast<std::size_t>(K), 0);
    Eigen::MatrixXd sum = Eigen::MatrixXd::Zero(D * P, K);
    for (int n = 0; n < N; ++n) {
      sum.col(assign[std::size_t(n)]) += Z.col(n);
      ++count[std::size_t(assign[std::size_t(n)])];
    }
    for (int k = 0; k < K; ++k) {
      if (count[std::size_t(k)] == 0) {
        // Empty cluster: take the sample farthest from its centre.
        int far = 0;
        double fd = -1.0;
        for (int n = 0; n < N; ++n) {
          const double d = (Z.col(n) - C.col(assign[std::size_t(n)])).squaredNorm();
          if (d > fd && count[std::size_t(assign[std::size_t(n)])] > 1) {
            fd = d;
            far = n;
          }
        }
        --count[std::size_t(assign[std::size_t(far)])];
        sum.col(assign[std::size_t(far)]) -= Z.col(far);
        assign[std::size_t(far)] = k;
        count[std::size_t(k)] = 1;
        sum.col(k) = Z.col(far);
        changed = true;
      }
    }
    for (int k = 0; k < K; ++k) C.col(k) = sum.col(k) / static_cast<double>(count[std::size_t(k)]);
    if (!changed) break;
  }
  std::vector<std::vector<int>> members(static_cast<std::size_t>(K));
  for (int n = 0; n < N; ++n) members[std::size_t(assign[std::size_t(n)])].push_back(n);
  TPGMM m = TPGMM::zeros(D, K, P);
  m.vars = data.vars;
  m.reg = reg;
  for (int k = 0; k < K; ++k) {
    m.priors[std::size_t(k)] = static_cast<double>(members[std::size_t(k)].size()) / N;
    for (int j = 0; j < P; ++j) sample_stats(data.X[std::size_t(j)], members[std::size_t(k)], reg, m.m(j, k), m.s(j, k));
  }
  return m;
}

double e_step(const TPData& data, const TPGMM& model, Eigen::MatrixXd* gamma) {
  const int N = data.N(), K = model.K, D = model.D;
  Eigen::MatrixXd L(K, N);
  Eigen::MatrixXd diff(D, N);
  for (int k = 0; k < K; ++k) {
    L.row(k).setConstant(std::log(model.priors[std::size_t(k)]));
    for (int j = 0; j < model.P; ++j) {
      const auto llt = factor(model.s(j, k), j, k, "E-step");
      double logdet = 0.0;
      for (int d = 0; d < D; ++d) logdet += std::log(llt.matrixLLT()(d, d));
      logdet *= 2.0;
      diff = data.X[std::size_t(j)].colwise() - model.m(j, k);
      llt.matrixL().solveInPlace(diff);
      L.row(k).array() -= 0.5 * (diff.colwise().squaredNorm().array() + (D * kLog2Pi + logdet));
    }
  }
  double ll = 0.0;
  if (gamma) gamma->resize(K, N);
  for (int n = 0; n < N; ++n) {
    const double mx = L.col(n).maxCoeff();
    const double lse = mx + std::log((L.col(n).array() - mx).exp().sum());
    ll += lse;
    if (gamma) gamma->col(n) = (L.col(n).array() - lse).exp().matrix();
  }
  return ll / N;
}

double e_step_pbdlib(const TPData& data, const TPGMM& model, Eigen::MatrixXd* gamma) {
  const int N = data.N(), K = model.K, D = model.D;
  Eigen::MatrixXd L = Eigen::MatrixXd::Ones(K, N);
  for (int k = 0; k < K; ++k) {
    for (int j = 0; j < model.P; ++j) {
      const Eigen::MatrixXd& S = model.s(j, k);
      Eigen::PartialPivLU<Eigen::MatrixXd> lu(S);
      const Eigen::MatrixXd diff = data.X[std::size_t(j)].colwise() - model.m(j, k);
      const Eigen::MatrixXd sol = lu.solve(diff);
      const double det = std::fabs(lu.determinant());
      const double norm = std::sqrt(std::pow(2.0 * M_PI, D) * det + DBL_MIN);
      for (int n = 0; n < N; ++n) L(k, n) *= std::exp(-0.5 * sol.col(n).dot(diff.col(n))) / norm;
    }
    L.row(k) *= model.priors[std::size_t(k)];
  }
  double ll = 0.0;
  if (gamma) gamma->resize(K, N);
  for (int n = 0; n < N; ++n) {
    const double s = L.col(n).sum();
    ll += std::log(s);
    if (gamma) gamma->col(n) = L.col(n) / (s + DBL_MIN);
  }
  return ll / N;
}

void m_step(const TPData& data, const Eigen::MatrixXd& gamma, double reg, TPGMM& model) {
  const int N = data.N(), D = model.D;
  Eigen::MatrixXd Xc(D, N);
  for (int k = 0; k < model.K; ++k) {
    const double nk = gamma.row(k).sum();
    if (!(nk > 0.0) || !std::isfinite(nk))
      throw std::runtime_error("EM: state " + std::to_string(k) +
                               " lost all its samples; use fewer states, another init or a larger --reg");
    model.priors[std::size_t(k)] = nk / N;
    const Eigen::RowVectorXd w = gamma.row(k) / nk;
    for (int j = 0; j < model.P; ++j) {
      const Eigen::MatrixXd& X = data.X[std::size_t(j)];
      Eigen::VectorXd mu = X * w.transpose();
      Xc = X.colwise() - mu;
      Eigen::MatrixXd S = (Xc.array().rowwise() * w.array()).matrix() * Xc.transpose();
      S = 0.5 * (S + S.transpose()).eval();
      S += reg * Eigen::MatrixXd::Identity(D, D);
      model.m(j, k) = mu;
      model.s(j, k) = S;
    }
  }
}

EMResult run_em(const TPData& data, TPGMM model, const EMOptions& opt) {
  require_data(data, model.K);
  if (opt.max_iter < 1) throw std::runtime_error("--max-iter must be at least 1");
  if (opt.min_iter < 0) throw std::runtime_error("--min-iter must not be negative");
  if (!(opt.reg >= 0.0)) throw std::runtime_error("--reg must be >= 0");
  const bool pb = opt.compat == Compat::pbdlib;
  if (!pb && !(opt.tol >= 0.0)) throw std::runtime_error("--tol must be >= 0");
  EMResult r;
  model.reg = opt.reg;
  model.vars = data.vars;
  Eigen::MatrixXd gamma;
  for (int it = 1; it <= opt.max_iter; ++it) {
    const double ll = pb ? e_step_pbdlib(data, model, &gamma) : e_step(data, model, &gamma);
    if (!std::isfinite(ll))
      throw std::runtime_error("EM iteration " + std::to_string(it) + ": log-likelihood is not finite");
    m_step(data, gamma, opt.reg, model);
    r.ll_history.push_back(ll);
    r.iterations = it;
    const double dll = it > 1 ? ll - r.ll_history[std::size_t(it - 2)] : std::numeric_limits<double>::quiet_NaN();
    if (opt.progress) opt.progress(it, ll, dll);
    if (pb) {
      if (it > opt.min_iter && (dll < opt.tol || it == opt.max_iter - 1)) break;
    } else {
      if (opt.tol > 0.0 && it > opt.min_iter && std::fabs(dll) < opt.tol) break;
    }
  }
  r.loglik = e_step(data, model, nullptr);
  if (!std::isfinite(r.loglik))
    throw std::runtime_error("EM: the log-likelihood of the final model is not finite; increase --reg or use fewer states");
  r.model = std::move(model);
  return r;
}

EMResult train_tpgmm(const TPData& data, const EMOptions& opt) {
  TPGMM init = opt.init == Init::kmeans && opt.compat == Compat::none
                   ? init_kmeans(data, opt.K, opt.reg, opt.seed)
                   : init_time_based(data, opt.K, opt.reg, opt.compat);
  return run_em(data, std::move(init), opt);
}

std::size_t parameter_count(int K, int P, int D) {
  const std::size_t k = std::size_t(K), p = std::size_t(P), d = std::size_t(D);
  return k - 1 + k * p * (d + d * (d + 1) / 2);
}

double bic(double avg_loglik, int N, int K, int P, int D) {
  return -2.0 * N * avg_loglik + static_cast<double>(parameter_count(K, P, D)) * std::log(static_cast<double>(N));
}

Selection select_states(const TPData& data, int kmin, int kmax, EMOptions opt) {
  if (kmin < 1 || kmax < kmin) throw std::runtime_error("bad --states range");
  Selection sel;
  bool have = false;
  double best_bic = 0.0;
  std::string first_error;
  for (int K = kmin; K <= kmax; ++K) {
    opt.K = K;
    SelectionRow row;
    row.K = K;
    row.params = parameter_count(K, data.P(), data.D());
    EMResult r;
    try {
      r = train_tpgmm(data, opt);
    } catch (const std::exception& e) {
      row.error = e.what();
      row.loglik = row.bic = std::numeric_limits<double>::quiet_NaN();
      if (first_error.empty()) first_error = row.error;
      sel.table.push_back(row);
      continue;
    }
    row.iterations = r.iterations;
    row.loglik = r.loglik;
    row.bic = bic(r.loglik, data.N(), K, data.P(), data.D());
    sel.table.push_back(row);
    if (!have || row.bic < best_bic) {
      best_bic = row.bic;
      sel.best = std::move(r);
      have = true;
    }
  }
  if (!have) throw std::runtime_error("no number of states in " + std::to_string(kmin) + ":" + std::to_string(kmax) +
                                      " could be trained; first failure: " + first_error);
  return sel;
}

}  // namespace bipose_train
