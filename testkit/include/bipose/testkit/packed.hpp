// Dense <-> packed lower-triangle conversions for the tests of la::
// (core/include/bipose/core/linalg.hpp owns the packing: la::pidx).
#pragma once

#include <Eigen/Core>
#include <vector>

#include "bipose/core/linalg.hpp"

namespace bipose_test {

/// A's lower triangle, packed by rows as la:: stores it.
inline std::vector<double> pack_lower(const Eigen::MatrixXd& A) {
  const int n = int(A.rows());
  std::vector<double> p(std::size_t(bipose::la::packed_size(n)));
  for (int r = 0; r < n; ++r)
    for (int c = 0; c <= r; ++c) p[std::size_t(bipose::la::pidx(r, c))] = A(r, c);
  return p;
}

/// The symmetric n x n matrix whose packed lower triangle is p.
inline Eigen::MatrixXd unpack_symmetric(const double* p, int n) {
  Eigen::MatrixXd A(n, n);
  for (int r = 0; r < n; ++r)
    for (int c = 0; c < n; ++c) A(r, c) = p[bipose::la::pidx(r, c)];
  return A;
}

}  // namespace bipose_test
