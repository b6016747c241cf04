// Task-parameterized GMM: data, model, initialisation, EM and BIC
// (docs/training.md "EM semantics").
//
// Data: N samples seen from P frames; X[j] (D x N) holds the frame-local
// samples X^(j) = A_j^-1 (xi - b_j). Variable 0 is the GMR input (time) and
// `input` keeps its global value per sample (used by the time-based init).
// Model: priors pi_k shared by all frames; mu[j*K + k], sigma[j*K + k] are
// frame-local, like the model file's payload.
//
// Default semantics, iteration i = 1, 2, ...:
//   E-step with the current parameters, in the log domain (log-sum-exp):
//     log rho_nk = log pi_k + sum_j log N(X^(j)_n | mu_k^(j), Sigma_k^(j)),
//     LL_i = mean_n log sum_k rho_nk,  gamma_nk = rho_nk / sum_k rho_nk;
//   M-step: pi_k = sum_n gamma_nk / N, mu = weighted mean, Sigma = weighted
//     ML covariance + reg I (then symmetrised);
//   stop when i == max_iter, or when tol > 0, i > min_iter and |LL_i - LL_{i-1}| < tol.
// The returned model is the one after the last M-step; `loglik` is the
// average log-likelihood of that final model (one more E-step).
// Compat::pbdlib reproduces pbdlib-matlab's init_tensorGMM_timeBased +
// EM_tensorGMM (linear-domain E-step with realmin guard, half-open bins, init
// covariance + 1e-4 I, stop when i > min_iter and (LL_i - LL_{i-1} < tol or
// i == max_iter - 1)).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

namespace bipose::train {

struct TPData {
  std::vector<std::string> vars;   // D names
  Eigen::VectorXd input;           // N: global GMR input per sample
  std::vector<Eigen::MatrixXd> X;  // P matrices, D x N, frame-local
  int D() const { return X.empty() ? 0 : static_cast<int>(X[0].rows()); }
  int N() const { return static_cast<int>(input.size()); }
  int P() const { return static_cast<int>(X.size()); }
};

/// Makes every frame-local quaternion block (rows start .. start + 3 of each
/// X[j]) sign-continuous within each demonstration (a sample takes the sign
/// nearest the previous one), then negates whole demonstrations, block by
/// block, to agree with the first one (the sign of larger summed dot product
/// at matched normalised time). The measured inputs were aligned to fixed
/// hemisphere references, so a stream turning beyond one flips sign there;
/// these data do not (docs/training.md "Hemisphere consistency"). q and -q
/// are one rotation, so the frames' rotations are unchanged. demo_cols: each
/// demonstration's columns, in time order.
void make_local_quats_continuous(TPData& data, const std::vector<int>& quat_starts,
                                 const std::vector<std::vector<Eigen::Index>>& demo_cols);

struct TPGMM {
  int D = 0, K = 0, P = 0;
  std::vector<std::string> vars;
  std::vector<double> priors;         // K
  std::vector<Eigen::VectorXd> mu;    // P*K, index j*K + k
  std::vector<Eigen::MatrixXd> sigma; // P*K, index j*K + k
  double reg = 0.0;                   // regularisation used in training (GMR output covariance)
  const Eigen::VectorXd& m(int j, int k) const { return mu[std::size_t(j * K + k)]; }
  const Eigen::MatrixXd& s(int j, int k) const { return sigma[std::size_t(j * K + k)]; }
  Eigen::VectorXd& m(int j, int k) { return mu[std::size_t(j * K + k)]; }
  Eigen::MatrixXd& s(int j, int k) { return sigma[std::size_t(j * K + k)]; }
  static TPGMM zeros(int D, int K, int P);
};

enum class Init { time, kmeans };
enum class Compat { none, pbdlib };

struct EMOptions {
  int K = 10;
  Init init = Init::time;
  Compat compat = Compat::none;
  double reg = 1e-4;
  int min_iter = 5;
  int max_iter = 1000;  // the default task converges in about 200 (docs/training.md)
  double tol = 1e-5;
  std::uint64_t seed = 1;
  /// Called after every iteration: (iteration, LL_i, LL_i - LL_{i-1}; NaN for i = 1).
  std::function<void(int, double, double)> progress;
};

struct EMResult {
  TPGMM model;
  int iterations = 0;
  /// EM stopped at max_iter while tol > 0 was not met (the model may still move).
  bool capped = false;
  double loglik = 0.0;              // average log-likelihood of the final model
  std::vector<double> ll_history;   // LL_i of every iteration
};

/// Time bins of [min input, max input] (K equal bins, [lo, hi), the last one
/// closed unless pbdlib): bin index per sample, -1 for none.
std::vector<int> time_bins(const Eigen::VectorXd& input, int K, Compat compat);
/// The first bin of K holding fewer than 2 samples, described (the message of
/// check_time_bins), or empty when every bin is filled. Throws only on
/// malformed data (empty, inconsistent frames, K < 1).
std::string time_bin_shortfall(const TPData& data, int K, Compat compat);
/// Throws InputError with time_bin_shortfall's description when a bin is short.
void check_time_bins(const TPData& data, int K, Compat compat);

TPGMM init_time_based(const TPData& data, int K, double reg, Compat compat = Compat::none);
/// Lloyd's k-means on the stacked frame-local data, centres drawn from the
/// samples by a splitmix64 stream seeded with `seed` (identical on every platform).
TPGMM init_kmeans(const TPData& data, int K, double reg, std::uint64_t seed);

/// Log-domain E-step: fills gamma (K x N) if given, returns the average log-likelihood.
double e_step(const TPData& data, const TPGMM& model, Eigen::MatrixXd* gamma);
/// pbdlib's linear-domain E-step (realmin guard).
double e_step_pbdlib(const TPData& data, const TPGMM& model, Eigen::MatrixXd* gamma);
void m_step(const TPData& data, const Eigen::MatrixXd& gamma, double reg, TPGMM& model);

/// EM from a given initial model.
EMResult run_em(const TPData& data, TPGMM model, const EMOptions& opt);
/// Init (per options) then EM.
EMResult train_tpgmm(const TPData& data, const EMOptions& opt);

/// K-1 + K P (D + D(D+1)/2).
std::size_t parameter_count(int K, int P, int D);
/// -2 N LL + params ln N.
double bic(double avg_loglik, int N, int K, int P, int D);

struct SelectionRow {
  int K = 0;
  int iterations = 0;
  bool capped = false;
  double loglik = 0.0;
  std::size_t params = 0;
  double bic = 0.0;
  std::string error;  // non-empty: this K could not be trained (bic NaN)
};
struct Selection {
  EMResult best;
  std::vector<SelectionRow> table;
};
/// Trains every K in [kmin, kmax] and keeps the smallest BIC (first on ties).
/// A K that fails (too few samples per bin, a collapsed state) is reported in
/// its row and skipped; throws if every K fails.
Selection select_states(const TPData& data, int kmin, int kmax, EMOptions opt);

}  // namespace bipose::train
