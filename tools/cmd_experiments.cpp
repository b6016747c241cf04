// `bipose experiments -o DIR [--results-md PATH] [--seed S] [--states K]`:
// the paper's experiments end to end, in stages (tools/experiments/stages.hpp).
// Each stage is a command a user can run (this binary's demos/train/sim/
// regress/inspect, recorded in results.md); the measurements are computed from
// the files they write (tools/experiments/analysis.hpp) into metrics.json and
// plot/*.csv; the figures are drawn by tools/scripts/plot_experiments.py, which
// only reads those files (numpy/matplotlib) and never calls back; then
// results.md is written. This file parses the options and wires the stages.
#include <chrono>
#include <climits>
#include <cstdio>
#include <filesystem>
#include <string>

#include "bipose/train/files.hpp"
#include "bipose/train/model_io.hpp"
#include "cli.hpp"
#include "experiments/stages.hpp"

namespace fs = std::filesystem;
using namespace bipose::cli::exp;

namespace {

std::string help() {
  return bipose::cli::format(
      "usage: bipose experiments -o DIR [--results-md PATH] [--seed S] [--states K]\n\n"
      "The paper's experiments end to end (demos, training, Simbody reproductions, metrics.json,\n"
      "figures, results.md; docs/results.md). The figures need python3 with numpy and matplotlib.\n\noptions:\n"
      "  -o DIR                output directory (required)\n"
      "  --results-md PATH     where to write results.md (default DIR/results.md)\n"
      "  --seed S              demonstrations' seed, 0..2^63-1 (default 1)\n"
      "  --states K            states of every model (default %d, the paper's)\n",
      kStates);
}

int run_experiments(const bipose::cli::Args& args) {
  bipose::cli::ArgParser ap(args);
  std::string out_arg, results_md, v;
  if (!ap.option("-o", out_arg)) throw bipose::cli::UsageError("usage: bipose experiments -o DIR [--results-md PATH]");
  (void)ap.option("--results-md", results_md);
  std::string seed = "1", states = std::to_string(kStates);
  if (ap.option("--seed", v)) seed = std::to_string(bipose::cli::parse_int("--seed", v, 0, LLONG_MAX));
  if (ap.option("--states", v)) states = std::to_string(bipose::cli::parse_int("--states", v, 1, bipose::train::kHostKMax));
  if (!ap.positionals().empty()) throw bipose::cli::UsageError("unexpected argument");
  const std::string scripts = scripts_dir();  // before the long run

  const auto t_start = std::chrono::steady_clock::now();
  const std::string out = fs::absolute(out_arg).lexically_normal().string();
  // The two folders a run writes afresh: deleted only when an earlier run
  // made them and they hold only what it wrote (its record in DIR); anything
  // else is refused here, before any work.
  const std::string demos_dir = out + "/demos", loo_dir = out + "/demos_loo";
  bipose::train::WrittenRecord written(out + "/.experiments-written", "bipose experiments");
  for (const std::string& d : {demos_dir, loo_dir}) written.check_removable(d);
  fs::create_directories(out);
  for (const std::string& d : {demos_dir, loo_dir}) written.remove(d);
  Runner R(out);
  // Taken before the run writes docs/results.md and its figures.
  const std::string revision = source_revision(out, scripts);

  const Demos demos = make_demos(R, written, demos_dir, seed);
  const Models models = train_models(R, written, out, demos, loo_dir, states);
  Scene scene = make_scene(demos);
  Logs logs;
  reproduce_paper(R, out, models, scene, logs);
  calibrate_impedance(R, out, models, demos, scene);
  reproduce_impedance_and_fixed_point(R, out, models, scene, logs);

  Json M = measure(R, out, models, demos, scene, logs, states);
  write_plot_data(out, demos, scene, logs);
  M["wall_time_s"] = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
  bipose::train::write_file_atomic(out + "/metrics.json", M.dump());
  std::printf("[experiments] metrics -> %s/metrics.json\n", out.c_str());

  const Figures figs = draw_figures(out, scripts);
  const std::string md = write_results(out, results_md, M, scene, revision, figs, R, scripts);
  std::printf("[experiments] results -> %s\n", md.c_str());
  std::printf("[experiments] finished in %.0f s\n",
              std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count());
  for (const char* f : {"/.stage.out", "/.stage.err", "/.plot.out", "/.plot.err"}) fs::remove(out + f);
  return 0;
}

}  // namespace
BIPOSE_SUBCOMMAND(experiments, "experiments", "run the paper's experiments end to end (figures, metrics.json, results.md)",
                  run_experiments, help);
