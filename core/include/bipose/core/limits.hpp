// Numerical bounds shared by the model reader (core/model_file.hpp), the
// runtime's factorisations (the kernel layer, core/linalg.hpp) and the host
// tools' readers (train/csv.hpp), so no value passes one reader and is then
// refused, or overflows, further on.
#pragma once

namespace bipose {

/// Largest Cholesky pivot of a covariance, in double and float alike (float's
/// largest finite value is 3.4e38): pivots from here on are refused.
constexpr double kMaxCovariancePivot = 3.0e38;

/// The range of every number the tools read (CSV inputs, docs/data-formats.md)
/// and of every mean a model file holds (docs/model-format.md): |x| <= 1e12.
/// Squares and products of such numbers stay far from overflow in training
/// and regression (a time of 1e300 made the GMR weights NaN; a mean of 7e38
/// put attractors at -2.5e36 m).
constexpr double kMaxInputMagnitude = 1e12;

}  // namespace bipose
