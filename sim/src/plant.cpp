// The Simbody plant: the only file of sim/ that includes Simbody. See
// plant.hpp for the model and the control law.
#include "bipose/sim/plant.hpp"

#include <Simbody.h>

#include <Eigen/Dense>
#include <cmath>
#include <stdexcept>

namespace bipose::sim {

using namespace SimTK;

namespace {

SimTK::Vec3 to_simtk(const bipose::Vec3<double>& v) { return SimTK::Vec3(v[0], v[1], v[2]); }
bipose::Vec3<double> to_eigen(const SimTK::Vec3& v) { return bipose::Vec3<double>(v[0], v[1], v[2]); }

bipose::Quat<double> to_quat(const SimTK::Rotation& R) {
  Mat3<double> m;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) m(i, j) = R[i][j];
  return rotation_to_quat<double>(m);
}

// Link body of DH link i: mass properties about the DH frame origin.
Body::Rigid link_body(const LinkInertia& li) {
  const SimTK::Vec3 com(li.com[0], li.com[1], li.com[2]);
  const Inertia Ic(SimTK::Vec3(li.I[0], li.I[1], li.I[2]), SimTK::Vec3(li.I[3], li.I[4], li.I[5]));
  return Body::Rigid(MassProperties(li.mass, com, Ic.shiftFromMassCenter(-com, li.mass)));
}

}  // namespace

struct Plant::Impl {
  PlantConfig cfg;
  MultibodySystem system;
  SimbodyMatterSubsystem matter{system};
  GeneralForceSubsystem forces{system};
  Force::Gravity gravity;
  Force::DiscreteForces discrete;
  MobilizedBody::Pin link[2][7];
  MobilizedBody::Universal broom;
  Constraint::PointOnLine grip;
  SimTK::Vec3 station[2];
  std::unique_ptr<Integrator> integ;
  State default_state;
  int nu = 0;
  int arm_u[2][7] = {};
  int pas_u[2] = {-1, -1};
  Vec7 posture[2];
  ArmCommand cmd[2];
  std::vector<Perturbation> perts;
  AppliedWrench applied;
  Vec7 tau[2];
  std::int64_t ticks = 0;
  std::int64_t steps_before = 0;

  explicit Impl(const PlantConfig& c) : cfg(c) {
    const SweepGeometry& g = cfg.geometry;
    gravity = Force::Gravity(forces, matter, -ZAxis, cfg.gravity);
    discrete = Force::DiscreteForces(forces, matter);
    const auto& dh = wam_dh();
    const auto& in = wam_inertia();
    const auto& lim = wam_limits();
    const bipose::Vec3<double> base[2] = {g.left_base, g.right_base};
    const double tool[2] = {g.left_tool, g.right_tool};
    for (int a = 0; a < 2; ++a) {
      MobilizedBody parent = matter.Ground();
      Transform X_PF(to_simtk(base[a]));
      for (int i = 0; i < 7; ++i) {
        const DhRow& r = dh[size_t(i)];
        // Child frame (DH frame i) = M * Tz(d) Tx(a) Rx(alpha).
        const Transform X_MB(SimTK::Rotation(r.alpha, XAxis), SimTK::Vec3(r.a, 0, r.d));
        link[a][i] = MobilizedBody::Pin(parent, X_PF, link_body(in[size_t(i)]), ~X_MB);
        if (cfg.joint_stops)
          Force::MobilityLinearStop(forces, link[a][i], MobilizerQIndex(0), 2000.0, 0.5, lim[size_t(i)].lo,
                                    lim[size_t(i)].hi);
        parent = link[a][i];
        X_PF = Transform();
      }
      station[a] = SimTK::Vec3(0, -tool[a], 0);
    }
    if (cfg.broom) {
      // Cardan mounting: F's -z along the handle at the nominal start, seen
      // from the right tool frame.
      const SweepTask task(g);
      const bipose::Quat<double> qR0 = task.pose_in_object(1, 0.0).q;
      const bipose::Vec3<double> d_tool = qrotate(qconj(qR0), task.handle_in_object(0.0));
      const UnitVec3 zF(-to_simtk(d_tool));
      const SimTK::Rotation R_F(zF, ZAxis, UnitVec3(XAxis), XAxis);
      const double L = g.broom_length, mh = g.handle_mass, mb = g.head_mass;
      const double m = mh + mb;
      const SimTK::Vec3 com(0, 0, -(mh * L / 2 + mb * L) / m);
      const double Ixx = mh * L * L / 3 + mb * L * L + mb * g.head_width * g.head_width / 12;
      const double Izz = mb * g.head_width * g.head_width / 12 + 1e-4;
      broom = MobilizedBody::Universal(link[1][6], Transform(R_F, station[1]),
                                       Body::Rigid(MassProperties(m, com, Inertia(Ixx, Ixx, Izz))), Transform());
      grip = Constraint::PointOnLine(broom, UnitVec3(0, 0, -1), SimTK::Vec3(0), link[0][6], station[0]);
    }
    system.realizeTopology();
    default_state = system.getDefaultState();
    system.realizeModel(default_state);
    nu = default_state.getNU();
    for (int a = 0; a < 2; ++a)
      for (int i = 0; i < 7; ++i) arm_u[a][i] = int(link[a][i].getFirstUIndex(default_state));
    if (cfg.broom) {
      pas_u[0] = int(broom.getFirstUIndex(default_state));
      pas_u[1] = pas_u[0] + 1;
    }
    if (cfg.integrator == IntegratorKind::semi_explicit_euler2)
      integ = std::make_unique<SemiExplicitEuler2Integrator>(system);
    else
      integ = std::make_unique<RungeKuttaMersonIntegrator>(system);
    integ->setAccuracy(cfg.accuracy);
    integ->setConstraintTolerance(cfg.constraint_tol);
    integ->setAllowInterpolation(false);
    integ->setMaximumStepSize(cfg.tick);
    for (int a = 0; a < 2; ++a) {
      posture[a].setZero();
      tau[a].setZero();
    }
    State s = default_state;
    Vec7 q0 = Vec7::Zero();
    q0 << 0, 1.0, 0, 1.5, 0, 0.3, 0;
    configure(s, q0, q0);
  }

  const State& st() const { return integ->getState(); }

  bool configure(State& s, const Vec7& ql, const Vec7& qr) {
    for (int i = 0; i < 7; ++i) {
      link[0][i].setAngle(s, ql[i]);
      link[1][i].setAngle(s, qr[i]);
    }
    s.updU() = 0;
    s.setTime(0);
    bool ok = true;
    if (cfg.broom) {
      system.realize(s, Stage::Position);
      const SimTK::Vec3 C = link[1][6].findStationLocationInGround(s, station[1]);
      const SimTK::Vec3 Lg = link[0][6].findStationLocationInGround(s, station[0]);
      const SimTK::Vec3 dv = Lg - C;
      if (dv.norm() < 1e-3) ok = false;
      const SimTK::Rotation R_GF = link[1][6].getBodyRotation(s) * broom.getDefaultInboardFrame().R();
      const SimTK::Vec3 dF = ~R_GF * (dv / (dv.norm() + 1e-300));
      const double b = std::asin(std::max(-1.0, std::min(1.0, -dF[0])));
      const double a = std::atan2(dF[1], -dF[2]);
      broom.setOneQ(s, 0, a);
      broom.setOneQ(s, 1, b);
      system.realize(s, Stage::Position);
      system.project(s, cfg.constraint_tol);
    }
    system.realize(s, Stage::Velocity);
    for (int a = 0; a < 2; ++a) cmd[a] = ArmCommand{};
    posture[0] = ql;
    posture[1] = qr;
    ticks = 0;
    clear_forces(s);
    integ->initialize(s);
    steps_before = 0;
    return ok;
  }

  void clear_forces(State& s) { discrete.clearAllForces(s); }

  // Control law at state s (realized to Velocity); writes the discrete forces.
  void control(State& s) {
    const double t = s.getTime();
    applied = AppliedWrench{};
    ArmCommand c[2] = {cmd[0], cmd[1]};
    for (const Perturbation& p : perts) {
      if (!(t >= p.t0 - 1e-12 && t < p.t1 - 1e-12)) continue;
      const int a = int(p.arm);
      applied.force[a] += p.force;
      applied.torque[a] += p.torque;
      if (p.mode == PerturbMode::controller) {
        c[a].acc_lin += p.force;
        c[a].acc_ang += p.torque;
      }
    }
    // Joint accelerations of each arm.
    Eigen::VectorXd udot = Eigen::VectorXd::Zero(nu);
    for (int a = 0; a < 2; ++a) {
      Matrix Jm;
      matter.calcFrameJacobian(s, link[a][6].getMobilizedBodyIndex(), station[a], Jm);
      Eigen::Matrix<double, 6, 7> J;
      Vec7 ua, qa;
      for (int i = 0; i < 7; ++i) {
        for (int r = 0; r < 6; ++r) J(r, i) = Jm(r, arm_u[a][i]);
        ua[i] = link[a][i].getOneU(s, 0);
        qa[i] = link[a][i].getOneQ(s, 0);
      }
      const SpatialVec bias = matter.calcBiasForFrameJacobian(s, link[a][6].getMobilizedBodyIndex(), station[a]);
      Eigen::Matrix<double, 6, 1> acc;
      acc.head<3>() = c[a].acc_ang;
      acc.tail<3>() = c[a].acc_lin;
      for (int r = 0; r < 3; ++r) {
        acc[r] -= bias[0][r];
        acc[3 + r] -= bias[1][r];
      }
      // Singularity-robust inverse (damped least squares, damping only near a
      // singularity, Nakamura/Maciejewski): lambda^2 = lambda_max^2 (1 - (s/eps)^2)
      // for singular values s < eps. Undamped, J+ turns a bounded task
      // acceleration into joint accelerations ~ 1/s_min: near the left arm's
      // straight-elbow boundary at the end of some sweeps they grew without
      // bound and the integrator's step collapsed (R8, docs/reliability.md).
      // Damped, the hand lags the command along the singular direction instead.
      const Eigen::JacobiSVD<Eigen::Matrix<double, 6, 7>> svd(J, Eigen::ComputeFullU | Eigen::ComputeFullV);
      const Eigen::Matrix<double, 6, 1> sv = svd.singularValues();
      const double eps = cfg.singular_eps, lmax = cfg.singular_damping;
      Eigen::Matrix<double, 6, 1> inv, proj;
      for (int k = 0; k < 6; ++k) {
        const double r = sv[k] / eps;
        const double lam2 = sv[k] < eps ? lmax * lmax * (1.0 - r * r) : 0.0;
        const double den = sv[k] * sv[k] + lam2;
        inv[k] = den > 1e-300 ? sv[k] / den : 0.0;
        proj[k] = den > 1e-300 ? sv[k] * sv[k] / den : 0.0;
      }
      const Eigen::Matrix<double, 7, 6> V6 = svd.matrixV().leftCols<6>();
      const Eigen::Matrix<double, 7, 6> Jp = V6 * inv.asDiagonal() * svd.matrixU().transpose();
      const Eigen::Matrix<double, 7, 7> N = Eigen::Matrix<double, 7, 7>::Identity() - V6 * proj.asDiagonal() * V6.transpose();
      const Vec7 u0 = cfg.posture_kp * (posture[a] - qa) - cfg.posture_kd * ua;
      const Vec7 ud = Jp * acc + N * u0;
      for (int i = 0; i < 7; ++i) udot[arm_u[a][i]] = ud[i];
    }
    Eigen::Matrix2d Gp = Eigen::Matrix2d::Identity();
    Eigen::MatrixXd Ga;
    if (cfg.broom) {
      Matrix G;
      matter.calcG(s, G);
      Vector b;
      matter.calcBiasForAccelerationConstraints(s, b);
      Ga.resize(2, 14);
      for (int r = 0; r < 2; ++r) {
        for (int k = 0; k < 2; ++k) Gp(r, k) = G(r, pas_u[k]);
        for (int a = 0; a < 2; ++a)
          for (int i = 0; i < 7; ++i) Ga(r, a * 7 + i) = G(r, arm_u[a][i]);
      }
      Eigen::Vector2d rhs(-b[0], -b[1]);
      for (int a = 0; a < 2; ++a)
        for (int i = 0; i < 7; ++i) rhs -= Ga.col(a * 7 + i) * udot[arm_u[a][i]];
      const Eigen::Vector2d up = Gp.partialPivLu().solve(rhs);
      udot[pas_u[0]] = up[0];
      udot[pas_u[1]] = up[1];
    }
    Vector udotS(nu);
    for (int i = 0; i < nu; ++i) udotS[i] = udot[i];
    Vector res;
    matter.calcResidualForceIgnoringConstraints(s, Vector(), gravity.getBodyForces(s), udotS, res);
    Eigen::VectorXd ta(14);
    for (int a = 0; a < 2; ++a)
      for (int i = 0; i < 7; ++i) ta[a * 7 + i] = res[arm_u[a][i]];
    if (cfg.broom) {
      const Eigen::Vector2d rp(res[pas_u[0]], res[pas_u[1]]);
      ta -= Ga.transpose() * Gp.transpose().partialPivLu().solve(rp);
    }
    for (int a = 0; a < 2; ++a)
      for (int i = 0; i < 7; ++i) {
        tau[a][i] = ta[a * 7 + i];
        discrete.setOneMobilityForce(s, link[a][i], MobilizerUIndex(0), tau[a][i]);
      }
    discrete.clearAllBodyForces(s);
    for (int a = 0; a < 2; ++a) {
      bool phys = false;
      SimTK::Vec3 F(0), T(0);
      for (const Perturbation& p : perts) {
        if (int(p.arm) != a || p.mode != PerturbMode::physical) continue;
        if (!(t >= p.t0 - 1e-12 && t < p.t1 - 1e-12)) continue;
        F += to_simtk(p.force);
        T += to_simtk(p.torque);
        phys = true;
      }
      if (!phys) continue;
      const SimTK::Vec3 r = link[a][6].getBodyRotation(s) * station[a];
      discrete.setOneBodyForce(s, link[a][6], SpatialVec(T + r % F, F));
    }
  }

  void step() {
    State& s = integ->updAdvancedState();
    system.realize(s, Stage::Velocity);
    control(s);
    integ->reinitialize(Stage::Dynamics, false);
    const double t_next = double(ticks + 1) * cfg.tick;
    int guard = 0;
    while (integ->getTime() < t_next - 1e-12) {
      const Integrator::SuccessfulStepStatus status = integ->stepTo(t_next);
      if (status == Integrator::EndOfSimulation || ++guard > 100000)
        throw std::runtime_error("sim: integrator stopped: " + integ->getTerminationReasonString(integ->getTerminationReason()));
    }
    ++ticks;
  }

  ArmState arm_state(int a) const {
    const State& s = st();
    system.realize(s, Stage::Velocity);
    ArmState out;
    out.p = to_eigen(link[a][6].findStationLocationInGround(s, station[a]));
    out.q = to_quat(link[a][6].getBodyRotation(s));
    out.v = to_eigen(link[a][6].findStationVelocityInGround(s, station[a]));
    out.w = to_eigen(link[a][6].getBodyAngularVelocity(s));
    return out;
  }
};

Plant::Plant(const PlantConfig& config) : impl_(std::make_unique<Impl>(config)) {}
Plant::~Plant() = default;
Plant::Plant(Plant&&) noexcept = default;
Plant& Plant::operator=(Plant&&) noexcept = default;

const PlantConfig& Plant::config() const noexcept { return impl_->cfg; }

bool Plant::set_configuration(const Vec7& q_left, const Vec7& q_right) {
  State s = impl_->default_state;
  return impl_->configure(s, q_left, q_right);
}

bool Plant::place(const Pose<double>& left, const Pose<double>& right) {
  // Seeds: the postures of the nominal sweep's start (natural wrists).
  const SweepGeometry& g = impl_->cfg.geometry;
  const SweepTask task(g);
  const IkResult a = wam_ik(g.left_arm(), left, task.left_posture(), task.left_posture(), 2000);
  const IkResult b = wam_ik(g.right_arm(), right, task.right_posture(), task.right_posture(), 2000);
  const bool closed = set_configuration(a.q, b.q);
  return closed && a.pos_err < 1e-5 && b.pos_err < 1e-5 && a.ang_err < 1e-5 && b.ang_err < 1e-5;
}

void Plant::set_posture_targets(const Vec7& q_left, const Vec7& q_right) {
  impl_->posture[0] = q_left;
  impl_->posture[1] = q_right;
}

void Plant::set_command(const ArmCommand& left, const ArmCommand& right) {
  impl_->cmd[0] = left;
  impl_->cmd[1] = right;
}

void Plant::set_perturbations(const std::vector<Perturbation>& p) { impl_->perts = p; }

void Plant::step() { impl_->step(); }

double Plant::time() const noexcept { return impl_->integ->getTime(); }
std::int64_t Plant::ticks() const noexcept { return impl_->ticks; }

ArmState Plant::arm(ArmId a) const { return impl_->arm_state(int(a)); }

Vec7 Plant::joints(ArmId a) const {
  Vec7 q;
  for (int i = 0; i < 7; ++i) q[i] = impl_->link[int(a)][i].getOneQ(impl_->st(), 0);
  return q;
}
Vec7 Plant::joint_speeds(ArmId a) const {
  Vec7 u;
  for (int i = 0; i < 7; ++i) u[i] = impl_->link[int(a)][i].getOneU(impl_->st(), 0);
  return u;
}
Vec7 Plant::torques(ArmId a) const { return impl_->tau[int(a)]; }
const AppliedWrench& Plant::applied_wrench() const noexcept { return impl_->applied; }

double Plant::constraint_error() const {
  if (!impl_->cfg.broom) return 0.0;
  const State& s = impl_->st();
  impl_->system.realize(s, Stage::Position);
  const SimTK::Vec3 C = impl_->broom.getBodyOriginLocation(s);
  const SimTK::Vec3 d = impl_->broom.getBodyRotation(s) * SimTK::Vec3(0, 0, -1);
  const SimTK::Vec3 P = impl_->link[0][6].findStationLocationInGround(s, impl_->station[0]);
  const SimTK::Vec3 r = P - C;
  return (r - (~r * d) * d).norm();
}

bipose::Vec3<double> Plant::broom_head() const {
  if (!impl_->cfg.broom) return bipose::Vec3<double>::Zero();
  const State& s = impl_->st();
  impl_->system.realize(s, Stage::Position);
  return to_eigen(impl_->broom.findStationLocationInGround(s, SimTK::Vec3(0, 0, -impl_->cfg.geometry.broom_length)));
}

std::array<bipose::Vec3<double>, kArmPoints> Plant::arm_points(ArmId a) const {
  const State& s = impl_->st();
  impl_->system.realize(s, Stage::Position);
  const int i = int(a);
  std::array<bipose::Vec3<double>, kArmPoints> pts;
  pts[0] = i == 0 ? impl_->cfg.geometry.left_base : impl_->cfg.geometry.right_base;
  for (int j = 0; j < 7; ++j) pts[std::size_t(j) + 1] = to_eigen(impl_->link[i][j].getBodyOriginLocation(s));
  pts[8] = to_eigen(impl_->link[i][6].findStationLocationInGround(s, impl_->station[i]));
  return pts;
}

bipose::Vec3<double> Plant::cardan_angles() const {
  if (!impl_->cfg.broom) return bipose::Vec3<double>::Zero();
  return bipose::Vec3<double>(impl_->broom.getOneQ(impl_->st(), 0), impl_->broom.getOneQ(impl_->st(), 1), 0.0);
}

std::int64_t Plant::integrator_steps() const { return std::int64_t(impl_->integ->getNumStepsTaken()); }

double Plant::energy() const {
  const State& s = impl_->st();
  impl_->system.realize(s, Stage::Dynamics);
  return impl_->system.calcEnergy(s);
}

}  // namespace bipose::sim
