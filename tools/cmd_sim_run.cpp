// `bipose sim MODEL [--object-pose px,py,pz,qw,qx,qy,qz] [--perturb SPEC]...
//              [--order product-then-gmr|gmr-then-product] [--runtime double|fixed] [--duration T]
//              [--log-every N] [--integrator rk-merson|semi-explicit-euler2]
//              [--gains fixed|variable] [--k-pos MIN,MAX] [--k-rot MIN,MAX] [--sigma-pos M]
//              [--sigma-rot R] [--zeta Z] [--rate-fraction F] [--gain-update staged|every-tick]
//              [--arm-points FILE] [--quiet] -o LOG.csv`
// Closed-loop reproduction in the Simbody plant with the runtime in the loop
// (docs/simulation.md). SPEC = arm=right,t0=2,t1=3.5,fx=0,fy=-30,fz=0,tx=0,ty=0,tz=0.5[,mode=physical|controller]
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>
#include <string>
#include <vector>

#include "bipose/port/sim_reproduction.hpp"
#include "bipose/train/csv.hpp"
#include "bipose/train/files.hpp"
#include "bipose/train/model_io.hpp"
#include "cli.hpp"

namespace {

std::vector<double> parse_list(const std::string& what, const std::string& s) {
  std::vector<double> out;
  std::stringstream ss(s);
  std::string item;
  while (std::getline(ss, item, ',')) out.push_back(bipose::cli::parse_double(what, item));
  return out;
}

constexpr double kMaxDuration = 3600.0;  // [s]

std::string help() {
  using bipose::cli::format;
  const bipose::port::SimRunConfig d;
  return format("usage: bipose sim MODEL -o LOG.csv [options]\n\n"
                "Closed-loop reproduction in the Simbody plant with the runtime in the loop at 1 kHz\n"
                "(docs/simulation.md). The log's first 22 columns are a demonstration CSV.\n\noptions:\n"
                "  -o LOG.csv            the log (required)\n"
                "  --object-pose px,py,pz,qw,qx,qy,qz\n"
                "                        sweep-area frame in the world [m, unit quaternion]\n"
                "                        (default the nominal area %.4g,%.4g,%.4g,%.4g,%.4g,%.4g,%.4g)\n"
                "  --perturb SPEC        arm=left|right,t0=S,t1=S,fx=N,fy=N,fz=N,tx=NM,ty=NM,tz=NM\n"
                "                        [,mode=controller|physical]: a force [N] and torque [N m] in the world\n"
                "                        frame over [t0, t1) [s]; keys in any order, missing ones 0 / right /\n"
                "                        controller; repeatable (default none)\n"
                "  --order O             product-then-gmr | gmr-then-product (default %s; gmr-then-product\n"
                "                        with --runtime fixed)\n"
                "  --runtime R           double | fixed: the double runtime, or the fixed-point one\n"
                "                        (docs/fixed-point.md: gmr-then-product, fixed gains; default double)\n"
                "  --duration T          simulated time [s], (0, %g) (default %g)\n"
                "  --log-every N         ticks per log row, 1..1000000 (default %d: every 1 ms tick)\n"
                "  --integrator I        rk-merson | semi-explicit-euler2 (default %s)\n"
                "  --gains G             fixed | variable: the model's gains, or stiffness from the attractor's\n"
                "                        covariance (docs/runtime.md \"Variable impedance\"; default fixed)\n"
                "  --k-pos MIN,MAX       variable: translational stiffness range [1/s^2], both arms (default %g,%g)\n"
                "  --k-rot MIN,MAX       variable: rotational stiffness range [1/s^2], both arms (default %g,%g)\n"
                "  --sigma-pos M         variable: deviation at which stiffness reaches MAX [m] (default %g)\n"
                "  --sigma-rot R         variable: the same for rotation [rad] (default %g)\n"
                "  --zeta Z              variable: damping ratio, (0, 100] (default %g)\n"
                "  --rate-fraction F     variable: fraction of the derived stiffness-rate bound, (0, 1] (default %g)\n"
                "  --gain-update U       variable: staged (one part per tick, the firmware's cost) | every-tick\n"
                "                        (every part from the exact covariance at every tick) (default %s)\n"
                "  --arm-points FILE     also write the arms as chains of points per log row (base, link\n"
                "                        frames, end-effector; docs/simulation.md) to FILE (default none)\n"
                "  --quiet               no summary line\n",
                d.object.p.x(), d.object.p.y(), d.object.p.z(), d.object.q.w(), d.object.q.x(), d.object.q.y(),
                d.object.q.z(),
                bipose::order_name(d.order),
                kMaxDuration, d.duration, d.log_every,
                d.plant.integrator == bipose::sim::IntegratorKind::runge_kutta_merson ? "rk-merson"
                                                                                       : "semi-explicit-euler2",
                d.impedance.pos[0].k_min, d.impedance.pos[0].k_max, d.impedance.rot[0].k_min, d.impedance.rot[0].k_max,
                d.impedance.pos[0].sigma_ref, d.impedance.rot[0].sigma_ref, d.impedance.zeta, d.impedance.rate_fraction,
                d.impedance.staged ? "staged" : "every-tick");
}

int run_sim(const bipose::cli::Args& args) {
  using namespace bipose::cli;
  ArgParser ap(args);
  std::string out, v;
  if (!ap.option("-o", out))
    throw UsageError("usage: bipose sim MODEL [--object-pose px,py,pz,qw,qx,qy,qz] [--perturb SPEC] [--order ORDER] "
                     "[--duration T] -o LOG.csv");
  bipose::port::SimRunConfig cfg;
  if (ap.option("--object-pose", v)) {
    const auto x = bipose::cli::parse_pose("--object-pose", v);
    cfg.object.p = bipose::Vec3<double>(x[0], x[1], x[2]);
    cfg.object.q = bipose::Quat<double>(x[3], x[4], x[5], x[6]);
  }
  while (ap.option("--perturb", v)) {
    bipose::sim::Perturbation p;
    std::string err;
    if (!bipose::port::parse_perturbation(v, p, err)) throw UsageError("--perturb: " + err);
    cfg.perturbations.push_back(p);
  }
  const bool order_given = ap.option("--order", v);
  if (order_given && !bipose::order_from_name(v.c_str(), cfg.order))
    throw UsageError("--order must be product-then-gmr or gmr-then-product");
  if (ap.option("--runtime", v)) {
    if (v == "fixed") cfg.fixed_point = true;
    else if (v != "double") throw UsageError("--runtime must be double or fixed, not '" + v + "'");
  }
  if (cfg.fixed_point) {
    if (!order_given) cfg.order = bipose::ReproductionOrder::gmr_then_product;
    if (cfg.order != bipose::ReproductionOrder::gmr_then_product)
      throw UsageError("--runtime fixed runs gmr-then-product only (docs/fixed-point.md \"Orders\")");
  }
  if (ap.option("--duration", v)) {
    cfg.duration = parse_double("--duration", v);
    if (!(cfg.duration > 0 && cfg.duration < kMaxDuration)) throw UsageError("--duration must be in (0, 3600) s");
  }
  if (ap.option("--log-every", v)) {
    cfg.log_every = static_cast<int>(parse_int("--log-every", v, 1, 1000000));
  }
  if (ap.option("--integrator", v)) {
    if (v == "rk-merson") cfg.plant.integrator = bipose::sim::IntegratorKind::runge_kutta_merson;
    else if (v == "semi-explicit-euler2") cfg.plant.integrator = bipose::sim::IntegratorKind::semi_explicit_euler2;
    else throw UsageError("--integrator must be rk-merson or semi-explicit-euler2");
  }
  if (ap.option("--gains", v)) {
    if (v == "fixed") cfg.variable_gains = false;
    else if (v == "variable") cfg.variable_gains = true;
    else throw UsageError("--gains must be fixed or variable");
  }
  if (cfg.fixed_point && cfg.variable_gains)
    throw UsageError("--gains variable needs --runtime double: the variable-impedance policy is not in fixed point");
  auto range = [&](const char* name, bipose::StiffnessRange<double>* parts) {
    std::string r;
    if (!ap.option(name, r)) return;
    const auto x = parse_list(name, r);
    if (x.size() != 2) throw UsageError(std::string(name) + " needs MIN,MAX");
    for (int a = 0; a < 2; ++a) {
      parts[a].k_min = x[0];
      parts[a].k_max = x[1];
    }
  };
  range("--k-pos", cfg.impedance.pos);
  range("--k-rot", cfg.impedance.rot);
  if (ap.option("--sigma-pos", v))
    for (auto& p : cfg.impedance.pos) p.sigma_ref = parse_double("--sigma-pos", v);
  if (ap.option("--sigma-rot", v))
    for (auto& p : cfg.impedance.rot) p.sigma_ref = parse_double("--sigma-rot", v);
  if (ap.option("--zeta", v)) cfg.impedance.zeta = parse_double("--zeta", v);
  if (ap.option("--rate-fraction", v)) cfg.impedance.rate_fraction = parse_double("--rate-fraction", v);
  if (ap.option("--gain-update", v)) {
    if (v != "staged" && v != "every-tick") throw UsageError("--gain-update must be staged or every-tick, not '" + v + "'");
    cfg.impedance.staged = v == "staged";
  }
  if (bipose::validate(cfg.impedance) != bipose::Status::ok)
    throw UsageError("variable-gain parameters out of range: stiffness in [1, 1e4] 1/s^2 with MIN <= MAX, sigma > 0, "
                     "zeta in (0, 100], rate fraction in (0, 1]");
  std::string points_out;
  if (ap.option("--arm-points", points_out)) cfg.record_arm_points = true;
  const bool quiet = ap.flag("--quiet");
  const auto pos = ap.positionals();
  if (pos.size() != 1) throw UsageError("expected one MODEL file");
  // The log is written like every output: checked first, temporary + rename.
  bipose::train::OutputFiles outputs;
  outputs.add(out, "-o");
  if (cfg.record_arm_points) outputs.add(points_out, "--arm-points");
  outputs.not_input(pos[0]);
  // The one validity rule every tool applies (bipose::train::parse_model); the
  // runtime's load below then only adds its capacities (K <= kSimMaxStates).
  const std::vector<std::uint8_t> bytes = bipose::train::read_model_bytes(pos[0]);
  (void)bipose::train::parse_model(pos[0], bytes);

  const auto res = bipose::port::run_sim_reproduction(bytes.data(), bytes.size(), cfg);
  if (res.load_status == bipose::Status::dims_exceed_capacity)
    throw UsageError(pos[0] + ": the simulation's runtime holds at most K = " +
                     std::to_string(bipose::port::kSimMaxStates) + " states and P = " +
                     std::to_string(bipose::port::kSimMaxFrames) + " frames (dims_exceed_capacity)");
  if (res.load_status != bipose::Status::ok)
    throw UsageError(pos[0] + ": model refused by the runtime: " + bipose::status_name(res.load_status));
  std::ostringstream o;
  bipose::port::write_sim_log_csv(o, res);
  if (const int line = bipose::train::first_non_finite_line(o.str()))
    throw std::runtime_error(out + ": line " + std::to_string(line) +
                             " of the log would hold a non-finite value (the simulation diverged); nothing written");
  std::vector<std::string> texts{o.str()};
  if (cfg.record_arm_points) {
    std::ostringstream p;
    bipose::port::write_sim_arm_points_csv(p, res);
    if (const int line = bipose::train::first_non_finite_line(p.str()))
      throw std::runtime_error(points_out + ": line " + std::to_string(line) + " would hold a non-finite value; nothing written");
    texts.push_back(p.str());
  }
  outputs.commit(texts);
  if (!quiet)
    std::printf("%s: %.3f s simulated in %.3f s wall (%.2fx real time), %u ticks, %u runtime faults, %u overruns, "
                "max grip error %.2g m%s\n",
                out.c_str(), res.sim_seconds, res.wall_seconds, res.sim_seconds / std::max(res.wall_seconds, 1e-9),
                res.stats.ticks, res.stats.runtime_faults, res.stats.overruns, res.max_grip_error,
                res.start_reached ? "" : " (start pose NOT reached exactly)");
  // Not a fault, but the user should know the run outlasted the demonstrations.
  if (res.stats.time_clamped > 0)
    std::fprintf(stderr,
                 "bipose sim: note: %u tick(s) past the model's trained time range: the attractors hold the "
                 "range's end (status time_clamped)\n",
                 res.stats.time_clamped);
  return 0;
}

}  // namespace
BIPOSE_SUBCOMMAND(sim_run, "sim", "closed-loop reproduction in the Simbody plant (bipose sim MODEL -o LOG.csv)",
                  run_sim, help);
