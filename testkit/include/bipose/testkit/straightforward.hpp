// The dense reference: the straightforward reproduction (as the PbDlib C++
// port writes it), dynamic Eigen matrices, every frame's A Sigma A^T and an
// inverse per frame and component every tick, then the product and GMR.
// Heap-allocating on purpose. The one reference the conformance tests compare
// the runtime with, and the baseline of bench/bench_runtime.cpp. Independent
// of runtime/ and of la:: (shares only core's frames and core's rule for an
// input outside the trained range, core/mixture.hpp).
#pragma once

#include <Eigen/Dense>
#include <cmath>
#include <vector>

#include "bipose/core/frames.hpp"
#include "bipose/core/mixture.hpp"
#include "bipose/core/model_file.hpp"
#include "bipose/core/quaternion.hpp"

namespace bipose_test {

template <class S>
struct DenseModel {
  using Mat = Eigen::Matrix<S, Eigen::Dynamic, Eigen::Dynamic>;
  using Vec = Eigen::Matrix<S, Eigen::Dynamic, 1>;
  int D = 0, K = 0, P = 0;
  bipose::ModelInfo info;
  std::vector<S> priors;
  std::vector<std::vector<Vec>> mu;     // [P][K]
  std::vector<std::vector<Mat>> sigma;  // [P][K]
  bipose::Quat<S> ref[3];
};

template <class S>
inline DenseModel<S> dense_model(const bipose::ModelView& v) {
  DenseModel<S> m;
  m.info = v.info;
  m.D = v.info.D;
  m.K = v.info.K;
  m.P = v.info.P;
  m.priors.resize(static_cast<std::size_t>(m.K));
  for (int k = 0; k < m.K; ++k) m.priors[std::size_t(k)] = static_cast<S>(v.prior(k));
  m.mu.assign(static_cast<std::size_t>(m.P), std::vector<typename DenseModel<S>::Vec>(static_cast<std::size_t>(m.K)));
  m.sigma.assign(static_cast<std::size_t>(m.P), std::vector<typename DenseModel<S>::Mat>(static_cast<std::size_t>(m.K)));
  for (int p = 0; p < m.P; ++p)
    for (int k = 0; k < m.K; ++k) {
      auto& mu = m.mu[std::size_t(p)][std::size_t(k)];
      auto& sg = m.sigma[std::size_t(p)][std::size_t(k)];
      mu.resize(m.D);
      sg.resize(m.D, m.D);
      for (int r = 0; r < m.D; ++r) {
        mu[r] = static_cast<S>(v.mu(p, k, r));
        for (int c = 0; c < m.D; ++c) sg(r, c) = static_cast<S>(v.sigma(p, k, r, c));
      }
    }
  for (int q = 0; q < 3; ++q)
    for (int c = 0; c < 4; ++c) m.ref[q][c] = static_cast<S>(v.info.quat_ref[q][c]);
  return m;
}

/// GMR of a (mu, sigma) mixture on variable 0 at t: mean (D-1) and covariance.
template <class S>
inline void dense_gmr(const std::vector<S>& priors, const std::vector<Eigen::Matrix<S, Eigen::Dynamic, 1>>& mus,
                      const std::vector<Eigen::Matrix<S, Eigen::Dynamic, Eigen::Dynamic>>& sigmas, S t, S reg,
                      Eigen::Matrix<S, Eigen::Dynamic, 1>& mean, Eigen::Matrix<S, Eigen::Dynamic, Eigen::Dynamic>* cov) {
  const int K = int(mus.size()), D = int(mus[0].size()), O = D - 1;
  std::vector<S> lw(static_cast<std::size_t>(K));
  S mx = -std::numeric_limits<S>::infinity();
  for (int k = 0; k < K; ++k) {
    const S stt = sigmas[std::size_t(k)](0, 0), dt = t - mus[std::size_t(k)][0];
    lw[std::size_t(k)] = std::log(priors[std::size_t(k)]) - S(0.5) * (std::log(S(2) * S(M_PI) * stt) + dt * dt / stt);
    mx = std::max(mx, lw[std::size_t(k)]);
  }
  S sum = 0;
  for (auto& w : lw) sum += (w = std::exp(w - mx));
  for (auto& w : lw) w /= sum;
  mean = Eigen::Matrix<S, Eigen::Dynamic, 1>::Zero(O);
  std::vector<Eigen::Matrix<S, Eigen::Dynamic, 1>> mk(static_cast<std::size_t>(K));
  for (int k = 0; k < K; ++k) {
    const auto& m = mus[std::size_t(k)];
    const auto& s = sigmas[std::size_t(k)];
    mk[std::size_t(k)] = m.tail(O) + s.col(0).tail(O) * ((t - m[0]) / s(0, 0));
    mean += lw[std::size_t(k)] * mk[std::size_t(k)];
  }
  if (cov) {
    *cov = Eigen::Matrix<S, Eigen::Dynamic, Eigen::Dynamic>::Zero(O, O);
    for (int k = 0; k < K; ++k) {
      const auto& s = sigmas[std::size_t(k)];
      const Eigen::Matrix<S, Eigen::Dynamic, Eigen::Dynamic> c =
          s.bottomRightCorner(O, O) - s.col(0).tail(O) * s.row(0).tail(O) / s(0, 0);
      *cov += lw[std::size_t(k)] * (c + mk[std::size_t(k)] * mk[std::size_t(k)].transpose());
    }
    *cov -= mean * mean.transpose();
    *cov += reg * Eigen::Matrix<S, Eigen::Dynamic, Eigen::Dynamic>::Identity(O, O);
  }
}

/// The hemisphere rule written out densely: the flip F = diag(+-1) that puts
/// each quaternion block of mj (starting at quat_start - shift) in the
/// hemisphere of m0's (identity if none is opposite).
template <class S>
inline Eigen::Matrix<S, Eigen::Dynamic, Eigen::Dynamic> hemisphere_flip(const bipose::ModelInfo& info, int shift,
                                                                         const Eigen::Matrix<S, Eigen::Dynamic, 1>& m0,
                                                                         const Eigen::Matrix<S, Eigen::Dynamic, 1>& mj) {
  Eigen::Matrix<S, Eigen::Dynamic, Eigen::Dynamic> F =
      Eigen::Matrix<S, Eigen::Dynamic, Eigen::Dynamic>::Identity(mj.size(), mj.size());
  for (int q = 0; q < info.Q; ++q) {
    if (info.quat_start[q] == 0) continue;
    const int o = info.quat_start[q] - shift;
    if (mj.segment(o, 4).dot(m0.segment(o, 4)) < S(0)) F.diagonal().segment(o, 4).setConstant(S(-1));
  }
  return F;
}

/// Straightforward evaluation for dense frames A[j], b[j] (D x D, D).
template <class S>
inline Eigen::Matrix<S, Eigen::Dynamic, 1> straightforward_eval(
    const DenseModel<S>& m, bool gmr_first, const std::vector<Eigen::Matrix<S, Eigen::Dynamic, Eigen::Dynamic>>& A,
    const std::vector<Eigen::Matrix<S, Eigen::Dynamic, 1>>& b, S t) {
  using Mat = Eigen::Matrix<S, Eigen::Dynamic, Eigen::Dynamic>;
  using Vec = Eigen::Matrix<S, Eigen::Dynamic, 1>;
  const int D = m.D, K = m.K, P = m.P, O = D - 1;
  // Outside the trained range the input is clamped into it (frame 0's range,
  // mapped by its input row), as every reproduction path does, when every
  // frame leaves the input apart.
  bool decoupled = true;
  for (int j = 0; j < P; ++j) {
    decoupled = decoupled && A[std::size_t(j)](0, 0) != S(0);
    for (int c = 1; c < D; ++c)
      decoupled = decoupled && A[std::size_t(j)](0, c) == S(0) && A[std::size_t(j)](c, 0) == S(0);
  }
  bool clamped = false;
  const bipose::InputRange<S> range = bipose::trained_input_range<S>(
      K, [&m](int k) { return m.priors[std::size_t(k)]; }, [&m](int k) { return m.mu[0][std::size_t(k)][0]; },
      [&m](int k) { return m.sigma[0][std::size_t(k)](0, 0); });
  if (decoupled) t = bipose::clamp_input(t, bipose::map_input_range(range, A[0](0, 0), b[0][0]), clamped);
  Vec out;
  if (!gmr_first) {
    std::vector<Vec> mus(static_cast<std::size_t>(K));
    std::vector<Mat> sigmas(static_cast<std::size_t>(K));
    for (int k = 0; k < K; ++k) {
      Mat lam = Mat::Zero(D, D);
      Vec eta = Vec::Zero(D), m0;
      for (int j = 0; j < P; ++j) {
        const Mat& Aj = A[std::size_t(j)];
        Mat sj = Aj * m.sigma[std::size_t(j)][std::size_t(k)] * Aj.transpose();
        Vec mj = Aj * m.mu[std::size_t(j)][std::size_t(k)] + b[std::size_t(j)];
        if (j == 0) m0 = mj;
        const Mat F = hemisphere_flip<S>(m.info, 0, m0, mj);
        mj = F * mj;
        sj = F * sj * F;
        const Mat lj = sj.inverse();
        lam += lj;
        eta += lj * mj;
      }
      sigmas[std::size_t(k)] = lam.inverse();
      mus[std::size_t(k)] = sigmas[std::size_t(k)] * eta;
    }
    if (!decoupled) {
      dense_gmr<S>(m.priors, mus, sigmas, t, S(0), out, nullptr);
    } else {
      // Time weights from frame 0's marginal of the input; each component's
      // product conditioned on t.
      std::vector<S> w(static_cast<std::size_t>(K));
      S wsum = 0;
      for (int k = 0; k < K; ++k) {
        const S a = A[0](0, 0), mt = a * m.mu[0][std::size_t(k)][0] + b[0][0];
        const S vt = a * a * m.sigma[0][std::size_t(k)](0, 0);
        w[std::size_t(k)] = m.priors[std::size_t(k)] * std::exp(-S(0.5) * (t - mt) * (t - mt) / vt) / std::sqrt(vt);
        wsum += w[std::size_t(k)];
      }
      out = Vec::Zero(O);
      for (int k = 0; k < K; ++k) {
        const Vec& mk = mus[std::size_t(k)];
        const Mat& sk = sigmas[std::size_t(k)];
        out += (w[std::size_t(k)] / wsum) * (mk.tail(O) + sk.col(0).tail(O) * ((t - mk[0]) / sk(0, 0)));
      }
    }
  } else {
    Mat lam = Mat::Zero(O, O);
    Vec eta = Vec::Zero(O), m0;
    for (int j = 0; j < P; ++j) {
      Vec mj;
      Mat sj;
      const S tj = (t - b[std::size_t(j)][0]) / A[std::size_t(j)](0, 0);
      dense_gmr<S>(m.priors, m.mu[std::size_t(j)], m.sigma[std::size_t(j)], tj, static_cast<S>(m.info.reg), mj, &sj);
      const Mat Ao = A[std::size_t(j)].bottomRightCorner(O, O);
      Mat sw = Ao * sj * Ao.transpose();
      Vec mw = Ao * mj + b[std::size_t(j)].tail(O);
      if (j == 0) m0 = mw;
      const Mat F = hemisphere_flip<S>(m.info, 1, m0, mw);
      mw = F * mw;
      sw = F * sw * F;
      const Mat lj = sw.inverse();
      lam += lj;
      eta += lj * mw;
    }
    out = lam.inverse() * eta;
  }
  for (int q = 0; q < m.info.Q; ++q) {
    const int s = m.info.quat_start[q];
    if (s == 0) continue;
    out.segment(s - 1, 4).normalize();
  }
  return out;
}

/// Straightforward bimanual regression at t for measured poses (with the
/// same hemisphere alignment as the runtime: left -> ref 0, right -> ref 1, object -> ref 2).
template <class S>
inline Eigen::Matrix<S, Eigen::Dynamic, 1> straightforward_bimanual(const DenseModel<S>& m, bool gmr_first, S t,
                                                                     bipose::Pose<S> left, bipose::Pose<S> right,
                                                                     bipose::Pose<S> object) {
  using namespace bipose;
  left.q = align_hemisphere(left.q, m.ref[0]);
  right.q = align_hemisphere(right.q, m.ref[1]);
  object.q = align_hemisphere(object.q, m.ref[2]);
  std::vector<Eigen::Matrix<S, Eigen::Dynamic, Eigen::Dynamic>> A(static_cast<std::size_t>(m.P));
  std::vector<Eigen::Matrix<S, Eigen::Dynamic, 1>> b(static_cast<std::size_t>(m.P));
  for (int j = 0; j < m.P; ++j) {
    const Frame<S, 15> f = m.info.frame_kind[j] == FrameKind::partner ? partner_frame(left, right) : object_frame(object);
    A[std::size_t(j)] = f.A;
    b[std::size_t(j)] = f.b;
  }
  return straightforward_eval<S>(m, gmr_first, A, b, t);
}

}  // namespace bipose_test
