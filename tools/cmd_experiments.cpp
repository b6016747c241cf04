// `bipose experiments -o DIR [--results-md PATH] [--seed S] [--states K]`:
// the paper's experiments end to end. The orchestration, metrics and figures
// live in tools/scripts/experiments.py (numpy/matplotlib), which drives this
// very binary's demos/train/sim subcommands, so every number comes from the
// same code paths a user runs.
#include <unistd.h>

#include <climits>
#include <cstdlib>
#include <string>

#include "bipose/train/model_io.hpp"
#include "cli.hpp"

#ifndef BIPOSE_SCRIPTS_DIR
#define BIPOSE_SCRIPTS_DIR ""
#endif

namespace {

std::string self_path() {
  char buf[PATH_MAX];
  const ssize_t n = ::readlink("/proc/self/exe", buf, sizeof buf - 1);
  if (n <= 0) throw std::runtime_error("cannot locate the bipose executable (/proc/self/exe)");
  return std::string(buf, static_cast<std::size_t>(n));
}

std::string find_script() {
  const std::string exe = self_path();
  const std::string dir = exe.substr(0, exe.find_last_of('/'));
  for (const std::string& cand : {std::string(BIPOSE_SCRIPTS_DIR) + "/experiments.py",
                                  dir + "/../share/bipose/scripts/experiments.py"})
    if (!cand.empty() && ::access(cand.c_str(), R_OK) == 0) return cand;
  throw std::runtime_error("experiments.py not found (looked in " + std::string(BIPOSE_SCRIPTS_DIR) +
                           " and the install prefix)");
}

std::string quote(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

std::string help() {
  return "usage: bipose experiments -o DIR [--results-md PATH] [--seed S] [--states K]\n\n"
         "The paper's experiments end to end (demos, training, Simbody reproductions, metrics.json,\n"
         "figures, results.md; docs/results.md). Needs python3 with numpy and matplotlib.\n\noptions:\n"
         "  -o DIR                output directory (required)\n"
         "  --results-md PATH     where to write results.md (default DIR/results.md)\n"
         "  --seed S              demonstrations' seed, 0..2^63-1 (default 1)\n"
         "  --states K            states of every model (default 10, the paper's)\n";
}

int run_experiments(const bipose::cli::Args& args) {
  bipose::cli::ArgParser ap(args);
  std::string out;
  if (!ap.option("-o", out)) throw bipose::cli::UsageError("usage: bipose experiments -o DIR [--results-md PATH]");
  // Debian's interpreter, where python3-numpy/matplotlib are installed (a
  // PATH python3, e.g. pyenv's, may lack them).
  const std::string python = ::access("/usr/bin/python3", X_OK) == 0 ? "/usr/bin/python3" : "python3";
  std::string cmd = python + " " + quote(find_script()) + " --bipose " + quote(self_path()) + " -o " + quote(out);
  std::string v;
  if (ap.option("--results-md", v)) cmd += " --results-md " + quote(v);
  // Checked here with the same parser as demos/train, before the long run.
  if (ap.option("--seed", v)) cmd += " --seed " + std::to_string(bipose::cli::parse_int("--seed", v, 0, LLONG_MAX));
  if (ap.option("--states", v))
    cmd += " --states " + std::to_string(bipose::cli::parse_int("--states", v, 1, bipose::train::kHostKMax));
  if (!ap.positionals().empty()) throw bipose::cli::UsageError("unexpected argument");
  const int rc = std::system(cmd.c_str());
  return rc == 0 ? 0 : 1;
}

}  // namespace
BIPOSE_SUBCOMMAND(experiments, "experiments", "run the paper's experiments end to end (figures, metrics.json, results.md)",
                  run_experiments, help);
