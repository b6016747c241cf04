// The stages of `bipose experiments`, one function each, in the order the
// command (cmd_experiments.cpp) wires them: demonstrations, training, the
// reproductions, metrics.json, plot data, figures, results.md. Each stage that
// runs this binary's own subcommands does so through a Runner, which records
// the command lines results.md lists (a user can rerun any of them).
#pragma once

#include <map>
#include <string>
#include <utility>
#include <vector>

#include "bipose/core/order.hpp"
#include "bipose/train/files.hpp"
#include "bipose/train/model_io.hpp"
#include "experiments/analysis.hpp"
#include "experiments/json.hpp"

namespace bipose::cli::exp {

// Perturbation (experiment 2): right end-effector, force along -x2, torque
// about x3, through the controller onto the arm's virtual unit mass / inertia
// (docs/simulation.md), in separate windows so the following (force) and the
// relative-orientation keeping (torque) are measured apart.
constexpr double kPerturbForceN = 10.0;
constexpr double kPerturbTorqueNm = 40.0;
// Variable impedance: the push on the right arm in each phase and its length.
constexpr double kViPushN = kPerturbForceN;
constexpr double kViPushS = 0.5;
// The frame relevance "at the marks" is averaged over the first and last
// kMarkWindowS seconds, where every demonstration is at the same place.
constexpr double kMarkWindowS = 0.3;
// States of every model: the paper's K.
constexpr int kStates = 10;
// The headline order: the paper's.
constexpr bipose::ReproductionOrder kMainOrder = bipose::ReproductionOrder::product_then_gmr;

/// The folder of plot_experiments.py (the build's scripts, else the install prefix's).
std::string scripts_dir();
/// A file of this run (a stage's captured output, figures.tsv, the notes) as
/// text, through the tools' bounded reader.
std::string read_text(const std::string& path);
/// Runs `argv` with stdout and stderr into files; the exit status (-1 when it could not start).
int spawn(const std::vector<std::string>& argv, const std::string& out_path, const std::string& err_path);

/// Runs the stages (this binary's subcommands), recording each command line
/// (paths relative to the working directory) and the runs that failed.
class Runner {
 public:
  explicit Runner(std::string out);
  /// stdout into `stdout_to` (or discarded); false when the run failed and allow_failure.
  bool run(const std::vector<std::string>& args, const std::string& what, bool allow_failure = false,
           const std::string& stdout_to = "");
  std::vector<std::string> commands;
  std::vector<std::pair<std::string, std::string>> failures;

 private:
  std::string bipose_, out_;
};

/// "`rev`" of the checkout holding `scripts`, with " (with uncommitted
/// changes)" when the tracked files differ from it; "`unknown`" outside git.
std::string source_revision(const std::string& out, const std::string& scripts);

/// Stage 1: `bipose demos` into demos_dir (recorded in `written`), read back.
struct Demos {
  std::string dir;
  std::vector<std::string> files;
  std::vector<Log> logs;
};
Demos make_demos(Runner& R, bipose::train::WrittenRecord& written, const std::string& demos_dir,
                 const std::string& seed);

/// Stage 2: the models "P2", "P1" and "loo" (P = 2 on all but the last
/// demonstration, copied into loo_dir) -> their files in `out`.
using Models = std::map<std::string, std::string>;
Models train_models(Runner& R, bipose::train::WrittenRecord& written, const std::string& out, const Demos& demos,
                    const std::string& loo_dir, const std::string& states);

/// Where the reproductions run: the areas, the perturbation windows and their
/// --perturb specs, and (calibrate_impedance) the variable-impedance phases.
struct Scene {
  V3 op0, oph, opx;  // nominal area (demonstration 0), held-out demonstration's, extrapolation
  Q oq0, oqh, oqx;
  double t_end = 0;                  // demonstration 0's duration
  double t0p = 0, t1p = 0, t0r = 0, t1r = 0;  // force and torque windows
  std::string pert, pert_rot;        // their --perturb specs
  // Variable impedance: the right hand's spread over the demonstrations, the
  // push windows of largest and smallest spread, the calibrated sigma.
  DemoSpread right;
  std::vector<double> spread;
  std::pair<std::string, std::pair<double, double>> phases[2];
  double sigma = 0, kp_fixed = 0;
  bipose::train::HostModel hm;  // the P = 2 model, as every tool reads it
};
Scene make_scene(const Demos& demos);

/// The closed-loop runs by name (a failed run is absent).
using Logs = std::map<std::string, Log>;
/// Stage 3: nominal (both orders, and the leave-one-out model), perturbation, extrapolation.
void reproduce_paper(Runner& R, const std::string& out, const Models& models, const Scene& sc, Logs& logs);
/// Stage 4: the variable-impedance phases and the reference deviation that
/// makes the right arm's median stiffness its fixed gain (`bipose inspect --gain-profile`).
void calibrate_impedance(Runner& R, const std::string& out, const Models& models, const Demos& demos, Scene& sc);
/// Stage 5: variable impedance (beyond the paper) and the fixed-point runtime in the loop.
void reproduce_impedance_and_fixed_point(Runner& R, const std::string& out, const Models& models, const Scene& sc,
                                         Logs& logs);

/// Stage 6: metrics.json's content (with the goals; not the wall time).
Json measure(Runner& R, const std::string& out, const Models& models, const Demos& demos, const Scene& sc,
             const Logs& logs, const std::string& states);

/// Stage 7: plot/*.csv, every quantity a figure draws that is not a column of a log.
void write_plot_data(const std::string& out, const Demos& demos, const Scene& sc, const Logs& logs);

/// Stage 8: plot_experiments.py draws the figures; (file, caption) of each.
using Figures = std::vector<std::pair<std::string, std::string>>;
Figures draw_figures(const std::string& out, const std::string& scripts);

/// Stage 9: results.md at results_md (default out/results.md; its figures
/// copied beside it when elsewhere); returns its path.
std::string write_results(const std::string& out, const std::string& results_md, const Json& M, const Scene& sc,
                          const std::string& revision, const Figures& figs, const Runner& R,
                          const std::string& scripts);

}  // namespace bipose::cli::exp
