// Numerical bounds shared by the model reader (core/model_file.hpp) and the
// runtime's factorisations (the kernel layer, core/linalg.hpp),
// so no file passes the reader and is then refused by the runtime's load.
#pragma once

namespace bipose {

/// Largest Cholesky pivot of a covariance, in double and float alike (float's
/// largest finite value is 3.4e38): pivots from here on are refused.
constexpr double kMaxCovariancePivot = 3.0e38;

}  // namespace bipose
