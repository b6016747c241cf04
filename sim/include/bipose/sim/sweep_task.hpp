// The sweeping task of the paper (section V), as a fixed function of time
// EXPRESSED IN THE OBJECT (sweep-area) FRAME, plus the scene geometry.
//
// Scene (W: x1 forward, x2 left, x3 up, floor at x3 = 0): two WAM shoulders
// side by side, the right tool plate carries the broom through a Cardan joint
// whose centre is the right end-effector point; the left hand grips the handle
// (sliding grip) `grip` metres down the handle. The sweep: the broom swings
// pendulum-like about the Cardan (angle phi(t) about an axis normal to the
// handle, so the head moves across the area, along the object's x2), both
// hands holding it rigidly: the left hand rides on the handle, the right
// end-effector turns with the broom about the Cardan centre, so the hands'
// relative pose is the same at every time of every demonstration (the grip).
// The Cardan point shifts a little with the swing (a few cm along x2) and
// both hands advance towards the area over the sweep (C2 profile). Two
// swing cycles in `duration` seconds with C2 ramps at both ends (demos start
// and end at rest). The nominal sweep is a fixed function of time in the
// object frame O, so the poses in W are compose(O, pose_in_object(t)): a
// rotated/shifted area gives a rotated/shifted sweep (what the extrapolation
// experiment checks). A SweepVariation changes the sweep itself in O, the way
// a person's strokes differ; the stroke starts and ends at marks in the area
// (the placement variations blend in after the start and out before the end
// over `mark_ramp`), so O is the relevant frame there and the grip in between.
#pragma once

#include "bipose/core/frames.hpp"
#include "bipose/sim/wam.hpp"

namespace bipose::sim {

struct SweepGeometry {
  // Robot side (W).
  Vec3<double> left_base{0.0, 0.25, 0.80};    // left shoulder (DH frame 0)
  Vec3<double> right_base{0.0, -0.25, 0.80};  // right shoulder
  double left_tool = 0.10;   // flange -> grip point of the left hand [m]
  double right_tool = 0.03;  // flange -> Cardan centre [m]
  // Broom.
  double broom_length = 0.80;  // Cardan -> head [m]
  double handle_mass = 0.30;   // uniform rod [kg]
  double head_mass = 0.40;     // at the far end [kg]
  double head_width = 0.30;    // [m], for the inertia only
  // Task, in the object frame of the nominal area.
  Pose<double> nominal_object{Vec3<double>(0.76, 0.0, 0.0), Quat<double>(1, 0, 0, 0)};
  Vec3<double> cardan_in_object{-0.35, -0.15, 0.65};  // right end-effector start
  double grip = 0.25;           // Cardan -> left hand along the handle [m]
  double duration = 8.0;        // [s]
  double swing_period = 4.0;    // [s]
  double swing_amplitude = 0.35;  // [rad]
  double ramp = 1.2;            // C2 ramp-in / ramp-out [s]
  double right_follow = 0.04;   // Cardan shift along x2 per unit swing [m]
  double mark_ramp = 1.5;       // [s] placement variations blend in/out (C2) at the marks
  double advance = 0.06;  // both hands move this far along the object's x1 over the sweep [m]
  // Preferred postures (IK seeds and null-space targets); the start
  // orientations of both hands are those the arms take when they reach the
  // start positions from these postures (position-only IK): natural wrists.
  Vec7 left_rest = (Vec7() << -0.3, 1.2, 0.3, 1.6, 0.0, 0.3, 0.0).finished();
  Vec7 right_rest = (Vec7() << 0.3, 1.2, -0.3, 1.6, 0.0, 0.3, 0.0).finished();

  WamArm left_arm() const { return WamArm{left_base, left_tool}; }
  WamArm right_arm() const { return WamArm{right_base, right_tool}; }
};

/// Per-demonstration human variability (all zero = the nominal sweep). The
/// broom is rigid in both hands, so every variation moves the formation as
/// one body: the relative pose of the hands never changes.
struct SweepVariation {
  double amplitude_scale = 1.0;  // stroke length: scale of the swing amplitude
  double time_scale = 1.0;       // duration scale, > 1: slower
  Vec3<double> offset = Vec3<double>::Zero();  // placement of the formation between the marks, object frame [m]
  double direction = 0.0;  // [rad] stroke direction between the marks: the formation turned about the vertical through the Cardan
  double centre = 0.0;     // [rad] swing angle the stroke is centred on between the marks (sweeping further left/right)
  double curvature = 0.0;  // [rad] bow of the stroke: turn about the second normal of the handle at full swing (x u^2)
};

/// Reference pose of one end-effector with its derivatives (W, angular in W).
struct PoseRef {
  Vec3<double> p, v, a;
  Quat<double> q;
  Vec3<double> w, dw;
};

class SweepTask {
 public:
  explicit SweepTask(const SweepGeometry& g = {}, const SweepVariation& v = {});

  const SweepGeometry& geometry() const noexcept { return g_; }
  /// Joint postures at the start of the nominal sweep (null-space targets).
  const Vec7& left_posture() const noexcept { return restL_; }
  const Vec7& right_posture() const noexcept { return restR_; }
  double duration() const noexcept { return g_.duration * var_.time_scale; }
  /// Swing angle phi(t) [rad], without the centre offset.
  double swing(double t) const noexcept;
  /// Weight of the placement variations at t: 0 at the marks (start, end), 1 between.
  double placement_blend(double t) const noexcept;
  /// arm 0 = left, 1 = right; pose in the object frame.
  Pose<double> pose_in_object(int arm, double t) const noexcept;
  /// Pose in W for object frame `object`, with derivatives (finite differences).
  PoseRef reference(int arm, const Pose<double>& object, double t) const noexcept;
  /// Handle direction (unit, Cardan -> head) at t, object frame.
  Vec3<double> handle_in_object(double t) const noexcept;
  /// Joint configurations reaching the start poses for object frame `object`
  /// (full-pose IK from the rest postures); false if not reached to 1e-6.
  bool start_configuration(const Pose<double>& object, Vec7& q_left, Vec7& q_right) const noexcept;

 private:
  SweepGeometry g_;
  SweepVariation var_;
  Vec3<double> d0_, axis_, bow_axis_;
  Quat<double> qL0_, qR0_;
  Vec7 restL_, restR_;  // start postures in the nominal area
};

/// Quintic smoothstep on [0, 1] (C2).
double smoothstep5(double x) noexcept;

}  // namespace bipose::sim
