// `bipose inspect MODEL [--json]`: validates a model file and prints it.
// `bipose inspect MODEL --frame-relevance json|csv [--step DT]`: each frame's
// weight for each output block over time (bipose/train/relevance.hpp).
#include <cstdio>
#include <string>

#include "bipose/train/model_io.hpp"
#include "bipose/train/relevance.hpp"
#include "cli.hpp"

namespace {
constexpr double kDefaultStep = 0.05;  // [s]

std::string help() {
  return bipose_cli::format(
      "usage: bipose inspect MODEL [--json | --frame-relevance json|csv [--step DT]]\n\n"
      "Validates a model file with the reader every tool applies (docs/model-format.md) and prints\n"
      "its header, training summary and components.\n\noptions:\n"
      "  --json                the whole model as JSON (non-finite numbers as null; default: a text summary)\n"
      "  --frame-relevance F   json | csv: each frame's weight for each output block over the trained time\n"
      "                        range (docs/training.md \"Frame relevance\"; default: off)\n"
      "  --step DT             its time step [s], [0.001, 10] (default %g)\n",
      kDefaultStep);
}

int run_inspect(const bipose_cli::Args& args) {
  bipose_cli::ArgParser ap(args);
  const bool json = ap.flag("--json");
  std::string relevance, v;
  const bool want_relevance = ap.option("--frame-relevance", relevance);
  double step = kDefaultStep;
  if (ap.option("--step", v)) {
    step = bipose_cli::parse_double("--step", v);
    if (!(step >= 1e-3 && step <= 10)) throw bipose_cli::UsageError("--step must be in [0.001, 10] s, got " + v);
  }
  const auto pos = ap.positionals();
  if (pos.size() != 1)
    throw bipose_cli::UsageError("usage: bipose inspect MODEL [--json | --frame-relevance json|csv [--step DT]]");
  if (want_relevance && relevance != "json" && relevance != "csv")
    throw bipose_cli::UsageError("--frame-relevance must be json or csv, got " + relevance);
  if (want_relevance && json) throw bipose_cli::UsageError("--json and --frame-relevance exclude each other");
  const bipose_train::HostModel m = bipose_train::load_model(pos[0]);
  if (m.float_status != bipose::Status::ok) bipose_train::warn_float(stderr, "bipose inspect", pos[0], m);
  std::string s;
  if (want_relevance) {
    const auto r = bipose_train::frame_relevance(m.gmm, m.info, bipose_train::relevance_times(m.gmm, step));
    s = relevance == "json" ? bipose_train::relevance_json(r) : bipose_train::relevance_csv(r);
  } else {
    s = json ? bipose_train::model_json(m) : bipose_train::model_summary(m, pos[0]);
  }
  std::fwrite(s.data(), 1, s.size(), stdout);
  return 0;
}
}  // namespace
BIPOSE_SUBCOMMAND(inspect, "inspect", "validate a model file and print it (--json; --frame-relevance json|csv)", run_inspect, help);
