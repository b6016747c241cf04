// `bipose inspect MODEL [--json]`: validates a model file and prints it.
#include <cstdio>
#include <string>

#include "bipose/train/model_io.hpp"
#include "cli.hpp"

namespace {
std::string help() {
  return "usage: bipose inspect MODEL [--json]\n\n"
         "Validates a model file with the reader every tool applies (docs/model-format.md) and prints\n"
         "its header, training summary and components.\n\noptions:\n"
         "  --json                the whole model as JSON (non-finite numbers as null; default: a text summary)\n";
}

int run_inspect(const bipose_cli::Args& args) {
  bipose_cli::ArgParser ap(args);
  const bool json = ap.flag("--json");
  const auto pos = ap.positionals();
  if (pos.size() != 1) throw bipose_cli::UsageError("usage: bipose inspect MODEL [--json]");
  const bipose_train::HostModel m = bipose_train::load_model(pos[0]);
  if (m.float_status != bipose::Status::ok) bipose_train::warn_float(stderr, "bipose inspect", pos[0], m);
  const std::string s = json ? bipose_train::model_json(m) : bipose_train::model_summary(m, pos[0]);
  std::fwrite(s.data(), 1, s.size(), stdout);
  return 0;
}
}  // namespace
BIPOSE_SUBCOMMAND(inspect, "inspect", "validate a model file and print it (--json for JSON)", run_inspect, help);
