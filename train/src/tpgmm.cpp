#include "bipose/train/tpgmm.hpp"

#include <Eigen/Cholesky>
#include <Eigen/LU>
#include <algorithm>
#include <cfloat>
#include <cmath>
#include <cstring>
#include <limits>
#include <stdexcept>
#include <vector>

#include "bipose/core/linalg.hpp"
#include "bipose/train/csv.hpp"

namespace bipose::train {

void make_local_quats_continuous(TPData& data, const std::vector<int>& quat_starts,
                                 const std::vector<std::vector<Eigen::Index>>& demo_cols) {
  for (Eigen::MatrixXd& X : data.X)
    for (const int s : quat_starts) {
      auto q = [&](Eigen::Index c) { return X.block<4, 1>(s, c); };
      for (const auto& cols : demo_cols)
        for (std::size_t n = 1; n < cols.size(); ++n)
          if (q(cols[n]).dot(q(cols[n - 1])) < 0.0) q(cols[n]) = -q(cols[n]);
      if (demo_cols.empty() || demo_cols[0].empty()) continue;
      const std::vector<Eigen::Index>& first = demo_cols[0];
      for (std::size_t i = 1; i < demo_cols.size(); ++i) {
        const std::vector<Eigen::Index>& cols = demo_cols[i];
        double agree = 0.0;
        for (std::size_t n = 0; n < cols.size(); ++n) {
          // The first demonstration's sample at the same fraction of its duration.
          const std::size_t m =
              cols.size() < 2 ? 0
                              : static_cast<std::size_t>(std::lround(double(n) * double(first.size() - 1) /
                                                                     double(cols.size() - 1)));
          agree += q(cols[n]).dot(q(first[m]));
        }
        if (agree < 0.0)
          for (const Eigen::Index c : cols) q(c) = -q(c);
      }
    }
}

namespace {
// ---- blocked E- and M-step kernels ----------------------------------------
// The samples are processed in blocks of kBlock: a block's data (transposed,
// so that each variable's samples are contiguous) and scratch stay in cache,
// so the cost per sample does not grow with N, and the scratch memory is
// O(kBlock (K + D)) instead of several D x N temporaries per state and frame.
// Inside a block the arithmetic runs on tiles of kTile samples in two-double
// vectors (la::Simd<double>::V). Deterministic: fixed blocks, tiles and order.
constexpr Eigen::Index kBlock = 256;
// Leading dimension of the sample-major scratch: 256 doubles (2 KiB) would put
// every column of a tile in the same few L1 sets (conflict misses); one cache
// line more spreads them.
constexpr Eigen::Index kLd = kBlock + 8;
constexpr int kTile = 8;
constexpr int kVecs = kTile / 2;
#if BIPOSE_RT_SIMD
using V2 = la::Simd<double>::V;
using la::vload;
using la::vstore;
#else
// la:: has no vector type where BIPOSE_RT_SIMD is off (hosts without SSE2,
// -DBIPOSE_NO_SIMD): the same GCC/Clang vector type and memcpy loads (NEON on
// AArch64, scalar pairs elsewhere), the same operations in the same order.
typedef double V2 __attribute__((vector_size(16)));
inline V2 vload(const double* p) {
  V2 v;
  std::memcpy(&v, p, sizeof v);
  return v;
}
inline void vstore(double* p, V2 v) { std::memcpy(p, &v, sizeof v); }
#endif
static_assert(sizeof(V2) == 2 * sizeof(double), "the tiles hold two doubles per vector");

// A responsibility at or below this contributes nothing a double can hold to
// a state's sums (a term gamma |x - mu|^2 / N_k <= 1e-300 * 1e24 for inputs
// within +-1e12): the M-step skips tiles whose eight responsibilities all are.
constexpr double kNegligibleResponsibility = 1e-300;
// With reg > 0 every covariance is >= reg I, so the M-step also drops a term
// w_n (x_n - mu)(x_n - mu)^T whose norm, bounded by w_n 2 (|x_n|^2 + |mu|^2),
// is at most kDropped reg / N: all N of them together change a covariance by
// at most 2^-60 reg, far below the rounding of its sums. In long overlapping
// demonstrations this skips most tiles (responsibilities of 1e-30 and less).
constexpr double kDropped = 0x1p-60;

/// One block of one frame, transposed: Xt(n, d) for n < rows (b rounded up to
/// kTile; the padding repeats the last sample, so every value stays finite).
struct Block {
  Eigen::MatrixXd Xt;
  Eigen::VectorXd xx;  // |x_n|^2, after norms()
  Eigen::Index b = 0, rows = 0;
  Block(int D) : Xt(kLd, D), xx(kBlock) {}
  void norms() { xx.head(rows) = Xt.topRows(rows).rowwise().squaredNorm(); }
  void load(const Eigen::MatrixXd& X, Eigen::Index n0, Eigen::Index count) {
    b = count;
    rows = (count + kTile - 1) / kTile * kTile;
    // 2 x 2 transposes in registers (Eigen's transposed copy goes one scalar
    // at a time).
    const Eigen::Index D = X.rows(), ld = Xt.outerStride();
    const double* src = X.data() + n0 * D;
    double* dst = Xt.data();
    Eigen::Index n = 0;
    for (; n + 1 < b; n += 2) {
      const double* a = src + n * D;
      Eigen::Index d = 0;
      for (; d + 1 < D; d += 2) {
        const V2 p = vload(a + d), q = vload(a + D + d);
        vstore(dst + d * ld + n, V2{p[0], q[0]});
        vstore(dst + (d + 1) * ld + n, V2{p[1], q[1]});
      }
      if (d < D) vstore(dst + d * ld + n, V2{a[d], a[D + d]});
    }
    for (; n < b; ++n)
      for (Eigen::Index d = 0; d < D; ++d) dst[d * ld + n] = src[n * D + d];
    for (n = b; n < rows; ++n) Xt.row(n) = Xt.row(b - 1);
  }
};

/// q[n] = |L^-1 (x_n - mu)|^2 over a block, by forward substitution
/// y_r = (x_r - mu_r - sum_{c<r} L_rc y_c) / L_rr on tiles of kTile samples.
/// L: the factor in la:: packed storage (la::pidx); inv_diag = 1 / L_rr; y:
/// D * kVecs scratch. (la::forward solves one right-hand side, with its sums
/// in another order: the trainer keeps its own association, and its models.)
void mahalanobis(const Block& blk, const double* mu, const double* L, const double* inv_diag, V2* y, double* q) {
  const int D = static_cast<int>(blk.Xt.cols());
  const Eigen::Index ld = blk.Xt.outerStride();
  // Rows are taken two at a time (r, r + 1), so each y_c loaded serves both.
  auto start = [&](int r, Eigen::Index t, V2* s) {
    const double* xr = blk.Xt.data() + r * ld + t;
    const double m = mu[r];  // vector - scalar: the scalar in both lanes
    for (int i = 0; i < kVecs; ++i) s[i] = vload(xr + 2 * i) - m;
  };
  auto finish = [&](int r, const V2* s, V2* acc) {
    const double id = inv_diag[r];
    for (int i = 0; i < kVecs; ++i) {
      y[r * kVecs + i] = s[i] * id;
      acc[i] += y[r * kVecs + i] * y[r * kVecs + i];
    }
  };
  for (Eigen::Index t = 0; t < blk.rows; t += kTile) {
    V2 acc[kVecs] = {};
    int r = 0;
    for (; r + 1 < D; r += 2) {
      const double* l0 = L + la::pidx(r, 0);  // row r, then row r + 1
      const double* l1 = L + la::pidx(r + 1, 0);
      V2 s0[kVecs], s1[kVecs];
      start(r, t, s0);
      start(r + 1, t, s1);
      for (int c = 0; c < r; ++c) {
        const double a0 = l0[c], a1 = l1[c];
        for (int i = 0; i < kVecs; ++i) {
          const V2 yc = y[c * kVecs + i];
          s0[i] -= a0 * yc;
          s1[i] -= a1 * yc;
        }
      }
      finish(r, s0, acc);
      const double a1 = l1[r];
      for (int i = 0; i < kVecs; ++i) s1[i] -= a1 * y[r * kVecs + i];
      finish(r + 1, s1, acc);
    }
    if (r < D) {
      const double* l0 = L + la::pidx(r, 0);
      V2 s0[kVecs];
      start(r, t, s0);
      for (int c = 0; c < r; ++c) {
        const double a0 = l0[c];
        for (int i = 0; i < kVecs; ++i) s0[i] -= a0 * y[c * kVecs + i];
      }
      finish(r, s0, acc);
    }
    for (int i = 0; i < kVecs; ++i) vstore(q + t + 2 * i, acc[i]);
  }
}

/// S (lower triangle) += sum_n w_n (x_n - mu)(x_n - mu)^T over a block, on
/// the tiles with a non-negligible term (a responsibility above
/// kNegligibleResponsibility and a bound on the term's norm above tau, see
/// kDropped; blk.norms() done): they are centred and weighted into
/// U, W (kBlock x D, compacted), then 2 x 4 entries of S at a time run over
/// the compacted samples in registers.
void scatter(const Block& blk, const double* mu, const double* w, double gamma_scale, double tau,
             Eigen::MatrixXd& U, Eigen::MatrixXd& W, Eigen::MatrixXd& S) {
  const int D = static_cast<int>(blk.Xt.cols());
  double mm = 0.0;
  for (int d = 0; d < D; ++d) mm += mu[d] * mu[d];
  const double* xx = blk.xx.data();
  Eigen::Index a = 0;  // compacted samples
  for (Eigen::Index t = 0; t < blk.rows; t += kTile) {
    bool any = false;
    for (int i = 0; i < kTile; ++i)
      any = any || (w[t + i] * gamma_scale > kNegligibleResponsibility && w[t + i] * 2.0 * (xx[t + i] + mm) > tau);
    if (!any) continue;
    V2 wt[kVecs];
    for (int i = 0; i < kVecs; ++i) wt[i] = vload(w + t + 2 * i);
    for (int d = 0; d < D; ++d) {
      const double* x = blk.Xt.col(d).data() + t;
      double* u = U.col(d).data() + a;
      double* wu = W.col(d).data() + a;
      const double m = mu[d];
      for (int i = 0; i < kVecs; ++i) {
        const V2 ui = vload(x + 2 * i) - m;
        vstore(u + 2 * i, ui);
        vstore(wu + 2 * i, ui * wt[i]);
      }
    }
    a += kTile;
  }
  if (a == 0) return;
  for (int r0 = 0; r0 < D; r0 += 2) {
    const int rn = std::min(2, D - r0);
    const double* wr[2] = {W.col(r0).data(), W.col(std::min(r0 + 1, D - 1)).data()};
    for (int c0 = 0; c0 < r0 + rn; c0 += 4) {
      const double* uc[4];
      for (int j = 0; j < 4; ++j) uc[j] = U.col(std::min(c0 + j, D - 1)).data();
      V2 acc[2][4] = {};
      for (Eigen::Index n = 0; n < a; n += 2) {
        const V2 w0 = vload(wr[0] + n), w1 = vload(wr[1] + n);
        for (int j = 0; j < 4; ++j) {
          const V2 u = vload(uc[j] + n);
          acc[0][j] += w0 * u;
          acc[1][j] += w1 * u;
        }
      }
      for (int i = 0; i < rn; ++i)
        for (int j = 0; j < 4 && c0 + j <= r0 + i; ++j) S(r0 + i, c0 + j) += acc[i][j][0] + acc[i][j][1];
    }
  }
}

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

std::string time_bin_shortfall(const TPData& data, int K, Compat compat) {
  require_data(data, K);
  const std::vector<int> bin = time_bins(data.input, K, compat);
  std::vector<int> count(static_cast<std::size_t>(K), 0);
  for (int b : bin)
    if (b >= 0) ++count[std::size_t(b)];
  const double tmin = data.input.minCoeff(), tmax = data.input.maxCoeff();
  for (int i = 0; i < K; ++i)
    if (count[std::size_t(i)] < 2)
      return "too few samples per time bin: bin " + std::to_string(i + 1) + " of " + std::to_string(K) + " [" +
             num(tmin + (tmax - tmin) * i / K) + ", " + num(tmin + (tmax - tmin) * (i + 1) / K) + ") holds " +
             std::to_string(count[std::size_t(i)]) + " sample(s), at least 2 are needed; use fewer states or more data";
  return {};
}

void check_time_bins(const TPData& data, int K, Compat compat) {
  std::string shortfall = time_bin_shortfall(data, K, compat);
  if (!shortfall.empty()) throw InputError(std::move(shortfall));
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
  const int N = data.N(), K = model.K, D = model.D, P = model.P;
  // Per state and frame: the Cholesky factor in la:: packed storage with its
  // reciprocal diagonal, and D log 2pi + log det Sigma.
  const std::size_t packed = std::size_t(la::packed_size(D));
  std::vector<double> Lp(std::size_t(K * P) * packed), inv_diag(std::size_t(K * P * D)), cst(std::size_t(K * P));
  for (int k = 0; k < K; ++k)
    for (int j = 0; j < P; ++j) {
      const std::size_t kj = std::size_t(k * P + j);
      const auto llt = factor(model.s(j, k), j, k, "E-step");
      const Eigen::MatrixXd& f = llt.matrixLLT();
      double* Lkj = &Lp[kj * packed];
      for (int r = 0; r < D; ++r) {
        for (int c = 0; c <= r; ++c) Lkj[la::pidx(r, c)] = f(r, c);
        inv_diag[kj * std::size_t(D) + std::size_t(r)] = 1.0 / f(r, r);
      }
      cst[kj] = D * la::kLog2Pi<double> + la::log_det(Lkj, D);
    }
  if (gamma) gamma->resize(K, N);
  std::vector<Block> blk(static_cast<std::size_t>(P), Block(D));
  std::vector<V2> y(std::size_t(D) * kVecs);
  Eigen::MatrixXd L(kLd, K);  // log rho, sample-major within the block
  Eigen::VectorXd q(kBlock);
  Eigen::ArrayXd mx(kBlock), lse(kBlock), sum(kBlock);
  double ll = 0.0;
  for (Eigen::Index n0 = 0; n0 < N; n0 += kBlock) {
    const Eigen::Index b = std::min<Eigen::Index>(kBlock, N - n0);
    for (int j = 0; j < P; ++j) blk[std::size_t(j)].load(data.X[std::size_t(j)], n0, b);
    for (int k = 0; k < K; ++k) {
      auto lk = L.col(k);
      lk.setConstant(std::log(model.priors[std::size_t(k)]));
      for (int j = 0; j < P; ++j) {
        const std::size_t kj = std::size_t(k * P + j);
        mahalanobis(blk[std::size_t(j)], model.m(j, k).data(), &Lp[kj * packed], &inv_diag[kj * std::size_t(D)], y.data(),
                    q.data());
        lk.head(blk[0].rows).array() -= 0.5 * (q.head(blk[0].rows).array() + cst[kj]);
      }
    }
    // Log-sum-exp per sample, vectorised across the block's samples; the
    // exponentials are taken once, in place (column by column: the transposed
    // copy into gamma would evaluate them one scalar call at a time), and
    // serve both the log-likelihood and the responsibilities.
    auto Lb = L.topRows(b).array();
    mx.head(b) = Lb.rowwise().maxCoeff();
    Lb.colwise() -= mx.head(b);
    Lb = Lb.exp();
    sum.head(b) = Lb.rowwise().sum();
    lse.head(b) = mx.head(b) + sum.head(b).log();
    for (Eigen::Index n = 0; n < b; ++n) ll += lse[n];
    if (gamma) {
      sum.head(b) = sum.head(b).inverse();
      gamma->middleCols(n0, b) = (Lb.colwise() * sum.head(b)).matrix().transpose();
    }
  }
  return ll / N;
}

double e_step_pbdlib(const TPData& data, const TPGMM& model, Eigen::MatrixXd* gamma) {
  const int N = data.N(), K = model.K, D = model.D, P = model.P;
  std::vector<Eigen::PartialPivLU<Eigen::MatrixXd>> lu;
  std::vector<double> norm;
  for (int k = 0; k < K; ++k)
    for (int j = 0; j < P; ++j) {
      lu.emplace_back(model.s(j, k));
      const double det = std::fabs(lu.back().determinant());
      norm.push_back(std::sqrt(std::pow(2.0 * M_PI, D) * det + DBL_MIN));
    }
  if (gamma) gamma->resize(K, N);
  // Block by block (the same arithmetic per sample as one pass over all N).
  Eigen::MatrixXd L(K, kBlock), diff(D, kBlock), sol(D, kBlock);
  double ll = 0.0;
  for (Eigen::Index n0 = 0; n0 < N; n0 += kBlock) {
    const Eigen::Index b = std::min<Eigen::Index>(kBlock, N - n0);
    L.leftCols(b).setOnes();
    for (int k = 0; k < K; ++k) {
      for (int j = 0; j < P; ++j) {
        const std::size_t kj = std::size_t(k * P + j);
        diff.leftCols(b) = data.X[std::size_t(j)].middleCols(n0, b).colwise() - model.m(j, k);
        sol.leftCols(b) = lu[kj].solve(diff.leftCols(b));
        for (Eigen::Index n = 0; n < b; ++n) L(k, n) *= std::exp(-0.5 * sol.col(n).dot(diff.col(n))) / norm[kj];
      }
      L.row(k).head(b) *= model.priors[std::size_t(k)];
    }
    for (Eigen::Index n = 0; n < b; ++n) {
      const double s = L.col(n).sum();
      ll += std::log(s);
      if (gamma) gamma->col(n0 + n) = L.col(n) / (s + DBL_MIN);
    }
  }
  return ll / N;
}

void m_step(const TPData& data, const Eigen::MatrixXd& gamma, double reg, TPGMM& model) {
  const int N = data.N(), D = model.D, K = model.K, P = model.P;
  // Weights w_nk = gamma_nk / N_k (priors N_k / N).
  Eigen::VectorXd inv_nk(K);
  for (int k = 0; k < K; ++k) {
    const double nk = gamma.row(k).sum();
    if (!(nk > 0.0) || !std::isfinite(nk))
      throw std::runtime_error("EM: state " + std::to_string(k) +
                               " lost all its samples; use fewer states, another init or a larger --reg");
    model.priors[std::size_t(k)] = nk / N;
    inv_nk[k] = 1.0 / nk;
  }
  // Means: sum over blocks of X w^T, every state at once (D x K per frame).
  std::vector<Eigen::MatrixXd> M(std::size_t(P), Eigen::MatrixXd::Zero(D, K));
  Eigen::MatrixXd Wt(kBlock, K);
  for (Eigen::Index n0 = 0; n0 < N; n0 += kBlock) {
    const Eigen::Index b = std::min<Eigen::Index>(kBlock, N - n0);
    Wt.topRows(b) = gamma.middleCols(n0, b).transpose() * inv_nk.asDiagonal();
    for (int j = 0; j < P; ++j) M[std::size_t(j)].noalias() += data.X[std::size_t(j)].middleCols(n0, b) * Wt.topRows(b);
  }
  // Covariances: the weighted ML scatter about the new means, block by block
  // (lower triangle), then mirrored, + reg I.
  std::vector<Eigen::MatrixXd> S(std::size_t(K * P), Eigen::MatrixXd::Zero(D, D));
  std::vector<Block> blk(static_cast<std::size_t>(P), Block(D));
  Eigen::MatrixXd U(kLd, D), W(kLd, D);
  Eigen::VectorXd w(kBlock);
  const double tau = kDropped * reg / N;
  for (Eigen::Index n0 = 0; n0 < N; n0 += kBlock) {
    const Eigen::Index b = std::min<Eigen::Index>(kBlock, N - n0);
    for (int j = 0; j < P; ++j) {
      blk[std::size_t(j)].load(data.X[std::size_t(j)], n0, b);
      blk[std::size_t(j)].norms();
    }
    for (int k = 0; k < K; ++k) {
      w.head(b) = gamma.row(k).segment(n0, b).transpose() * inv_nk[k];
      w.segment(b, blk[0].rows - b).setZero();  // padding
      for (int j = 0; j < P; ++j)
        scatter(blk[std::size_t(j)], M[std::size_t(j)].col(k).data(), w.data(), 1.0 / inv_nk[k], tau, U, W,
                S[std::size_t(k * P + j)]);
    }
  }
  for (int k = 0; k < K; ++k)
    for (int j = 0; j < P; ++j) {
      Eigen::MatrixXd& Skj = S[std::size_t(k * P + j)];
      Skj.triangularView<Eigen::StrictlyUpper>() = Skj.transpose();
      Skj += reg * Eigen::MatrixXd::Identity(D, D);
      model.m(j, k) = M[std::size_t(j)].col(k);
      model.s(j, k) = Skj;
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
  bool met = false;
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
      met = it > opt.min_iter && dll < opt.tol;
      if (met || (it > opt.min_iter && it == opt.max_iter - 1)) break;
    } else {
      met = opt.tol > 0.0 && it > opt.min_iter && std::fabs(dll) < opt.tol;
      if (met) break;
    }
  }
  // tol = 0 asks for exactly max_iter iterations: nothing was left unmet.
  r.capped = !met && (pb || opt.tol > 0.0);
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
    row.capped = r.capped;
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

}  // namespace bipose::train
