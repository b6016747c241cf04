// The sweeping task; see sweep_task.hpp.
#include "bipose/sim/sweep_task.hpp"

#include <cmath>

namespace bipose::sim {

namespace {
constexpr double kPi = 3.14159265358979323846;
}  // namespace

double smoothstep5(double x) noexcept {
  if (x <= 0) return 0;
  if (x >= 1) return 1;
  return x * x * x * (10 + x * (-15 + 6 * x));
}

SweepTask::SweepTask(const SweepGeometry& g, const SweepVariation& v) : g_(g), var_(v) {
  const Pose<double> O = g_.nominal_object;
  const Pose<double> Oinv = inverse(O);
  const Vec3<double> C0 = g_.cardan_in_object;
  // The handle points from the Cardan to the area's origin (the head on the floor).
  d0_ = (-C0).normalized();
  // Swing axis: normal to the handle and to the object's x2, so the head moves along x2.
  axis_ = cross3<double>(d0_, Vec3<double>(0, 1, 0)).normalized();
  // Turning about d0 x axis moves the head forward/back: the stroke's bow.
  bow_axis_ = cross3<double>(d0_, axis_).normalized();
  const Vec3<double> L0 = C0 + g_.grip * d0_;
  // Start orientations: what the arms take reaching the start positions from
  // their rest postures (expressed in the nominal object frame).
  const IkResult ikL = wam_ik(g_.left_arm(), Pose<double>{compose(O, Pose<double>{L0, quat_identity<double>()}).p, quat_identity<double>()},
                              g_.left_rest, g_.left_rest, 2000, true);
  const IkResult ikR = wam_ik(g_.right_arm(), Pose<double>{compose(O, Pose<double>{C0, quat_identity<double>()}).p, quat_identity<double>()},
                              g_.right_rest, g_.right_rest, 2000, true);
  qL0_ = qmul(Oinv.q, g_.left_arm().fk(ikL.q).q);
  qR0_ = qmul(Oinv.q, g_.right_arm().fk(ikR.q).q);
  restL_ = ikL.q;
  restR_ = ikR.q;
}

double SweepTask::swing(double t) const noexcept {
  const double T = g_.duration;
  const double s = t / var_.time_scale;  // nominal time
  if (s <= 0 || s >= T) return 0;
  const double env = smoothstep5(s / g_.ramp) * smoothstep5((T - s) / g_.ramp);
  return var_.amplitude_scale * g_.swing_amplitude * env * std::sin(2 * kPi * s / g_.swing_period);
}

double SweepTask::placement_blend(double t) const noexcept {
  const double s = t / var_.time_scale;  // nominal time
  return smoothstep5(s / g_.mark_ramp) * smoothstep5((g_.duration - s) / g_.mark_ramp);
}

namespace {
// Rotation of the broom (and both hands) about the Cardan centre at t: the
// stroke's direction (a turn about the vertical), its bow, the swing.
Quat<double> broom_turn(const Vec3<double>& axis, const Vec3<double>& bow_axis, double phi, double u, double bow,
                        double yaw) {
  return qmul(qexp<double>(Vec3<double>(0, 0, 0.5 * yaw)),
              qmul(qexp<double>(0.5 * bow * u * u * bow_axis), qexp<double>(0.5 * phi * axis)));
}
}  // namespace

Vec3<double> SweepTask::handle_in_object(double t) const noexcept {
  const double phi = swing(t);
  const double u = phi / g_.swing_amplitude;
  const double b = placement_blend(t);
  return qrotate(broom_turn(axis_, bow_axis_, phi + b * var_.centre, u, var_.curvature, b * var_.direction), d0_);
}

Pose<double> SweepTask::pose_in_object(int arm, double t) const noexcept {
  const double phi = swing(t);
  const double u = phi / g_.swing_amplitude;  // normalised swing
  const double b = placement_blend(t);
  Vec3<double> C = g_.cardan_in_object + b * var_.offset;
  C += Vec3<double>(g_.advance * smoothstep5(t / duration()), g_.right_follow * u, 0.01 * u * u);
  const Quat<double> sw = broom_turn(axis_, bow_axis_, phi + b * var_.centre, u, var_.curvature, b * var_.direction);
  Pose<double> out;
  if (arm == 1) {
    out.p = C;
    out.q = qmul(sw, qR0_);
  } else {
    out.p = C + g_.grip * qrotate(sw, d0_);
    out.q = qmul(sw, qL0_);
  }
  return out;
}

PoseRef SweepTask::reference(int arm, const Pose<double>& object, double t) const noexcept {
  const double h = 1e-3;
  const Pose<double> x0 = compose(object, pose_in_object(arm, t));
  const Pose<double> xm = compose(object, pose_in_object(arm, t - h));
  const Pose<double> xp = compose(object, pose_in_object(arm, t + h));
  PoseRef r;
  r.p = x0.p;
  r.q = x0.q;
  r.v = (xp.p - xm.p) / (2 * h);
  r.a = (xp.p - 2 * x0.p + xm.p) / (h * h);
  // omega from the world-frame rotation increments.
  const Vec3<double> wp = quat_error<double>(xp.q, x0.q) / h;  // forward
  const Vec3<double> wm = quat_error<double>(x0.q, xm.q) / h;  // backward
  r.w = 0.5 * (wp + wm);
  r.dw = (wp - wm) / h;
  return r;
}

}  // namespace bipose::sim

namespace bipose::sim {
bool SweepTask::start_configuration(const Pose<double>& object, Vec7& q_left, Vec7& q_right) const noexcept {
  const IkResult a = wam_ik(g_.left_arm(), compose(object, pose_in_object(0, 0.0)), restL_, restL_, 2000);
  const IkResult b = wam_ik(g_.right_arm(), compose(object, pose_in_object(1, 0.0)), restR_, restR_, 2000);
  q_left = a.q;
  q_right = b.q;
  return a.ok && b.ok;
}
}  // namespace bipose::sim
