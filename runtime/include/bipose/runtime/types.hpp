// Input/output types of the reproducer. Conventions (docs/conventions.md): SI units,
// quaternions [w, x, y, z] (scalar first, Hamilton), world frame W, angular
// velocity w in W, t = time since the reproduction started [s].
#pragma once

#include <cstdint>

#include "bipose/core/attractor.hpp"
#include "bipose/core/frames.hpp"
#include "bipose/core/order.hpp"
#include "bipose/core/quaternion.hpp"
#include "bipose/core/status.hpp"

namespace bipose {


/// Measured state of one end-effector, world frame; w = angular velocity (W).
template <class S>
struct ArmMeasurement {
  Vec3<S> p = Vec3<S>::Zero();
  Quat<S> q = quat_identity<S>();
  Vec3<S> v = Vec3<S>::Zero();
  Vec3<S> w = Vec3<S>::Zero();
};

/// One control tick's input; t = time since start [s]; object = frame 2 (sweep area) in W.
template <class S>
struct TickInput {
  S t = S(0);
  ArmMeasurement<S> left, right;
  Pose<S> object;
};

/// Attractor pose (the regressed xi-hat of eqs. 6, 8) and the commanded
/// accelerations of eqs. (5) and (7) with the model's gains.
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
  S unit_tolerance = S(1e-3);    ///< | |q| - 1 | accepted (the quaternion is then renormalised)
  S object_jump_pos = S(0.05);   ///< m between consecutive ticks
  S object_jump_angle = S(0.1);  ///< rad between consecutive ticks
  int object_settle_ticks = 10;  ///< steady ticks needed before a jumped object is accepted
  S max_time_step = S(0.5);      ///< s; a larger forward step of t is a time_jump (call reset() to restart)
  /// The attractor guard, per arm (0 left, 1 right): the attractor moves at
  /// most max_attractor_speed * dt [m] and max_attractor_rate * dt [rad] per
  /// tick, dt = t - the last accepted t; beyond, attractor_limited. 0 or
  /// infinity: no guard. Reproducer::load / swap set them from the model file
  /// (trained from the demonstrations); override them after.
  S max_attractor_speed[2] = {S(0), S(0)};
  S max_attractor_rate[2] = {S(0), S(0)};
};

}  // namespace bipose
