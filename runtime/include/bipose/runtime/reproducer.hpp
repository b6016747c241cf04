// The per-tick reproducer (API first; implementation lands in the next commits).
// See docs/runtime.md. Conventions: DESIGN.md (quaternions [w,x,y,z], world
// frame W, angular velocity in W, time in seconds since the reproduction start).
#pragma once

#include <cstddef>
#include <cstdint>

#include "bipose/core/frames.hpp"
#include "bipose/core/gaussian.hpp"
#include "bipose/core/model_file.hpp"
#include "bipose/core/quaternion.hpp"
#include "bipose/core/status.hpp"

namespace bipose {

enum class ReproductionOrder : std::uint8_t { product_then_gmr, gmr_then_product };

/// Measured state of one end-effector, world frame; w = angular velocity (W).
template <class S>
struct ArmMeasurement {
  Vec3<S> p = Vec3<S>::Zero();
  Quat<S> q = quat_identity<S>();
  Vec3<S> v = Vec3<S>::Zero();
  Vec3<S> w = Vec3<S>::Zero();
};

/// One control tick's input; t = time since start [s], object = task frame 2 in W.
template <class S>
struct TickInput {
  S t = S(0);
  ArmMeasurement<S> left, right;
  Pose<S> object;
};

/// Attractor pose (eqs. 6, 8 as regressed) and commanded accelerations (eqs. 5, 7).
template <class S>
struct ArmOutput {
  Vec3<S> attractor_p = Vec3<S>::Zero();
  Quat<S> attractor_q = quat_identity<S>();
  Vec3<S> acc_lin = Vec3<S>::Zero();
  Vec3<S> acc_ang = Vec3<S>::Zero();
};

template <class S>
struct TickOutput {
  ArmOutput<S> left, right;
  Status status = Status::no_model;
};

/// Fault thresholds of the tick (docs/runtime.md, "Faults").
template <class S>
struct FaultLimits {
  S unit_tolerance = S(1e-3);     // | |q| - 1 | accepted (then renormalised)
  S object_jump_pos = S(0.05);    // m between consecutive ticks
  S object_jump_angle = S(0.1);   // rad between consecutive ticks
  int object_settle_ticks = 10;   // consecutive steady ticks before a moved object is accepted
};

/// A generic task frame: xi_W = A xi_local + b (A any invertible D x D).
template <class S, int D_MAX>
struct TaskFrame {
  MatN<S, D_MAX> A;
  VecN<S, D_MAX> b;
};

template <class S, int D_MAX, int K_MAX, int P_MAX>
class Model;
template <class S, int D_MAX, int K_MAX, int P_MAX>
struct Workspace;

template <class S, int K_MAX, int P_MAX>
class Reproducer {
 public:
  Status load(const std::uint8_t* bytes, std::size_t size,
              ReproductionOrder order = ReproductionOrder::product_then_gmr) noexcept;
  Status tick(const TickInput<S>& in, TickOutput<S>& out) noexcept;
  void reset() noexcept;
  bool loaded() const noexcept;
};

}  // namespace bipose
