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
/// Compiled once in bipose_testkit_reference (testkit/src/model_factory.cpp):
/// its dynamic QR and products cost each test unit ~7 s at -O3.
std::vector<std::uint8_t> make_model_file(std::mt19937_64& g, const FactoryOptions& o, bool bimanual = true,
                                          int D_generic = 5);

}  // namespace bipose_test
