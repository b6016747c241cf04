// WAM data and Eigen-only kinematics; see wam.hpp.
#include "bipose/sim/wam.hpp"

#include <Eigen/Dense>
#include <cmath>

namespace bipose::sim {

namespace {
constexpr double kPi = 3.14159265358979323846;
}

const std::array<DhRow, 7>& wam_dh() noexcept {
  static const std::array<DhRow, 7> t{{{0.0, -kPi / 2, 0.0},
                                       {0.0, kPi / 2, 0.0},
                                       {0.045, -kPi / 2, 0.55},
                                       {-0.045, kPi / 2, 0.0},
                                       {0.0, -kPi / 2, 0.3},
                                       {0.0, kPi / 2, 0.0},
                                       {0.0, -kPi / 2, 0.0609}}};
  return t;
}

// libbarrett config/wam7w.conf, "dynamics: moving" (see wam.hpp for the caveat).
const std::array<LinkInertia, 7>& wam_inertia() noexcept {
  static const std::array<LinkInertia, 7> t{{
      {10.76768767, {-0.00443422, 0.12189039, -0.00066489},
       {0.13488033, 0.11328369, 0.09046330, -0.00213041, -0.00012485, 0.00068555}},
      {3.87493756, {-0.00236983, 0.03105614, 0.01542114},
       {0.02140958, 0.01377875, 0.01558906, 0.00027172, 0.00002461, -0.00181920}},
      {1.80228141, {-0.03825858, 0.20750770, 0.00003309},
       {0.05911077, 0.00324550, 0.05927043, -0.00249612, 0.00000738, -0.00001767}},
      {2.40016804, {0.00498512, -0.00022942, 0.13271662},
       {0.01491672, 0.01482922, 0.00294463, 0.00001741, -0.00150604, -0.00002109}},
      {0.12376019, {0.00008921, 0.00511217, 0.00435824},
       {0.00005029, 0.00007582, 0.00006270, 0.00000020, -0.00000005, -0.00000359}},
      {0.41797364, {-0.00012262, -0.01703194, 0.02468336},
       {0.00055516, 0.00024367, 0.00045358, 0.00000061, -0.00000074, -0.00004590}},
      {0.06864753, {-0.00007974, 0.00016313, -0.00323552},
       {0.00003773, 0.00003806, 0.00007408, -0.00000019, 0.0, 0.0}},
  }};
  return t;
}

// Barrett WAM user manual, joint ranges of the 7-DoF arm [rad].
const std::array<JointLimit, 7>& wam_limits() noexcept {
  static const std::array<JointLimit, 7> t{
      {{-2.6, 2.6}, {-2.0, 2.0}, {-2.8, 2.8}, {-0.9, 3.1}, {-4.76, 1.24}, {-1.6, 1.6}, {-3.0, 3.0}}};
  return t;
}

double WamArm::reach() const noexcept {
  double r = tool_z;
  for (const DhRow& row : wam_dh()) r += std::fabs(row.a) + std::fabs(row.d);
  return r;
}

Pose<double> WamArm::fk(const Vec7& q, int upto) const noexcept {
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  Eigen::Vector3d p = base;
  const auto& dh = wam_dh();
  const int n = upto > 7 ? 7 : upto;
  for (int i = 0; i < n; ++i) {
    const double ct = std::cos(q[i]), st = std::sin(q[i]);
    const double ca = std::cos(dh[size_t(i)].alpha), sa = std::sin(dh[size_t(i)].alpha);
    Eigen::Matrix3d Ri;
    Ri << ct, -st * ca, st * sa, st, ct * ca, -ct * sa, 0, sa, ca;
    const Eigen::Vector3d pi(dh[size_t(i)].a * ct, dh[size_t(i)].a * st, dh[size_t(i)].d);
    p = p + R * pi;
    R = R * Ri;
  }
  if (upto >= 7) p = p - R.col(1) * tool_z;  // along the flange normal z6 = -y7
  Pose<double> out;
  out.p = p;
  out.q = rotation_to_quat<double>(R);
  return out;
}

IkResult wam_ik(const WamArm& arm, const Pose<double>& target, const Vec7& seed, const Vec7& rest,
                int max_iter, bool position_only) noexcept {
  IkResult r;
  Vec7 q = seed;
  const auto& lim = wam_limits();
  auto err = [&](const Vec7& qq) {
    const Pose<double> x = arm.fk(qq);
    Eigen::Matrix<double, 6, 1> e;
    e.head<3>() = target.p - x.p;
    e.tail<3>() = position_only ? Vec3<double>::Zero() : quat_error<double>(target.q, x.q);
    return e;
  };
  for (int it = 0; it < max_iter; ++it) {
    const Eigen::Matrix<double, 6, 1> e = err(q);
    r.pos_err = e.head<3>().norm();
    r.ang_err = e.tail<3>().norm();
    if (r.pos_err < 1e-9 && r.ang_err < 1e-9) break;
    Eigen::Matrix<double, 6, 7> J;
    const double h = 1e-7;
    for (int j = 0; j < 7; ++j) {
      Vec7 qp = q;
      qp[j] += h;
      J.col(j) = -(err(qp) - e) / h;  // d(x)/dq
    }
    const double lam2 = 1e-6;
    const Eigen::Matrix<double, 6, 6> JJt = J * J.transpose() + lam2 * Eigen::Matrix<double, 6, 6>::Identity();
    const Eigen::Matrix<double, 7, 6> Jp = J.transpose() * JJt.ldlt().solve(Eigen::Matrix<double, 6, 6>::Identity());
    const Eigen::Matrix<double, 7, 7> N = Eigen::Matrix<double, 7, 7>::Identity() - Jp * J;
    Vec7 dq = Jp * e + N * ((position_only ? 0.3 : 0.1) * (rest - q));
    const double n = dq.norm();
    if (n > 0.2) dq *= 0.2 / n;
    q += dq;
    for (int j = 0; j < 7; ++j) {
      const double lo = lim[size_t(j)].lo + 0.05, hi = lim[size_t(j)].hi - 0.05;
      q[j] = q[j] < lo ? lo : (q[j] > hi ? hi : q[j]);
    }
  }
  r.q = q;
  r.ok = r.pos_err < 1e-6 && r.ang_err < 1e-6;
  return r;
}

}  // namespace bipose::sim
