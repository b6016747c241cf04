// Closed-loop reproduction in the plant; see sim_reproduction.hpp.
#include "bipose/port/sim_reproduction.hpp"

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstdio>
#include <memory>
#include <ostream>
#include <sstream>
#include <stdexcept>
#include <string>

#include "bipose/core/columns.hpp"
#include "bipose/port/sim_hal.hpp"
#include "bipose/runtime/fixed/reproducer_q.hpp"
#include "bipose/runtime/reproducer.hpp"
#include "bipose/runtime/start_pose.hpp"
#include "bipose/sim/sweep_task.hpp"

namespace bipose::port {

namespace {
using Runtime = ImpedanceReproducer<double, kSimMaxStates, kSimMaxFrames>;
using FixedRuntime = fx::ReproducerQ<kSimMaxStates, kSimMaxFrames>;

// One plant step; Simbody's failure (several lines with its source
// locations) becomes one line of ours, with the time it happened.
void step_or_explain(sim::Plant& plant) {
  try {
    plant.step();
  } catch (const std::exception&) {
    char buf[320];
    std::snprintf(buf, sizeof buf,
                  "the plant's integrator could not advance past t = %.6g s: the arms were driven faster than it "
                  "can follow (a perturbation too strong or too long, or a model whose motion is too fast)",
                  plant.time());
    throw std::runtime_error(buf);
  }
}

// The closed loop, for either runtime: before_loop() runs once the arms
// are placed; stiffness(row) fills the row's gain columns.
template <class R, class Before, class Stiffness>
void run_loop(R& rt, const SimRunConfig& cfg, SimRunResult& res, const Before& before_loop,
              const Stiffness& stiffness) {
  sim::Plant plant(cfg.plant);
  // Start pose: the nominal sweep's start in this object frame, refined to
  // the model's own start attractors.
  const sim::SweepTask task(cfg.plant.geometry);
  Pose<double> l = compose(cfg.object, task.pose_in_object(0, 0.0));
  Pose<double> r = compose(cfg.object, task.pose_in_object(1, 0.0));
  (void)start_attractors(rt, cfg.object, l, r, cfg.start_iterations);  // on a fault: the nominal start
  // IK from the rest postures (the plant's place()), then the sweep's start
  // posture for the null space.
  res.start_reached = plant.place(l, r);

  SimHal hal(plant, cfg.object);
  before_loop();
  ControlLoop<SimHal, R> loop(hal, rt, cfg.loop);
  plant.set_perturbations(cfg.perturbations);
  loop.start();
  const long n = std::lround(cfg.duration / cfg.plant.tick);
  const int every = cfg.log_every < 1 ? 1 : cfg.log_every;
  res.rows.reserve(size_t(n / every + 2));
  const auto w0 = std::chrono::steady_clock::now();
  for (long i = 0; i <= n; ++i) {
    loop.tick();
    // The arms where this tick measured them (before the step), like the row.
    if (cfg.record_arm_points && i % every == 0)
      res.arm_points.push_back({plant.arm_points(sim::ArmId::left), plant.arm_points(sim::ArmId::right)});
    // The command written by this tick acts over [t, t + tick): log it with
    // the measurement it was computed from, and the perturbation of that tick.
    if (i < n) step_or_explain(plant);
    const double err = plant.constraint_error();
    if (err > res.max_grip_error) res.max_grip_error = err;
    if (i % every != 0) continue;
    const TickInput<double>& in = loop.last_input();
    const TickOutput<double>& out = loop.last_output();
    SimLogRow row;
    row.t = in.t;
    row.left = Pose<double>{in.left.p, in.left.q};
    row.right = Pose<double>{in.right.p, in.right.q};
    row.object = in.object;
    row.att_left = Pose<double>{out.left.attractor_p, out.left.attractor_q};
    row.att_right = Pose<double>{out.right.attractor_p, out.right.attractor_q};
    row.acc_lin[0] = out.left.acc_lin;
    row.acc_ang[0] = out.left.acc_ang;
    row.acc_lin[1] = out.right.acc_lin;
    row.acc_ang[1] = out.right.acc_ang;
    const sim::AppliedWrench& w = plant.applied_wrench();
    for (int a = 0; a < 2; ++a) {
      if (w.force[a].squaredNorm() + w.torque[a].squaredNorm() > 0) row.pert_arm = a;
      row.force += w.force[a];
      row.torque += w.torque[a];
    }
    row.status = out.status;
    row.state = loop.state();
    row.grip_error = err;
    stiffness(row);
    res.rows.push_back(row);
  }
  res.wall_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - w0).count();
  res.sim_seconds = plant.time();
  res.stats = loop.stats();
  res.integrator_steps = plant.integrator_steps();
}

}  // namespace

std::string sim_config_error(const SimRunConfig& cfg) {
  const Pose<double>& o = cfg.object;
  if (!o.p.allFinite() || !o.q.allFinite() || !(std::fabs(o.q.norm() - 1.0) < 1e-6))
    return "the object pose must be finite with a unit quaternion";
  const sim::SweepGeometry& g = cfg.plant.geometry;
  const sim::SweepTask task(g);
  const sim::WamArm arms[2] = {g.left_arm(), g.right_arm()};
  const char* names[2] = {"left", "right"};
  char buf[256];
  for (int a = 0; a < 2; ++a) {
    const Vec3<double> p = compose(o, task.pose_in_object(a, 0.0)).p;
    const double dist = (p - arms[a].base).norm();
    if (!(dist <= arms[a].reach())) {
      std::snprintf(buf, sizeof buf,
                    "the sweep's start for this object pose is %.6g m from the %s shoulder, beyond the arm's reach "
                    "of %.6g m (the object frame is where the robot sweeps; the nominal one is %.6g m ahead)",
                    dist, names[a], arms[a].reach(), g.nominal_object.p.norm());
      return buf;
    }
  }
  for (std::size_t i = 0; i < cfg.perturbations.size(); ++i) {
    const sim::Perturbation& p = cfg.perturbations[i];
    const std::string which = "perturbation " + std::to_string(i + 1) + ": ";
    if (!std::isfinite(p.t0) || !std::isfinite(p.t1) || !(p.t1 >= p.t0)) return which + "needs finite t0 <= t1";
    for (int c = 0; c < 3; ++c) {
      if (!(std::fabs(p.force[c]) <= sim::kMaxPerturbForce)) {
        std::snprintf(buf, sizeof buf, "force component %.17g N is outside [-%.17g, %.17g] N, what the plant runs with",
                      p.force[c], sim::kMaxPerturbForce, sim::kMaxPerturbForce);
        return which + buf;
      }
      if (!(std::fabs(p.torque[c]) <= sim::kMaxPerturbTorque)) {
        std::snprintf(buf, sizeof buf,
                      "torque component %.17g N m is outside [-%.17g, %.17g] N m, what the plant runs with",
                      p.torque[c], sim::kMaxPerturbTorque, sim::kMaxPerturbTorque);
        return which + buf;
      }
    }
  }
  return "";
}

SimRunResult run_sim_reproduction(const std::uint8_t* model, std::size_t size, const SimRunConfig& cfg) {
  if (const std::string why = sim_config_error(cfg); !why.empty()) throw std::invalid_argument(why);
  SimRunResult res;
  if (cfg.fixed_point) {
    // Fixed gains only: the variable-impedance policy is not in fixed point.
    if (cfg.variable_gains) {
      res.load_status = Status::bad_argument;
      return res;
    }
    auto rt = std::make_unique<FixedRuntime>();
    res.load_status = rt->load<double>(model, size, cfg.order);
    if (res.load_status != Status::ok) return res;
    const ArmGains<double> g[2] = {rt->gains<double>(0), rt->gains<double>(1)};  // as the tick applies them (Q16)
    run_loop(*rt, cfg, res, [] {}, [&](SimLogRow& row) {
      row.gains = GainSource::fixed;
      for (int a = 0; a < 2; ++a) {
        row.k_pos[a] = g[a].kp;
        row.k_rot[a] = g[a].ko;
      }
    });
    return res;
  }
  auto rt = std::make_unique<Runtime>();
  res.load_status = rt->load(model, size, cfg.order);
  if (res.load_status != Status::ok) return res;
  run_loop(
      *rt, cfg, res,
      [&] {
        // The policy's rate bound is per tick: its period is the loop's.
        ImpedanceConfig<double> icfg = cfg.impedance;
        icfg.period = cfg.plant.tick;
        if (rt->configure(icfg) != Status::ok) throw std::runtime_error("invalid variable-impedance parameters");
        rt->set_variable(cfg.variable_gains);
      },
      [&](SimLogRow& row) {
        row.gains = rt->gain_source();
        for (int a = 0; a < 2; ++a) {
          if (rt->variable()) {
            row.k_pos[a] = rt->impedance().part[a][0].k;
            row.k_rot[a] = rt->impedance().part[a][1].k;
          } else {
            row.k_pos[a] = rt->reproducer().model().gains[a].kp;
            row.k_rot[a] = rt->reproducer().model().gains[a].ko;
          }
        }
      });
  return res;
}

const char* sim_log_header() noexcept {
  // A log is a demonstration: its first columns are the demonstration's.
  static const std::string h = [] {
    std::ostringstream os;
    columns::put(os, columns::kDemo);
    columns::put(os, columns::kAttractor, 1, true);
    columns::put(os, columns::kAcceleration, 0, true);
    os << ",pert_arm,pert_fx,pert_fy,pert_fz,pert_tx,pert_ty,pert_tz,status,loop_state,grip_err";
    columns::put(os, columns::kStiffness, 0, true);
    return os.str();
  }();
  return h.c_str();
}

void write_sim_log_csv(std::ostream& os, const SimRunResult& res) {
  os << sim_log_header() << '\n';
  char buf[64];
  auto put = [&](double v) {
    std::snprintf(buf, sizeof buf, "%.9g,", v);
    os << buf;
  };
  auto pose = [&](const Pose<double>& p) {
    for (int i = 0; i < 3; ++i) put(p.p[i]);
    for (int i = 0; i < 4; ++i) put(p.q[i]);
  };
  // Measured poses as in a demonstration file (quaternions with 17 digits).
  auto demo_pose = [&](const Pose<double>& p) {
    for (int i = 0; i < 3; ++i) {
      std::snprintf(buf, sizeof buf, "%.12g,", p.p[i]);
      os << buf;
    }
    for (int i = 0; i < 4; ++i) {
      std::snprintf(buf, sizeof buf, "%.17g,", p.q[i]);
      os << buf;
    }
  };
  for (const SimLogRow& r : res.rows) {
    put(r.t);
    demo_pose(r.left);
    demo_pose(r.right);
    demo_pose(r.object);
    pose(r.att_left);
    pose(r.att_right);
    for (int a = 0; a < 2; ++a) {
      for (int i = 0; i < 3; ++i) put(r.acc_lin[a][i]);
      for (int i = 0; i < 3; ++i) put(r.acc_ang[a][i]);
    }
    os << r.pert_arm << ',';
    for (int i = 0; i < 3; ++i) put(r.force[i]);
    for (int i = 0; i < 3; ++i) put(r.torque[i]);
    os << status_name(r.status) << ',' << loop_state_name(r.state) << ',';
    std::snprintf(buf, sizeof buf, "%.3g,", r.grip_error);
    os << buf;
    for (int a = 0; a < 2; ++a) {
      for (int i = 0; i < 3; ++i) put(r.k_pos[a][i]);
      for (int i = 0; i < 3; ++i) put(r.k_rot[a][i]);
    }
    os << gain_source_name(r.gains) << '\n';
  }
}

void write_sim_arm_points_csv(std::ostream& os, const SimRunResult& res) {
  os << "t";
  for (const char* a : {"l", "r"})
    for (int k = 0; k < sim::kArmPoints; ++k)
      for (const char* c : {"x", "y", "z"}) os << ',' << a << "_pt" << k << '_' << c;
  os << '\n';
  char buf[32];
  for (std::size_t i = 0; i < res.arm_points.size() && i < res.rows.size(); ++i) {
    std::snprintf(buf, sizeof buf, "%.9g", res.rows[i].t);
    os << buf;
    for (const auto& arm : res.arm_points[i])
      for (const Vec3<double>& p : arm)
        for (int c = 0; c < 3; ++c) {
          std::snprintf(buf, sizeof buf, ",%.6g", p[c]);
          os << buf;
        }
    os << '\n';
  }
}

}  // namespace bipose::port
