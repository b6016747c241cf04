// `bipose inspect MODEL [--json]`: validates a model file and prints it.
// `bipose inspect MODEL --frame-relevance json|csv [--step DT]`: each frame's
// weight for each output block over time (bipose/train/relevance.hpp).
// `bipose inspect MODEL --gain-profile csv [--step DT]`: the variable-impedance
// policy's stiffness eigenvalues over the trained time range (impedance.hpp).
#include <cstdio>
#include <memory>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "bipose/core/columns.hpp"
#include "bipose/port/start_pose.hpp"
#include "bipose/runtime/impedance.hpp"

#include "bipose/train/model_io.hpp"
#include "bipose/train/relevance.hpp"
#include "cli.hpp"

namespace {
constexpr double kDefaultStep = bipose::train::kDefaultProfileStep;

std::string help() {
  return bipose::cli::format(
      "usage: bipose inspect MODEL [--json | --frame-relevance json|csv [--step DT]]\n\n"
      "Validates a model file with the reader every tool applies (docs/model-format.md) and prints\n"
      "its header, training summary and components.\n\noptions:\n"
      "  --json                the whole model as JSON (non-finite numbers as null; default: a text summary)\n"
      "  --frame-relevance F   json | csv: each frame's weight for each output block over the trained time\n"
      "                        range (docs/training.md \"Frame relevance\"; default: off)\n"
      "  --gain-profile csv    stiffness eigenvalues [1/s^2] of the variable-gain policy (default parameters,\n"
      "                        product-then-gmr) per arm over the trained time range, open loop: each arm at\n"
      "                        its previous attractor, object frame at the origin (docs/runtime.md\n"
      "                        \"Variable impedance\"; default: off)\n"
      "  --step DT             time step of --frame-relevance / --gain-profile [s], [0.001, 10] (default %g)\n",
      kDefaultStep);
}

// Open loop: the eigenvalues do not depend on where the whole scene is (the
// attractors and their covariances move with it), so the object sits at the origin.
std::string gain_profile(const std::string& path, const std::vector<double>& times, double step) {
  const std::vector<std::uint8_t> bytes = bipose::train::read_model_bytes(path);
  constexpr int kFrames = 2;  // a bimanual model's frames: partner and object
  auto rt = std::make_unique<bipose::ImpedanceReproducer<double, bipose::train::kHostKMax, kFrames>>();
  if (rt->load(bytes.data(), bytes.size()) != bipose::Status::ok)
    throw std::runtime_error(path + ": the runtime refuses the model (capacities K <= " +
                             std::to_string(bipose::train::kHostKMax) + ", P <= " + std::to_string(kFrames) +
                             ", bimanual)");
  bipose::ImpedanceConfig<double> cfg;
  cfg.period = step;
  cfg.staged = false;  // every part at every step: the profile at the steps asked for, not staggered
  (void)rt->configure(cfg);
  // The start: each arm at its own attractor at t = 0 (the times start at 0).
  bipose::TickInput<double> in;
  bipose::Pose<double> l, r;
  (void)bipose::port::start_attractors(*rt, in.object, l, r, 20);
  in.left.p = l.p;
  in.left.q = l.q;
  in.right.p = r.p;
  in.right.q = r.q;
  bipose::TickOutput<double> out;
  rt->set_variable(true);
  std::ostringstream head;
  head << "t";
  bipose::columns::put(head, bipose::columns::kStiffness, 0, true);
  std::string s = head.str() + "\n";
  char buf[64];
  for (double t : times) {
    in.t = t;
    rt->tick(in, out);
    std::snprintf(buf, sizeof buf, "%.6g", t);
    s += buf;
    for (int a = 0; a < 2; ++a)
      for (int p = 0; p < 2; ++p)
        for (int k = 0; k < 3; ++k) {
          std::snprintf(buf, sizeof buf, ",%.6g", rt->impedance().part[a][p].k[k]);
          s += buf;
        }
    s += std::string(",") + bipose::gain_source_name(rt->gain_source()) + "\n";
    in.left.p = out.left.attractor_p;
    in.left.q = out.left.attractor_q;
    in.right.p = out.right.attractor_p;
    in.right.q = out.right.attractor_q;
  }
  return s;
}

int run_inspect(const bipose::cli::Args& args) {
  bipose::cli::ArgParser ap(args);
  const bool json = ap.flag("--json");
  std::string relevance, v;
  const bool want_relevance = ap.option("--frame-relevance", relevance);
  std::string profile;
  const bool want_profile = ap.option("--gain-profile", profile);
  if (want_profile && profile != "csv") throw bipose::cli::UsageError("--gain-profile must be csv, got " + profile);
  if (want_profile && (json || want_relevance))
    throw bipose::cli::UsageError("--gain-profile excludes --json and --frame-relevance");
  double step = kDefaultStep;
  if (ap.option("--step", v)) {
    step = bipose::cli::parse_double("--step", v);
    if (!(step >= 1e-3 && step <= 10)) throw bipose::cli::UsageError("--step must be in [0.001, 10] s, got " + v);
  }
  const auto pos = ap.positionals();
  if (pos.size() != 1)
    throw bipose::cli::UsageError("usage: bipose inspect MODEL [--json | --frame-relevance json|csv [--step DT]]");
  if (want_relevance && relevance != "json" && relevance != "csv")
    throw bipose::cli::UsageError("--frame-relevance must be json or csv, got " + relevance);
  if (want_relevance && json) throw bipose::cli::UsageError("--json and --frame-relevance exclude each other");
  const bipose::train::HostModel m = bipose::train::load_model(pos[0]);
  if (m.float_status != bipose::Status::ok) bipose::train::warn_float(stderr, "bipose inspect", pos[0], m);
  std::string s;
  if (want_profile) {
    s = gain_profile(pos[0], bipose::train::relevance_times(m.gmm, step), step);
  } else if (want_relevance) {
    const auto r = bipose::train::frame_relevance(m.gmm, m.info, bipose::train::relevance_times(m.gmm, step));
    s = relevance == "json" ? bipose::train::relevance_json(r) : bipose::train::relevance_csv(r);
  } else {
    s = json ? bipose::train::model_json(m) : bipose::train::model_summary(m, pos[0]);
  }
  std::fwrite(s.data(), 1, s.size(), stdout);
  return 0;
}
}  // namespace
BIPOSE_SUBCOMMAND(inspect, "inspect", "validate a model file and print it (--json; --frame-relevance json|csv; --gain-profile csv)", run_inspect, help);
