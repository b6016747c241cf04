// Barrett WAM 7-DoF: kinematic and inertial data and an Eigen-only forward /
// inverse kinematics (no Simbody here: included by tools and tests).
//
// Kinematics: standard DH (a, alpha, d, theta = q_i), link frame i is DH frame i:
//   T_i = Rz(q_i) Tz(d_i) Tx(a_i) Rx(alpha_i)
// (a, alpha, d) = (0,-pi/2,0) (0,pi/2,0) (0.045,-pi/2,0.55) (-0.045,pi/2,0)
//                 (0,-pi/2,0.3) (0,pi/2,0) (0,-pi/2,0.0609)       [docs/conventions.md]
// DH frame 0 is the shoulder, with the orientation of W (x1 forward, x3 up);
// at q = 0 the arm points straight up.
//
// Inertias: libbarrett `config/wam7w.conf` (Barrett's "WAM Inertial
// Specifications"): mass [kg], centre of mass in the DH link frame [m],
// inertia about the centre of mass in link-frame axes [kg m^2]. The numbers
// below are the published values as the author knows them (libbarrett could
// not be downloaded here); they are the ones the WAM community uses for
// gravity compensation, rounded to 1e-8.
#pragma once

#include <array>

#include "bipose/core/frames.hpp"

namespace bipose::sim {

constexpr int kWamDof = 7;
using Vec7 = Eigen::Matrix<double, 7, 1>;

struct DhRow {
  double a, alpha, d;
};
struct LinkInertia {
  double mass;
  std::array<double, 3> com;  // in the DH link frame
  std::array<double, 6> I;    // about the COM: Ixx, Iyy, Izz, Ixy, Ixz, Iyz
};
struct JointLimit {
  double lo, hi;
};

/// DH table of docs/conventions.md.
const std::array<DhRow, 7>& wam_dh() noexcept;
/// wam7w.conf masses and inertias.
const std::array<LinkInertia, 7>& wam_inertia() noexcept;
/// Joint ranges of the WAM user manual (7-DoF arm), radians.
const std::array<JointLimit, 7>& wam_limits() noexcept;

/// One WAM: base position in W (base orientation = W) and the end-effector
/// (tool) point: DH frame 7 translated by tool_z along the flange normal (z of
/// DH frame 6, which is -y of DH frame 7 since alpha_7 = -pi/2); the tool frame
/// has frame 7's orientation. tool_station() is that point in frame 7.
struct WamArm {
  Vec3<double> base = Vec3<double>::Zero();
  double tool_z = 0.0;

  /// Pose of DH frame `upto` (0..7; 7 includes the tool offset) in W.
  Pose<double> fk(const Vec7& q, int upto = 7) const noexcept;
  Vec3<double> tool_station() const noexcept { return Vec3<double>(0.0, -tool_z, 0.0); }
  /// The farthest the tool point gets from the shoulder (the base) at any q:
  /// the sum of the DH offsets |a_i| + |d_i| and tool_z (triangle inequality).
  /// A pose farther away is out of the arm's workspace.
  double reach() const noexcept;
};

struct IkResult {
  Vec7 q;
  double pos_err = 0;  // m
  double ang_err = 0;  // rad
  bool ok = false;
};

/// Damped-least-squares IK of the full tool pose from seed q0, with a
/// secondary pull towards `rest` and joint-limit clamping (margin 0.05 rad).
/// position_only: the orientation is left free (ang_err then reports 0).
IkResult wam_ik(const WamArm& arm, const Pose<double>& target, const Vec7& seed, const Vec7& rest,
                int max_iter = 400, bool position_only = false) noexcept;

}  // namespace bipose::sim
