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
#include "bipose/port/start_pose.hpp"
#include "bipose/runtime/fixed/reproducer_q.hpp"
#include "bipose/runtime/reproducer.hpp"
#include "bipose/sim/sweep_task.hpp"

namespace bipose::port {

namespace {
using Runtime = ImpedanceReproducer<double, kSimMaxStates, kSimMaxFrames>;
using FixedRuntime = fx::ReproducerQ<kSimMaxStates, kSimMaxFrames>;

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
    if (i < n) plant.step();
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

SimRunResult run_sim_reproduction(const std::uint8_t* model, std::size_t size, const SimRunConfig& cfg) {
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

bool parse_perturbation(const std::string& text, sim::Perturbation& p, std::string& error) {
  p = sim::Perturbation{};
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) {
    const auto eq = item.find('=');
    if (eq == std::string::npos) {
      error = "perturbation item '" + item + "' is not key=value";
      return false;
    }
    const std::string k = item.substr(0, eq), v = item.substr(eq + 1);
    if (k == "arm") {
      if (v == "left") p.arm = sim::ArmId::left;
      else if (v == "right") p.arm = sim::ArmId::right;
      else {
        error = "arm must be left or right, got '" + v + "'";
        return false;
      }
      continue;
    }
    if (k == "mode") {
      if (v == "physical") p.mode = sim::PerturbMode::physical;
      else if (v == "controller") p.mode = sim::PerturbMode::controller;
      else {
        error = "mode must be physical or controller, got '" + v + "'";
        return false;
      }
      continue;
    }
    char* end = nullptr;
    const double x = std::strtod(v.c_str(), &end);
    if (v.empty() || end != v.c_str() + v.size()) {
      error = "perturbation " + k + ": not a number: '" + v + "'";
      return false;
    }
    if (k == "t0") p.t0 = x;
    else if (k == "t1") p.t1 = x;
    else if (k == "fx") p.force[0] = x;
    else if (k == "fy") p.force[1] = x;
    else if (k == "fz") p.force[2] = x;
    else if (k == "tx") p.torque[0] = x;
    else if (k == "ty") p.torque[1] = x;
    else if (k == "tz") p.torque[2] = x;
    else {
      error = "unknown perturbation key '" + k + "'";
      return false;
    }
  }
  if (!(p.t1 >= p.t0)) {
    error = "perturbation needs t1 >= t0";
    return false;
  }
  return true;
}

}  // namespace bipose::port
