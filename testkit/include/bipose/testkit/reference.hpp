// The dense reference (straightforward.hpp) in double, compiled once in
// bipose_testkit_reference: what the runtime's conformance tests compare it
// with, without instantiating dynamic Eigen in every test unit. Works on the
// model file, as the runtime does.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <vector>

#include "bipose/core/model_file.hpp"
#include "bipose/core/order.hpp"
#include "bipose/core/quaternion.hpp"

namespace bipose_test {

/// One reproduction step of the reference: x, the outputs (D - 1) with each
/// quaternion block normalised; raw, the same before normalisation; cov, the
/// covariance of raw (empty unless asked for); clamped, the input was outside
/// the trained range and was evaluated at its nearest end.
struct Reference {
  Eigen::VectorXd x, raw;
  Eigen::MatrixXd cov;
  bool clamped = false;
};

class DenseReference {
 public:
  /// Throws std::runtime_error when the file does not read.
  explicit DenseReference(const std::vector<std::uint8_t>& bytes);
  ~DenseReference();
  DenseReference(const DenseReference&) = delete;
  DenseReference& operator=(const DenseReference&) = delete;

  /// Bimanual model: the frames from the measured poses.
  Reference bimanual(bipose::ReproductionOrder order, double t, const bipose::Pose<double>& left,
                     const bipose::Pose<double>& right, const bipose::Pose<double>& object, bool cov = false) const;
  /// Any model: dense frames A[j] (D x D), b[j] (D). product_marginal:
  /// product-then-gmr's weights from the product's marginal of the input
  /// (pbdlib-matlab's), not frame 0's (straightforward_full).
  Reference eval(bipose::ReproductionOrder order, const std::vector<Eigen::MatrixXd>& A,
                 const std::vector<Eigen::VectorXd>& b, double t, bool cov = false,
                 bool product_marginal = false) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace bipose_test
