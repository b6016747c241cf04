// Multivariate Gaussians with fixed-capacity storage (no heap).
//
// Vectors and matrices are Eigen types with a compile-time maximum size
// (VecN<S, DMAX> / MatN<S, DMAX>) so one instantiation serves any D <= DMAX
// and never allocates. Densities are evaluated in the log domain from a
// Cholesky factor or from a precision matrix Lambda = Sigma^-1.
#pragma once

#include "bipose/core/eigen.hpp"  // first: configures Eigen

#include <Eigen/Cholesky>
#include <cmath>

namespace bipose {

template <typename S, int DMAX>
using VecN = Eigen::Matrix<S, Eigen::Dynamic, 1, 0, DMAX, 1>;
template <typename S, int DMAX>
using MatN = Eigen::Matrix<S, Eigen::Dynamic, Eigen::Dynamic, 0, DMAX, DMAX>;

template <typename S>
constexpr S kLog2Pi = S(1.8378770664093454835606594728112);

/// log det of an SPD matrix from its Cholesky factor: 2 sum log L_ii.
template <typename LLT>
inline typename LLT::Scalar llt_logdet(const LLT& llt) noexcept {
  using S = typename LLT::Scalar;
  S acc = S(0);
  const auto& L = llt.matrixLLT();
  for (Eigen::Index i = 0; i < L.rows(); ++i) acc += std::log(L(i, i));
  return S(2) * acc;
}

/// log N(x | mu, Sigma) given the Cholesky factorisation of Sigma.
template <typename LLT, typename DX, typename DM>
inline typename LLT::Scalar log_gauss_llt(const Eigen::MatrixBase<DX>& x, const Eigen::MatrixBase<DM>& mu,
                                          const LLT& llt_sigma) noexcept {
  using S = typename LLT::Scalar;
  auto d = (x - mu).eval();
  llt_sigma.matrixL().solveInPlace(d);
  const S n = static_cast<S>(x.size());
  return S(-0.5) * (n * kLog2Pi<S> + llt_logdet(llt_sigma) + d.squaredNorm());
}

/// log N(x | mu, Lambda^-1) from the precision and its log-determinant.
template <typename DX, typename DM, typename DL>
inline typename DX::Scalar log_gauss_precision(const Eigen::MatrixBase<DX>& x, const Eigen::MatrixBase<DM>& mu,
                                               const Eigen::MatrixBase<DL>& Lambda,
                                               typename DX::Scalar logdet_Lambda) noexcept {
  using S = typename DX::Scalar;
  const auto d = (x - mu).eval();
  const S q = d.dot(Lambda * d);
  const S n = static_cast<S>(x.size());
  return S(-0.5) * (n * kLog2Pi<S> - logdet_Lambda + q);
}

/// Precision of the linearly transformed Gaussian N(A mu + b, A Sigma A^T) when
/// A is orthogonal: (A Sigma A^T)^-1 = A Lambda A^T. No inverse needed.
template <typename DA, typename DL>
inline auto transformed_precision_orthogonal(const Eigen::MatrixBase<DA>& A, const Eigen::MatrixBase<DL>& Lambda) noexcept {
  return (A * Lambda * A.transpose()).eval();
}

/// Product of P Gaussians given by means and precisions (eq. 4):
///   Lambda = sum_j Lambda_j,  mu = Lambda^-1 sum_j Lambda_j mu_j.
/// Writes mean, covariance and precision; returns false if the summed
/// precision is not SPD (outputs then untouched).
template <typename S, int DMAX>
inline bool gaussian_product(int P, const VecN<S, DMAX>* mus, const MatN<S, DMAX>* precisions,
                             VecN<S, DMAX>& mu_out, MatN<S, DMAX>& sigma_out, MatN<S, DMAX>& prec_out) noexcept {
  if (P <= 0) return false;
  const Eigen::Index D = mus[0].size();
  MatN<S, DMAX> lam = MatN<S, DMAX>::Zero(D, D);
  VecN<S, DMAX> eta = VecN<S, DMAX>::Zero(D);
  for (int j = 0; j < P; ++j) {
    lam.noalias() += precisions[j];
    eta.noalias() += precisions[j] * mus[j];
  }
  Eigen::LLT<MatN<S, DMAX>> llt(lam);
  if (llt.info() != Eigen::Success) return false;
  sigma_out = llt.solve(MatN<S, DMAX>::Identity(D, D));
  mu_out = llt.solve(eta);
  prec_out = lam;
  return true;
}

}  // namespace bipose
