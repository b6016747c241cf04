// Frame relevance; see relevance.hpp.
#include "bipose/train/relevance.hpp"

#include <Eigen/Cholesky>
#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>
#include <stdexcept>

#include "bipose/train/csv.hpp"
#include "bipose/train/model_io.hpp"

namespace bipose::train {

std::vector<OutputBlock> output_blocks(const TPGMM& m) {
  std::vector<OutputBlock> out;
  for (int d = 1; d < m.D; ++d) {
    const std::string& v = m.vars[std::size_t(d)];
    const std::string stem = v.size() > 1 ? v.substr(0, v.size() - 1) : v;
    if (out.empty() || out.back().name != stem) out.push_back({stem, d, 0});
    ++out.back().size;
  }
  return out;
}

std::vector<double> relevance_times(const TPGMM& m, double step) {
  if (!(step > 0)) throw std::runtime_error("frame relevance: the time step must be > 0");
  double end = 0;
  for (int k = 0; k < m.K; ++k) end = std::max(end, m.m(0, k)[0] + 2.0 * std::sqrt(std::max(0.0, m.s(0, k)(0, 0))));
  std::vector<double> t;
  const long n = std::lround(std::floor(end / step + 1e-9));
  for (long i = 0; i <= n; ++i) t.push_back(double(i) * step);
  return t;
}

FrameRelevance frame_relevance(const TPGMM& m, const bipose::ModelInfo& info, const std::vector<double>& t) {
  FrameRelevance r;
  r.blocks = output_blocks(m);
  if (r.blocks.empty()) throw std::runtime_error("frame relevance: the model has no output variables");
  for (int j = 0; j < m.P; ++j) r.frames.push_back(frame_kind_name(info.frame_kind[j]));
  r.t = t;
  const std::size_t B = r.blocks.size(), P = std::size_t(m.P), K = std::size_t(m.K);
  // Per state: r_jkb and the reg share.
  std::vector<double> rel(K * B * P), share(K * B * P);
  for (std::size_t k = 0; k < K; ++k) {
    for (std::size_t b = 0; b < B; ++b) {
      const int a = r.blocks[b].first, n = r.blocks[b].size;
      double sum = 0;
      std::vector<double> tr(P);
      for (std::size_t j = 0; j < P; ++j) {
        const Eigen::MatrixXd& S = m.s(int(j), int(k));
        const Eigen::MatrixXd c = S.block(a, a, n, n) - S.block(a, 0, n, 1) * S.block(0, a, 1, n) / S(0, 0);
        const Eigen::LDLT<Eigen::MatrixXd> ldlt(c);
        if (ldlt.info() != Eigen::Success || !(ldlt.vectorD().minCoeff() > 0))
          throw std::runtime_error("frame relevance: conditional covariance of block " + r.blocks[b].name + " in frame " +
                                   std::to_string(j) + ", state " + std::to_string(k) + " is not positive definite");
        tr[j] = ldlt.solve(Eigen::MatrixXd::Identity(n, n)).trace();
        sum += tr[j];
        share[(k * B + b) * P + j] = m.reg * double(n) / c.trace();
      }
      for (std::size_t j = 0; j < P; ++j) rel[(k * B + b) * P + j] = tr[j] / sum;
    }
  }
  for (double ti : t) {
    // GMR weights h_k(t) in the log domain (frame 0's marginal of t).
    std::vector<double> lw(K);
    double mx = -INFINITY;
    for (std::size_t k = 0; k < K; ++k) {
      const double v = m.s(0, int(k))(0, 0), d = ti - m.m(0, int(k))[0];
      lw[k] = std::log(m.priors[k]) - 0.5 * (d * d / v + std::log(2 * M_PI * v));
      mx = std::max(mx, lw[k]);
    }
    double z = 0;
    for (double& x : lw) z += (x = std::exp(x - mx));
    std::vector<std::vector<double>> w(B, std::vector<double>(P, 0.0)), s(B, std::vector<double>(P, 0.0));
    for (std::size_t k = 0; k < K; ++k)
      for (std::size_t b = 0; b < B; ++b)
        for (std::size_t j = 0; j < P; ++j) {
          w[b][j] += lw[k] / z * rel[(k * B + b) * P + j];
          s[b][j] += lw[k] / z * share[(k * B + b) * P + j];
        }
    r.weight.push_back(std::move(w));
    r.reg_share.push_back(std::move(s));
  }
  return r;
}

namespace {
std::string num(double v) { return format_g6(v); }
}  // namespace

std::string relevance_json(const FrameRelevance& r) {
  std::ostringstream o;
  o << "{\n  \"definition\": \"w_jb(t) = sum_k h_k(t) tr(Lambda_jkb) / sum_i tr(Lambda_ikb); Lambda_jkb: precision "
       "of block b conditioned on t, frame j, state k; h_k(t): GMR weights (docs/training.md)\",\n  \"frames\": [";
  for (std::size_t j = 0; j < r.frames.size(); ++j) o << (j ? ", " : "") << '"' << r.frames[j] << '"';
  o << "],\n  \"blocks\": [";
  for (std::size_t b = 0; b < r.blocks.size(); ++b)
    o << (b ? ", " : "") << "{\"name\": \"" << r.blocks[b].name << "\", \"first\": " << r.blocks[b].first
      << ", \"size\": " << r.blocks[b].size << "}";
  o << "],\n  \"t\": [";
  for (std::size_t i = 0; i < r.t.size(); ++i) o << (i ? ", " : "") << num(r.t[i]);
  o << "]";
  for (const char* what : {"weight", "reg_share"}) {
    const auto& x = std::string(what) == "weight" ? r.weight : r.reg_share;
    o << ",\n  \"" << what << "\": {";
    for (std::size_t b = 0; b < r.blocks.size(); ++b) {
      o << (b ? ",\n    " : "\n    ") << '"' << r.blocks[b].name << "\": {";
      for (std::size_t j = 0; j < r.frames.size(); ++j) {
        o << (j ? ", " : "") << '"' << r.frames[j] << "\": [";
        for (std::size_t i = 0; i < r.t.size(); ++i) o << (i ? ", " : "") << num(x[i][b][j]);
        o << "]";
      }
      o << "}";
    }
    o << "\n  }";
  }
  o << "\n}\n";
  return o.str();
}

std::string relevance_csv(const FrameRelevance& r) {
  std::ostringstream o;
  o << "t";
  for (const auto& b : r.blocks)
    for (const auto& f : r.frames) o << ",w_" << b.name << "_" << f;
  o << "\n";
  for (std::size_t i = 0; i < r.t.size(); ++i) {
    o << num(r.t[i]);
    for (std::size_t b = 0; b < r.blocks.size(); ++b)
      for (std::size_t j = 0; j < r.frames.size(); ++j) o << "," << num(r.weight[i][b][j]);
    o << "\n";
  }
  return o.str();
}

}  // namespace bipose::train
