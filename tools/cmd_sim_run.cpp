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

using bipose::cli::format_number;

// "A,B,...": every item a number (an empty one, as in "1,2,", is refused).
std::vector<double> parse_list(const std::string& what, const std::string& s) {
  std::vector<double> out;
  std::size_t from = 0;
  for (;;) {
    const std::size_t c = s.find(',', from);
    out.push_back(bipose::cli::parse_double(what, s.substr(from, c == std::string::npos ? std::string::npos : c - from)));
    if (c == std::string::npos) return out;
    from = c + 1;
  }
}

constexpr double kMaxDuration = 3600.0;  // [s]
constexpr double kMinTrainedTicks = 10;  // control ticks the demonstrations span at least

std::string help() {
  using bipose::cli::format;
  using bipose::cli::format_number;
  const bipose::port::SimRunConfig d;
  const double pose[7] = {d.object.p[0], d.object.p[1], d.object.p[2], d.object.q[0],
                          d.object.q[1], d.object.q[2], d.object.q[3]};  // bipose::Quat is w-first
  auto num = [](double v) { return format_number(v); };
  return format("usage: bipose sim MODEL -o LOG.csv [options]\n\n"
                "Closed-loop reproduction in the Simbody plant with the runtime in the loop at 1 kHz\n"
                "(docs/simulation.md). The log's first 22 columns are a demonstration CSV.\n\noptions:\n"
                "  -o LOG.csv            the log (required)\n"
                "  --object-pose px,py,pz,qw,qx,qy,qz\n"
                "                        sweep-area frame in the world [m, unit quaternion], read as a pose in a\n"
                "                        file is; the sweep's start must be within the arms' reach\n"
                "                        (default the nominal area %s)\n"
                "  --perturb SPEC        arm=left|right,t0=S,t1=S,fx=N,fy=N,fz=N,tx=NM,ty=NM,tz=NM\n"
                "                        [,mode=controller|physical]: a force [N] and torque [N m] in the world\n"
                "                        frame over [t0, t1) [s]; keys in any order, each at most once, missing\n"
                "                        ones 0 / right / controller; |force| <= %s N, |torque| <= %s N m per\n"
                "                        component; repeatable (default none)\n"
                "  --order O             product-then-gmr | gmr-then-product (default %s; gmr-then-product\n"
                "                        with --runtime fixed)\n"
                "  --runtime R           double | fixed: the double runtime, or the fixed-point one\n"
                "                        (docs/fixed-point.md: gmr-then-product, fixed gains; default double)\n"
                "  --duration T          simulated time [s], (0, %s) (default %s)\n"
                "  --log-every N         ticks per log row, 1..1000000 (default %d: every 1 ms tick)\n"
                "  --integrator I        rk-merson | semi-explicit-euler2 (default %s)\n"
                "  --gains G             fixed | variable: the model's gains, or stiffness from the attractor's\n"
                "                        covariance (docs/runtime.md \"Variable impedance\"; default fixed)\n"
                "  --k-pos MIN,MAX       variable: translational stiffness range [1/s^2], both arms (default %s,%s)\n"
                "  --k-rot MIN,MAX       variable: rotational stiffness range [1/s^2], both arms (default %s,%s)\n"
                "  --sigma-pos M         variable: deviation at which stiffness reaches MAX [m] (default %s)\n"
                "  --sigma-rot R         variable: the same for rotation [rad] (default %s)\n"
                "  --zeta Z              variable: damping ratio, (0, 100] (default %s)\n"
                "  --rate-fraction F     variable: fraction of the derived stiffness-rate bound, (0, 1] (default %s)\n"
                "  --gain-update U       variable: staged (one part per tick, the firmware's cost) | every-tick\n"
                "                        (every part from the exact covariance at every tick) (default %s)\n"
                "                        (the variable: options need --gains variable)\n"
                "  --arm-points FILE     also write the arms as chains of points per log row (base, link\n"
                "                        frames, end-effector; docs/simulation.md) to FILE (default none)\n"
                "  --quiet               no summary line\n",
                bipose::cli::format_pose(pose).c_str(), num(bipose::sim::kMaxPerturbForce).c_str(),
                num(bipose::sim::kMaxPerturbTorque).c_str(), bipose::order_name(d.order), num(kMaxDuration).c_str(),
                num(d.duration).c_str(), d.log_every,
                d.plant.integrator == bipose::sim::IntegratorKind::runge_kutta_merson ? "rk-merson"
                                                                                       : "semi-explicit-euler2",
                num(d.impedance.pos[0].k_min).c_str(), num(d.impedance.pos[0].k_max).c_str(),
                num(d.impedance.rot[0].k_min).c_str(), num(d.impedance.rot[0].k_max).c_str(),
                num(d.impedance.pos[0].sigma_ref).c_str(), num(d.impedance.rot[0].sigma_ref).c_str(),
                num(d.impedance.zeta).c_str(), num(d.impedance.rate_fraction).c_str(),
                d.impedance.staged ? "staged" : "every-tick");
}

// --perturb SPEC: keys once each, numbers by the one number parser.
bipose::sim::Perturbation parse_perturbation(const std::string& spec) {
  const auto kv = bipose::cli::parse_key_values(
      "--perturb", spec, {"arm", "mode", "t0", "t1", "fx", "fy", "fz", "tx", "ty", "tz"});
  bipose::sim::Perturbation p;
  for (const auto& [k, v] : kv) {
    if (k == "arm") {
      if (v == "left") p.arm = bipose::sim::ArmId::left;
      else if (v == "right") p.arm = bipose::sim::ArmId::right;
      else throw bipose::cli::UsageError("--perturb: arm must be left or right, got '" + v + "'");
      continue;
    }
    if (k == "mode") {
      if (v == "physical") p.mode = bipose::sim::PerturbMode::physical;
      else if (v == "controller") p.mode = bipose::sim::PerturbMode::controller;
      else throw bipose::cli::UsageError("--perturb: mode must be physical or controller, got '" + v + "'");
      continue;
    }
    const double x = bipose::cli::parse_double("--perturb " + k, v);
    if (k == "t0") p.t0 = x;
    else if (k == "t1") p.t1 = x;
    else if (k[0] == 'f') p.force[k[1] - 'x'] = x;
    else p.torque[k[1] - 'x'] = x;
  }
  if (!(p.t1 >= p.t0)) throw bipose::cli::UsageError("--perturb: needs t1 >= t0 ('" + spec + "')");
  return p;
}

// A model whose demonstrations span less than a few control ticks (e.g.
// their times at 1e-9 s steps) asks the plant for accelerations no
// integrator follows; refused before the run. The span is that of the data:
// each state's time mean +- 2 deviations with the regularisation taken out
// (--reg 1e-4 alone widens every state by 0.02 s).
void check_time_scale(const std::string& path, const bipose::train::HostModel& m, double tick) {
  const bipose::train::TPGMM& g = m.gmm;
  double lo = 0, hi = 0;
  for (int k = 0; k < g.K; ++k) {
    const double sd = std::sqrt(std::max(0.0, g.s(0, k)(0, 0) - g.reg));
    const double a = g.m(0, k)[0] - 2 * sd, b = g.m(0, k)[0] + 2 * sd;
    lo = k == 0 ? a : std::min(lo, a);
    hi = k == 0 ? b : std::max(hi, b);
  }
  if (!(hi - lo >= kMinTrainedTicks * tick))
    throw bipose::cli::UsageError(
        path + ": the demonstrations span " + bipose::cli::format_number(hi - lo) + " s of time, less than " +
        std::to_string(int(kMinTrainedTicks)) + " control ticks of " + bipose::cli::format_number(tick) +
        " s: were their times in seconds? (docs/data-formats.md)");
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
  for (const std::string& spec : ap.options("--perturb")) cfg.perturbations.push_back(parse_perturbation(spec));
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
    if (!(cfg.duration > 0 && cfg.duration < kMaxDuration))
      throw UsageError("--duration: " + format_number(cfg.duration) + " is outside (0, " + format_number(kMaxDuration) +
                       ") s");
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
  // The variable-gain policy's parameters act only with it (docs/runtime.md "Variable impedance").
  ap.only_if(cfg.variable_gains,
             {"--k-pos", "--k-rot", "--sigma-pos", "--sigma-rot", "--zeta", "--rate-fraction", "--gain-update"},
             "without --gains variable (they set the variable-gain policy)");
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
  if (const std::string why = bipose::port::sim_config_error(cfg); !why.empty()) throw UsageError(why);
  const std::vector<std::uint8_t> bytes = bipose::train::read_model_bytes(pos[0]);
  const bipose::train::HostModel model = bipose::train::parse_model(pos[0], bytes);
  if (model.info.schema != bipose::Schema::bimanual)
    throw UsageError(pos[0] + ": a generic model (bipose train --generic); bipose sim runs bimanual models only, "
                     "trained from a demonstration directory (bipose train DIR)");
  check_time_scale(pos[0], model, cfg.plant.tick);

  bipose::port::SimRunResult res;
  try {
    res = bipose::port::run_sim_reproduction(bytes.data(), bytes.size(), cfg);
  } catch (const std::exception& e) {
    // Simbody's exceptions are several lines with its source locations.
    throw std::runtime_error("the simulation failed: " + bipose::cli::one_line(e.what()));
  }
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
    std::printf("%s: %.3f s simulated in %.3f s wall (%.2fx real time), %u ticks, %u runtime faults, "
                "%u attractor-limited, %u overruns, max grip error %.2g m%s\n",
                out.c_str(), res.sim_seconds, res.wall_seconds, res.sim_seconds / std::max(res.wall_seconds, 1e-9),
                res.stats.ticks, res.stats.runtime_faults, res.stats.attractor_limited, res.stats.overruns,
                res.max_grip_error,
                res.start_reached ? "" : " (start pose NOT reached exactly)");
  // Not a fault, but the user should know the run outlasted the demonstrations.
  if (res.stats.time_clamped > 0)
    std::fprintf(stderr,
                 "bipose sim: note: %u tick(s) past the model's trained time range: the attractors hold the "
                 "range's end (status time_clamped)\n",
                 res.stats.time_clamped);
  if (res.stats.attractor_limited > 0)
    std::fprintf(stderr,
                 "bipose sim: warning: %u tick(s) where the regressed attractor moved faster than the model's "
                 "attractor guard allows: the command followed the rate-limited step (status attractor_limited)\n",
                 res.stats.attractor_limited);
  return 0;
}

}  // namespace
BIPOSE_SUBCOMMAND(sim_run, "sim", "closed-loop reproduction in the Simbody plant (bipose sim MODEL -o LOG.csv)",
                  run_sim, help);
