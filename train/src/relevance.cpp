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
#include "bipose/train/reproduce.hpp"

namespace bipose::train {

std::vector<OutputBlock> output_blocks(const TPGMM& m) {
  std::vector<OutputBlock> out;
  std::string last_stem;
  for (int d = 1; d < m.D; ++d) {
    const std::string& v = m.vars[std::size_t(d)];
    const std::string stem = v.size() > 1 ? v.substr(0, v.size() - 1) : v;
    if (out.empty() || last_stem != stem) {
      // Block names key the JSON and name the CSV columns: never twice.
      auto taken = [&out](const std::string& n) {
        return std::any_of(out.begin(), out.end(), [&n](const OutputBlock& b) { return b.name == n; });
      };
      std::string name = stem;
      for (int n = 0; taken(name); ++n)
        name = stem + "_" + std::to_string(d) + (n > 0 ? "_" + std::to_string(n) : std::string());
      out.push_back({name, d, 0});
      last_stem = stem;
    }
    ++out.back().size;
  }
  return out;
}

ProfileTimes profile_times(const TPGMM& m, double step) {
  if (!(step >= kMinProfileStep && step <= kMaxProfileStep))
    throw std::runtime_error("frame relevance: the time step must be in [" + format_g6(kMinProfileStep) + ", " +
                             format_g6(kMaxProfileStep) + "] s, got " + format_g6(step));
  const bipose::InputRange<double> r = trained_range(m);
  if (!std::isfinite(r.begin) || !std::isfinite(r.end))
    throw std::runtime_error("frame relevance: the model's trained input range is not finite");
  ProfileTimes p;
  p.begin = r.begin;
  p.end = r.end;
  p.step = step;
  const double cap = double(kMaxProfileRows);
  if (std::floor(r.end / step) - std::ceil(r.begin / step) + 1.0 > cap) {
    p.step = (r.end - r.begin) / (cap - 1.0);
    p.widened = true;
  }
  // Multiples of the step: round times (0, 0.05, ...) whatever the range's
  // ends; the loop is bounded by the cap whatever the rounding.
  const double i0 = std::ceil(r.begin / p.step);
  for (std::size_t i = 0; i < kMaxProfileRows; ++i) {
    const double t = (i0 + double(i)) * p.step;
    if (t > r.end) break;
    if (t >= r.begin && (p.t.empty() || t > p.t.back())) p.t.push_back(t);
  }
  if (p.t.empty()) p.t.push_back(0.5 * (r.begin + r.end));
  return p;
}

std::vector<double> relevance_times(const TPGMM& m, double step) { return profile_times(m, step).t; }

std::vector<std::string> format_times(const std::vector<double>& t) {
  std::vector<std::string> out(t.size());
  char buf[32];
  for (int digits = 6; digits <= 17; ++digits) {
    bool distinct = true;
    for (std::size_t i = 0; i < t.size(); ++i) {
      std::snprintf(buf, sizeof buf, "%.*g", digits, t[i]);
      out[i] = buf;
      if (i > 0 && out[i] == out[i - 1]) distinct = false;
    }
    if (distinct) break;
  }
  return out;
}

FrameRelevance frame_relevance(const TPGMM& m, const bipose::ModelInfo& info, const std::vector<double>& t) {
  FrameRelevance r;
  r.blocks = output_blocks(m);
  if (r.blocks.empty()) throw std::runtime_error("frame relevance: the model has no output variables");
  for (int j = 0; j < m.P; ++j) r.frames.push_back(frame_name(info, j));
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
    if (!std::isfinite(mx))
      throw std::runtime_error("frame relevance: no state weighs at " + m.vars[0] + " = " + format_g6(ti) +
                               " (its distance from every state's time mean overflows that state's variance)");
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
  const std::vector<std::string> times = format_times(r.t);
  for (std::size_t i = 0; i < r.t.size(); ++i) o << (i ? ", " : "") << times[i];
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
  const std::vector<std::string> times = format_times(r.t);
  for (std::size_t i = 0; i < r.t.size(); ++i) {
    o << times[i];
    for (std::size_t b = 0; b < r.blocks.size(); ++b)
      for (std::size_t j = 0; j < r.frames.size(); ++j) o << "," << num(r.weight[i][b][j]);
    o << "\n";
  }
  return o.str();
}

}  // namespace bipose::train
