// Test helper: valid random bimanual / generic model files without the trainer.
// Frame-local means and random SPD covariances (correlated with time, so GMR
// is non-trivial), written with core's write_model. ModelArrays holds the
// arrays in write_model's layout for every builder (this factory, the
// reliability tests' random models, the fuzz corpus generator).
#pragma once

#include <Eigen/Dense>
#include <cstdint>
#include <random>
#include <vector>

#include "bipose/core/attractor.hpp"
#include "bipose/core/frames.hpp"
#include "bipose/core/model_file.hpp"
#include "bipose/core/quaternion.hpp"
#include "bipose/testkit/random_draws.hpp"

namespace bipose_test {

/// A model file under construction: header, priors, and per frame p and
/// component k a mean (D) and a covariance (D x D), in write_model's layout.
struct ModelArrays {
  bipose::ModelInfo info;
  std::vector<double> priors, mu, sigma;
  explicit ModelArrays(const bipose::ModelInfo& i)
      : info(i),
        priors(std::size_t(i.K)),
        mu(std::size_t(i.P) * i.K * i.D),
        sigma(std::size_t(i.P) * i.K * i.D * i.D) {}
  double* mean(int p, int k) { return &mu[(std::size_t(p) * info.K + std::size_t(k)) * info.D]; }
  void set_covariance(int p, int k, const Eigen::MatrixXd& S) {
    const std::size_t D = info.D;
    double* s = &sigma[(std::size_t(p) * info.K + std::size_t(k)) * D * D];
    for (std::size_t r = 0; r < D; ++r)
      for (std::size_t c = 0; c < D; ++c) s[r * D + c] = S(Eigen::Index(r), Eigen::Index(c));
  }
  /// The file's bytes; empty when write_model refuses the arrays.
  std::vector<std::uint8_t> bytes() const {
    std::vector<std::uint8_t> b(bipose::model_file_size(info));
    std::size_t written = 0;
    if (bipose::write_model(info, nullptr, priors.data(), mu.data(), sigma.data(), b.data(), b.size(), &written) !=
        bipose::Status::ok)
      b.clear();
    return b;
  }
};

/// Random unit quaternions into a bimanual mean's two quaternion blocks.
inline void random_quaternion_blocks(std::mt19937_64& g, double* mean) {
  for (int b : {bipose::bimanual::kLeftQuat, bipose::bimanual::kRightQuat}) {
    const bipose::Quat<double> q = random_quat(g);
    for (int c = 0; c < 4; ++c) mean[b + c] = q[c];
  }
}

struct FactoryOptions {
  int K = 10;
  int P = 2;                                       // bimanual: 2 {partner, object} or 1 {object}
  bipose::PayloadScalar scalar = bipose::PayloadScalar::f64;
  double duration = 8.0;                           // component time means spread over [0, duration]
  double eig_lo = 2e-3, eig_hi = 5e-2;             // eigenvalues of the non-time block
  double reg = 1e-4;
};

/// A generic or bimanual model file in a byte vector. Bimanual: D = 15, frame
/// kinds {partner, object} (P = 2) or {object} (P = 1), paper gains, random
/// hemisphere references. Generic: any D, Q = 0.
inline std::vector<std::uint8_t> make_model_file(std::mt19937_64& g, const FactoryOptions& o, bool bimanual = true,
                                                 int D_generic = 5) {
  using namespace bipose;
  ModelInfo info;
  info.schema = Schema::generic;
  info.scalar = o.scalar;
  info.D = static_cast<std::uint16_t>(D_generic);
  info.K = static_cast<std::uint16_t>(o.K);
  info.P = static_cast<std::uint16_t>(o.P);
  if (bimanual) {
    Quat<double> refs[3];
    for (Quat<double>& r : refs) r = canonical_sign(random_quat(g));  // the reader requires the trainer's sign
    const ArmGains<double> gains[2] = {paper_gains_left<double>(), paper_gains_right<double>()};
    set_bimanual_header(info, o.P, refs, gains);
  }
  const int D = info.D, K = o.K, P = o.P;
  info.iterations = 42;
  info.loglik = 12.5;
  info.bic = -300.0;
  info.reg = o.reg;
  ModelArrays a(info);
  std::uniform_real_distribution<double> u(0.5, 1.5), pos(-0.4, 0.4);
  double psum = 0.0;
  for (double& p : a.priors) psum += p = u(g);
  for (double& p : a.priors) p /= psum;
  const double bin = o.duration / K;
  for (int p = 0; p < P; ++p)
    for (int k = 0; k < K; ++k) {
      double* m = a.mean(p, k);
      m[0] = (k + 0.5) * bin;
      for (int d = 1; d < D; ++d) m[d] = pos(g);
      if (bimanual) random_quaternion_blocks(g, m);
      a.set_covariance(p, k, with_time_variance(random_spd<Eigen::Dynamic>(g, D, o.eig_lo, o.eig_hi), 0.3 * bin * bin));
    }
  return a.bytes();
}

}  // namespace bipose_test
