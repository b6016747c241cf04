// Random draws shared by the tests, the fuzz corpus generator and the
// benches' model factory: unit quaternions, vectors, SPD matrices.
#pragma once

#include <Eigen/Core>
#include <Eigen/QR>
#include <cmath>
#include <random>

#include "bipose/core/quaternion.hpp"

namespace bipose_test {

/// A uniformly random unit quaternion. The components are drawn last first,
/// in separate statements: the order GCC gave the constructor's arguments
/// when the seeded tests were written, now the same for every compiler.
inline bipose::Quat<double> random_quat(std::mt19937_64& g) {
  std::normal_distribution<double> n(0.0, 1.0);
  const double e3 = n(g), e2 = n(g), e1 = n(g), e0 = n(g);
  return bipose::Quat<double>(e0, e1, e2, e3).normalized();
}

inline bipose::Vec3<double> random_vec3(std::mt19937_64& g, double scale) {
  std::uniform_real_distribution<double> u(-scale, scale);
  return bipose::Vec3<double>(u(g), u(g), u(g));
}

/// A random orthogonal n x n matrix: the Q of a Gaussian matrix's QR (n^2 normal draws).
template <int N = Eigen::Dynamic>
inline Eigen::Matrix<double, N, N> random_orthogonal(std::mt19937_64& g, int n) {
  std::normal_distribution<double> nd(0.0, 1.0);
  Eigen::Matrix<double, N, N> M(n, n);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) M(i, j) = nd(g);
  Eigen::HouseholderQR<Eigen::Matrix<double, N, N>> qr(M);
  return qr.householderQ();
}

/// Random SPD matrix Q diag(ev) Q^T with eigenvalues uniform in [lo, hi].
template <int N>
inline Eigen::Matrix<double, N, N> random_spd(std::mt19937_64& g, int n, double lo, double hi) {
  const Eigen::Matrix<double, N, N> Q = random_orthogonal<N>(g, n);
  std::uniform_real_distribution<double> ud(lo, hi);
  Eigen::Matrix<double, N, 1> ev(n);
  for (int i = 0; i < n; ++i) ev[i] = ud(g);
  return Q * ev.asDiagonal() * Q.transpose();
}

/// S with row and column 0 (the time input of a model) scaled so that
/// S(0, 0) = var_t, symmetrised: still SPD.
inline Eigen::MatrixXd with_time_variance(Eigen::MatrixXd S, double var_t) {
  const double s = std::sqrt(var_t / S(0, 0));
  S.row(0) *= s;
  S.col(0) *= s;
  return 0.5 * (S + S.transpose());
}

}  // namespace bipose_test
