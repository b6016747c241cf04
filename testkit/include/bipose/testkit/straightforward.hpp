// The dense reference: the straightforward reproduction (as the PbDlib C++
// port writes it), dynamic Eigen matrices, every frame's A Sigma A^T and an
// inverse per frame and component every tick, then the product and GMR, the
// attractors' covariance by the law of total covariance, and the input held
// inside the trained range. Heap-allocating on purpose. The one reference:
// every conformance test compares the runtime with it (through reference.hpp,
// compiled once in bipose_testkit_reference); and the baseline of
// bench/bench_runtime.cpp and bench/gate_tick.cpp. Written from the equations (paper eq. 4, GMR;
// docs/runtime.md for the hemisphere rule and the trained range), independent
// of runtime/, of la:: and of train/ (the host reproduction there is a product
// the tools use, not a reference); it shares only core's frames and quaternions.
#pragma once

#include <Eigen/Dense>
#include <cmath>
#include <limits>
#include <vector>

#include "bipose/core/frames.hpp"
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

/// The product of the frames' Gaussians (paper eq. 4), one frame at a time:
/// each frame's Gaussian in the world, flipped onto the hemisphere of the first
/// frame's mean (hemisphere_flip with shift), adds its inverse covariance to lam
/// and its precision-weighted mean to eta.
template <class S>
struct DenseProduct {
  using Mat = Eigen::Matrix<S, Eigen::Dynamic, Eigen::Dynamic>;
  using Vec = Eigen::Matrix<S, Eigen::Dynamic, 1>;
  DenseProduct(const bipose::ModelInfo& model_info, int quat_shift, int n)
      : info(model_info), shift(quat_shift), lam(Mat::Zero(n, n)), eta(Vec::Zero(n)) {}
  void add(Vec mj, Mat sj) {
    if (m0.size() == 0) m0 = mj;  // the first frame's mean sets the hemisphere
    const Mat F = hemisphere_flip<S>(info, shift, m0, mj);
    mj = F * mj;
    sj = F * sj * F;
    const Mat lj = sj.inverse();
    lam += lj;
    eta += lj * mj;
  }
  /// The product's mean and covariance.
  void result(Vec& mean, Mat& cov) const {
    cov = lam.inverse();
    mean = cov * eta;
  }
  const bipose::ModelInfo& info;
  int shift;
  Mat lam;
  Vec eta, m0;
};

/// The trained range of the input (docs/runtime.md "Past the trained time
/// range"): frame 0's marginal of the input, sum_k pi_k N(mu_t,k, Sigma_tt,k),
/// has mean mean and variance var; the range is mean -+ sqrt(3 var) (the
/// support of the uniform distribution with those moments), mapped to the world
/// by frame 0's input row a t' + b. The whole line when it overflows.
template <class S>
inline void dense_input_range(const DenseModel<S>& m, S a, S b, S& lo, S& hi) {
  using Vec = Eigen::Matrix<S, Eigen::Dynamic, 1>;
  Vec pi(m.K), mt(m.K), vt(m.K);
  for (int k = 0; k < m.K; ++k) {
    pi[k] = m.priors[std::size_t(k)];
    mt[k] = m.mu[0][std::size_t(k)][0];
    vt[k] = m.sigma[0][std::size_t(k)](0, 0);
  }
  const S mean = pi.dot(mt);
  const S var = pi.dot(vt + (mt.array() - mean).square().matrix());
  const S h = std::sqrt(S(3) * var);
  const S x0 = a * (mean - h) + b, x1 = a * (mean + h) + b;
  lo = -std::numeric_limits<S>::infinity();
  hi = std::numeric_limits<S>::infinity();
  if (std::isfinite(x0) && std::isfinite(x1)) {
    lo = std::min(x0, x1);
    hi = std::max(x0, x1);
  }
}

/// Everything the reference gives for one input: x, the outputs (D - 1) with
/// each quaternion block normalised; raw, the same before normalisation; cov,
/// the covariance of raw ((D - 1) x (D - 1), only when asked for); clamped, the
/// input was outside the trained range and was evaluated at its nearest end.
template <class S>
struct DenseResult {
  Eigen::Matrix<S, Eigen::Dynamic, 1> x, raw;
  Eigen::Matrix<S, Eigen::Dynamic, Eigen::Dynamic> cov;
  bool clamped = false;
};

/// Straightforward reproduction for dense frames A[j], b[j] (D x D, D).
/// product_then_gmr weighs each component by frame 0's marginal of the input
/// (the input is observed), or with product_marginal by the marginal of the
/// product of the frames (pbdlib-matlab's productTPGMM0 + GMR); frames that
/// couple the input to the outputs always use the product's.
template <class S>
inline DenseResult<S> straightforward_full(const DenseModel<S>& m, bool gmr_first,
                                           const std::vector<Eigen::Matrix<S, Eigen::Dynamic, Eigen::Dynamic>>& A,
                                           const std::vector<Eigen::Matrix<S, Eigen::Dynamic, 1>>& b, S t,
                                           bool with_cov, bool product_marginal = false) {
  using Mat = Eigen::Matrix<S, Eigen::Dynamic, Eigen::Dynamic>;
  using Vec = Eigen::Matrix<S, Eigen::Dynamic, 1>;
  const int D = m.D, K = m.K, P = m.P, O = D - 1;
  const S reg = static_cast<S>(m.info.reg);
  DenseResult<S> r;
  // Outside the trained range the input is held at its nearest end, when
  // every frame leaves the input apart (else it has no world range of its own).
  bool decoupled = true;
  for (int j = 0; j < P; ++j) {
    decoupled = decoupled && A[std::size_t(j)](0, 0) != S(0);
    for (int c = 1; c < D; ++c)
      decoupled = decoupled && A[std::size_t(j)](0, c) == S(0) && A[std::size_t(j)](c, 0) == S(0);
  }
  if (decoupled) {
    S lo, hi;
    dense_input_range<S>(m, A[0](0, 0), b[0][0], lo, hi);
    r.clamped = t < lo || t > hi;
    t = std::min(std::max(t, lo), hi);
  }
  Vec& out = r.raw;
  if (!gmr_first) {
    std::vector<Vec> mus(static_cast<std::size_t>(K));
    std::vector<Mat> sigmas(static_cast<std::size_t>(K));
    for (int k = 0; k < K; ++k) {
      DenseProduct<S> product(m.info, 0, D);
      for (int j = 0; j < P; ++j) {
        const Mat& Aj = A[std::size_t(j)];
        product.add(Aj * m.mu[std::size_t(j)][std::size_t(k)] + b[std::size_t(j)],
                    Aj * m.sigma[std::size_t(j)][std::size_t(k)] * Aj.transpose());
      }
      product.result(mus[std::size_t(k)], sigmas[std::size_t(k)]);
    }
    if (!decoupled || product_marginal) {
      dense_gmr<S>(m.priors, mus, sigmas, t, reg, out, with_cov ? &r.cov : nullptr);
    } else {
      // Time weights from frame 0's marginal of the input; each component's
      // product conditioned on t (mean y_k, covariance C_k), then the law of
      // total covariance + reg I.
      std::vector<S> w(static_cast<std::size_t>(K));
      S wsum = 0;
      for (int k = 0; k < K; ++k) {
        const S a = A[0](0, 0), mt = a * m.mu[0][std::size_t(k)][0] + b[0][0];
        const S vt = a * a * m.sigma[0][std::size_t(k)](0, 0);
        w[std::size_t(k)] = m.priors[std::size_t(k)] * std::exp(-S(0.5) * (t - mt) * (t - mt) / vt) / std::sqrt(vt);
        wsum += w[std::size_t(k)];
      }
      out = Vec::Zero(O);
      if (with_cov) r.cov = Mat::Zero(O, O);
      for (int k = 0; k < K; ++k) {
        const Vec& mk = mus[std::size_t(k)];
        const Mat& sk = sigmas[std::size_t(k)];
        const S h = w[std::size_t(k)] / wsum;
        const Vec y = mk.tail(O) + sk.col(0).tail(O) * ((t - mk[0]) / sk(0, 0));
        out += h * y;
        if (with_cov)
          r.cov += h * (sk.bottomRightCorner(O, O) - sk.col(0).tail(O) * sk.row(0).tail(O) / sk(0, 0) + y * y.transpose());
      }
      if (with_cov) r.cov += reg * Mat::Identity(O, O) - out * out.transpose();
    }
  } else {
    DenseProduct<S> product(m.info, 1, O);
    for (int j = 0; j < P; ++j) {
      Vec mj;
      Mat sj;
      const S tj = (t - b[std::size_t(j)][0]) / A[std::size_t(j)](0, 0);
      dense_gmr<S>(m.priors, m.mu[std::size_t(j)], m.sigma[std::size_t(j)], tj, reg, mj, &sj);
      const Mat Ao = A[std::size_t(j)].bottomRightCorner(O, O);
      product.add(Ao * mj + b[std::size_t(j)].tail(O), Ao * sj * Ao.transpose());
    }
    Mat s;
    product.result(out, s);
    if (with_cov) r.cov = s;
  }
  r.x = out;
  for (int q = 0; q < m.info.Q; ++q) {
    const int s = m.info.quat_start[q];
    if (s == 0) continue;
    r.x.segment(s - 1, 4).normalize();
  }
  return r;
}

/// The normalised outputs of straightforward_full.
template <class S>
inline Eigen::Matrix<S, Eigen::Dynamic, 1> straightforward_eval(
    const DenseModel<S>& m, bool gmr_first, const std::vector<Eigen::Matrix<S, Eigen::Dynamic, Eigen::Dynamic>>& A,
    const std::vector<Eigen::Matrix<S, Eigen::Dynamic, 1>>& b, S t) {
  return straightforward_full<S>(m, gmr_first, A, b, t, false).x;
}

/// The bimanual task frames for measured poses (with the same hemisphere
/// alignment as the runtime: left -> ref 0, right -> ref 1, object -> ref 2).
template <class S>
inline void straightforward_frames(const DenseModel<S>& m, bipose::Pose<S> left, bipose::Pose<S> right,
                                   bipose::Pose<S> object,
                                   std::vector<Eigen::Matrix<S, Eigen::Dynamic, Eigen::Dynamic>>& A,
                                   std::vector<Eigen::Matrix<S, Eigen::Dynamic, 1>>& b) {
  using namespace bipose;
  left.q = align_hemisphere(left.q, m.ref[0]);
  right.q = align_hemisphere(right.q, m.ref[1]);
  object.q = align_hemisphere(object.q, m.ref[2]);
  A.resize(static_cast<std::size_t>(m.P));
  b.resize(static_cast<std::size_t>(m.P));
  for (int j = 0; j < m.P; ++j) {
    const Frame<S, 15> f = m.info.frame_kind[j] == FrameKind::partner ? partner_frame(left, right) : object_frame(object);
    A[std::size_t(j)] = f.A;
    b[std::size_t(j)] = f.b;
  }
}

/// Straightforward bimanual regression at t for measured poses.
template <class S>
inline Eigen::Matrix<S, Eigen::Dynamic, 1> straightforward_bimanual(const DenseModel<S>& m, bool gmr_first, S t,
                                                                     const bipose::Pose<S>& left,
                                                                     const bipose::Pose<S>& right,
                                                                     const bipose::Pose<S>& object) {
  std::vector<Eigen::Matrix<S, Eigen::Dynamic, Eigen::Dynamic>> A;
  std::vector<Eigen::Matrix<S, Eigen::Dynamic, 1>> b;
  straightforward_frames<S>(m, left, right, object, A, b);
  return straightforward_eval<S>(m, gmr_first, A, b, t);
}

}  // namespace bipose_test
