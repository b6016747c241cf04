// A model file run tick by tick through the runtime in each precision.
// Compiled once (runtime_runs.cpp), so that the training tests that call it
// instantiate none of the runtime's templates.
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include "bipose/core/frames.hpp"
#include "bipose/core/order.hpp"
#include "bipose/core/status.hpp"

namespace train_test {

enum class Precision { f64, f32, fixed };
const char* precision_name(Precision p);

/// One tick's measured poses (velocities are not needed for the attractors).
struct PoseStep {
  double t = 0.0;
  bipose::Pose<double> left, right, object;
};

struct RuntimeRun {
  bipose::Status load = bipose::Status::no_model;
  /// Per tick: the attractor orientations (bimanual: left, right; generic: the
  /// quaternion block's output in q[0]) and the tick's status.
  std::vector<bipose::Quat<double>> q[2];
  std::vector<bipose::Vec3<double>> p[2];  // bimanual: the attractor positions
  std::vector<bipose::Status> status;
};

/// A bimanual model through bipose::Reproducer (f64, f32) or fx::ReproducerQ
/// (fixed; gmr_then_product only, other orders are the load's refusal).
RuntimeRun run_bimanual_runtime(const std::vector<std::uint8_t>& model, bipose::ReproductionOrder order,
                                Precision precision, const std::vector<PoseStep>& steps);

/// A generic model (D <= 8, P <= 2) through the runtime's evaluate (f64, f32)
/// with static frames; q[0] gets the outputs at quat_start - 1 .. + 2.
RuntimeRun run_generic_runtime(const std::vector<std::uint8_t>& model, bipose::ReproductionOrder order,
                               Precision precision, const std::vector<double>& input,
                               const std::vector<bipose::TaskFrame<double>>& frames, int quat_start);

}  // namespace train_test
