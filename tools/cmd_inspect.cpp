// `bipose inspect MODEL [--json]`: validates a model file and prints it.
// `bipose inspect MODEL --frame-relevance json|csv [--step DT]`: each frame's
// weight for each output block over time (bipose/train/relevance.hpp).
// `bipose inspect MODEL --gain-profile csv [--step DT]`: the variable-impedance
// policy's stiffness eigenvalues over the trained time range (bipose/train/gain_profile.hpp).
#include <cstdio>
#include <stdexcept>
#include <string>

#include "bipose/train/csv.hpp"
#include "bipose/train/gain_profile.hpp"
#include "bipose/train/model_io.hpp"
#include "bipose/train/relevance.hpp"
#include "cli.hpp"

namespace {
namespace tr = bipose::train;

std::string help() {
  return bipose::cli::format(
      "usage: bipose inspect MODEL [--json | --frame-relevance json|csv [--step DT] | --gain-profile csv [--step DT]]\n\n"
      "Validates a model file with the reader every tool applies (docs/model-format.md) and prints\n"
      "its header, training summary and components.\n\noptions:\n"
      "  --json                the whole model as JSON (non-finite numbers as null; default: a text summary)\n"
      "  --frame-relevance F   json | csv: each frame's weight for each output block over the trained time\n"
      "                        range (docs/training.md \"Frame relevance\"; default: off)\n"
      "  --gain-profile csv    stiffness eigenvalues [1/s^2] of the variable-gain policy (default parameters,\n"
      "                        product-then-gmr) per arm over the trained time range, open loop: each arm at\n"
      "                        its previous attractor, object frame at the origin (docs/runtime.md\n"
      "                        \"Variable impedance\"; default: off)\n"
      "  --step DT             time step of --frame-relevance / --gain-profile [s], [%g, %g] (default %g);\n"
      "                        for --gain-profile at most the policy's longest period, 1 s (runtime/impedance.hpp)\n\n"
      "Rows of --frame-relevance / --gain-profile: the multiples of DT inside the trained range of the\n"
      "input (frame 0's marginal, the range the runtime clamps to; its centre alone when DT is wider), at\n"
      "most %zu; a DT that would give more is widened to the range / %zu, with a warning on stderr.\n",
      tr::kMinProfileStep, tr::kMaxProfileStep, tr::kDefaultProfileStep, tr::kMaxProfileRows, tr::kMaxProfileRows - 1);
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
  double step = tr::kDefaultProfileStep;
  if (ap.option("--step", v)) {
    step = bipose::cli::parse_double("--step", v);
    if (!(step >= tr::kMinProfileStep && step <= tr::kMaxProfileStep))
      throw bipose::cli::UsageError("--step must be in [" + tr::format_g6(tr::kMinProfileStep) + ", " +
                                    tr::format_g6(tr::kMaxProfileStep) + "] s, got " + v);
  }
  const auto pos = ap.positionals();
  if (pos.size() != 1)
    throw bipose::cli::UsageError(
        "usage: bipose inspect MODEL [--json | --frame-relevance json|csv [--step DT] | --gain-profile csv [--step DT]]");
  if (want_relevance && relevance != "json" && relevance != "csv")
    throw bipose::cli::UsageError("--frame-relevance must be json or csv, got " + relevance);
  if (want_relevance && json) throw bipose::cli::UsageError("--json and --frame-relevance exclude each other");
  const bipose::train::HostModel m = bipose::train::load_model(pos[0]);
  if (m.float_status != bipose::Status::ok) bipose::train::warn_float(stderr, "bipose inspect", pos[0], m);
  std::string s;
  if (want_profile || want_relevance) {
    const tr::ProfileTimes times = tr::profile_times(m.gmm, step);
    if (times.widened)
      std::fprintf(stderr,
                   "bipose inspect: warning: --step %g s would give more than %zu rows over the trained range [%g, %g] "
                   "of '%s'; step widened to %g s\n",
                   step, tr::kMaxProfileRows, times.begin, times.end, m.gmm.vars[0].c_str(), times.step);
    if (want_profile) {
      s = tr::gain_profile_csv(tr::gain_profile(tr::read_model_bytes(pos[0]), pos[0], times));
    } else {
      const auto r = tr::frame_relevance(m.gmm, m.info, times.t);
      s = relevance == "json" ? tr::relevance_json(r) : tr::relevance_csv(r);
    }
  } else {
    s = json ? tr::model_json(m) : tr::model_summary(m, pos[0]);
  }
  std::fwrite(s.data(), 1, s.size(), stdout);
  return 0;
}
}  // namespace
BIPOSE_SUBCOMMAND(inspect, "inspect", "validate a model file and print it (--json; --frame-relevance json|csv; --gain-profile csv)", run_inspect, help);
