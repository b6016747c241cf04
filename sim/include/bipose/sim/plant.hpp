// The Simbody plant of the two-arm sweeping robot, behind a Simbody-free
// facade (pimpl): include this from anywhere; only sim/src/plant.cpp sees
// Simbody.
//
// Model: two 7-DoF WAMs (wam.hpp) with joint stops at the manual's ranges,
// shoulders at SweepGeometry::left_base/right_base with W's orientation; the
// broom hangs on the right end-effector point by a Cardan joint
// (MobilizedBody::Universal, passive) and the left hand's grip point slides
// along the handle line (Constraint::PointOnLine: a sliding, turning grip).
// Set PlantConfig::broom = false for two free arms.
//
// Control (computed once per tick, held constant over the tick: zero-order
// hold at 1/tick Hz):
//   - per arm, the commanded task-space accelerations [acc_lin; acc_ang] of the
//     end-effector (W, angular acceleration in W) are turned into joint
//     accelerations with a singularity-robust (damped near singularities)
//     pseudo-inverse, plus a null-space posture
//     PD (posture_kp, posture_kd) towards the posture targets;
//   - the broom's Cardan accelerations follow from the grip constraint;
//   - torques = loop-consistent inverse dynamics of the closed chain:
//     tau = T^T (M udot + c - f_gravity), T the map from arm speeds to all
//     speeds that respects the constraint. With zero commands and zero posture
//     gains this is pure (loop-consistent) gravity compensation.
//   So, without external forces, each end-effector behaves like the paper's
//   unit-mass system driven by the commanded accelerations; a physical
//   external wrench acts on the arm's real operational-space inertia (the
//   wrist is light: Lambda_rot ~ 1e-3 kg m^2).
// Integration between ticks: error-controlled (RungeKuttaMerson by default,
// or SemiExplicitEuler2), stepped exactly to each tick, constraints projected.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <vector>

#include "bipose/core/attractor.hpp"
#include "bipose/core/frames.hpp"
#include "bipose/sim/sweep_task.hpp"
#include "bipose/sim/wam.hpp"

namespace bipose::sim {

enum class ArmId : int { left = 0, right = 1 };

/// Measured end-effector state, W (what the HAL reports).
struct ArmState {
  Vec3<double> p = Vec3<double>::Zero();
  Quat<double> q = quat_identity<double>();
  Vec3<double> v = Vec3<double>::Zero();
  Vec3<double> w = Vec3<double>::Zero();
};

/// Commanded task-space accelerations of one end-effector (W).
struct ArmCommand {
  Vec3<double> acc_lin = Vec3<double>::Zero();
  Vec3<double> acc_ang = Vec3<double>::Zero();
};

/// How a perturbation enters: `physical` = a real force/torque on the
/// end-effector body (Simbody body force at the end-effector point, unknown to
/// the controller); `controller` = added to the commanded task-space
/// acceleration of that arm, force [N] on the unit mass = [m/s^2], torque
/// [N m] on the unit inertia = [rad/s^2] (the paper's "adding, via the
/// controller, a force and a torque to its end-effector in task space").
enum class PerturbMode : int { physical = 0, controller = 1 };

/// A constant wrench on one end-effector during [t0, t1) (sampled per tick).
struct Perturbation {
  ArmId arm = ArmId::right;
  double t0 = 0.0, t1 = 0.0;
  Vec3<double> force = Vec3<double>::Zero();   // W [N]
  Vec3<double> torque = Vec3<double>::Zero();  // W [N m]
  PerturbMode mode = PerturbMode::controller;
};

/// The largest perturbation the plant runs with, per component: |force| <=
/// kMaxPerturbForce [N], |torque| <= kMaxPerturbTorque [N m] (in controller
/// mode, accelerations of the unit mass [m/s^2], [rad/s^2]). Far beyond, the
/// integrator cannot meet its accuracy within a tick and Simbody throws; the
/// paper's pushes are tens of newtons. Checked by port::sim_config_error.
constexpr double kMaxPerturbForce = 1e3;
constexpr double kMaxPerturbTorque = 1e2;

enum class IntegratorKind : int { runge_kutta_merson = 0, semi_explicit_euler2 = 1 };

struct PlantConfig {
  SweepGeometry geometry;
  bool broom = true;
  bool joint_stops = true;
  double tick = 1e-3;             // control period [s]
  double accuracy = 1e-6;         // integrator relative accuracy
  double constraint_tol = 1e-10;  // projection tolerance
  IntegratorKind integrator = IntegratorKind::runge_kutta_merson;
  double posture_kp = 25.0;  // null-space posture stiffness [1/s^2]
  double posture_kd = 10.0;  // and damping [1/s]
  // Singularity-robust task-space inverse: singular values of the 6x7
  // end-effector Jacobian below singular_eps are damped, up to
  // singular_damping at s = 0 (0 = the plain pseudo-inverse).
  double singular_eps = 0.04;
  double singular_damping = 0.04;
  double gravity = 9.81;
};

/// Sum of the perturbations acting at a tick (for logs).
struct AppliedWrench {
  Vec3<double> force[2] = {Vec3<double>::Zero(), Vec3<double>::Zero()};
  Vec3<double> torque[2] = {Vec3<double>::Zero(), Vec3<double>::Zero()};
};

/// Points of Plant::arm_points: base, seven link-frame origins, end-effector.
constexpr int kArmPoints = 9;

class Plant {
 public:
  explicit Plant(const PlantConfig& config = {});
  ~Plant();
  Plant(Plant&&) noexcept;
  Plant& operator=(Plant&&) noexcept;
  Plant(const Plant&) = delete;
  Plant& operator=(const Plant&) = delete;

  const PlantConfig& config() const noexcept;

  /// Puts the arms at joint angles (zero speeds, time 0), closes the chain
  /// (Cardan angles from the grip) and makes them the posture targets.
  /// False when the chain cannot be closed (grip at the Cardan centre).
  bool set_configuration(const Vec7& q_left, const Vec7& q_right);
  /// IK of both end-effector poses (W) from the nominal sweep's start postures,
  /// then set_configuration. False if a pose is out of reach.
  bool place(const Pose<double>& left, const Pose<double>& right);
  void set_posture_targets(const Vec7& q_left, const Vec7& q_right);

  /// The commands held over the coming ticks.
  void set_command(const ArmCommand& left, const ArmCommand& right);
  void set_perturbations(const std::vector<Perturbation>& p);

  /// One control tick: control law at the current state, then integrate
  /// `tick` seconds with the torques held.
  void step();

  double time() const noexcept;
  std::int64_t ticks() const noexcept;
  ArmState arm(ArmId a) const;
  Vec7 joints(ArmId a) const;
  Vec7 joint_speeds(ArmId a) const;
  /// Joint torques applied over the last tick.
  Vec7 torques(ArmId a) const;
  /// Perturbations applied over the last tick.
  const AppliedWrench& applied_wrench() const noexcept;
  /// Grip constraint position error: distance of the grip point from the
  /// handle line [m] (0 without a broom).
  double constraint_error() const;
  /// Broom head (far end of the handle) in W.
  Vec3<double> broom_head() const;
  /// The arm as a chain of points in W, for drawing: the base, the origins of
  /// the seven DH link frames, the end-effector point (kArmPoints in all).
  std::array<Vec3<double>, kArmPoints> arm_points(ArmId a) const;
  /// Cardan angles [rad] (about F's x, then the new y).
  Vec3<double> cardan_angles() const;
  /// Total integrator steps taken (all ticks).
  std::int64_t integrator_steps() const;
  /// Total mechanical energy (for diagnostics).
  double energy() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Commands each arm with eqs. (5) and (7) toward the pose (p, q) of
/// target[a], with the given gains, from the arm's state now (the plant's
/// own tests and benches hold or step the arms with it; a learned task runs
/// through the runtime instead).
inline void command_toward(Plant& plant, const ArmGains<double> (&gains)[2], const Pose<double> (&target)[2]) {
  ArmCommand c[2];
  for (int a = 0; a < 2; ++a) {
    const ArmState s = plant.arm(ArmId(a));
    c[a].acc_lin = position_command(gains[a], target[a].p, s.p, s.v);
    c[a].acc_ang = orientation_command(gains[a], target[a].q, s.q, s.w);
  }
  plant.set_command(c[0], c[1]);
}

}  // namespace bipose::sim
