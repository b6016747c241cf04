// `bipose score LOG --demos DIR [--object-pose px,py,pz,qw,qx,qy,qz]`: how a
// reproduction (a sim log, or any file with the demonstration columns) tracks
// the demonstrations in DIR, in the object frame: per hand the RMS distance and
// angle to the demonstrations' mean, the share of time inside their +-2 sigma
// envelope, how much of the task the log covers, and whether the nominal goal
// of docs/results.md is met (never on a log that does not cover the task).
// Every file is read by the one pose reader (bipose::train::read_columns), the
// demonstrations as `bipose train` reads them. JSON on stdout; exit 0 whether
// or not the goal is met (the "met" fields say).
#include <algorithm>
#include <cstdio>
#include <filesystem>

#include "bipose/train/bimanual.hpp"
#include "cli.hpp"
#include "experiments/analysis.hpp"

namespace {

using namespace bipose::cli::exp;

std::string help() {
  return bipose::cli::format(
      "usage: bipose score LOG --demos DIR [--object-pose px,py,pz,qw,qx,qy,qz]\n\n"
      "How the reproduction LOG tracks the demonstrations DIR/*.csv in the object frame (JSON):\n"
      "per hand the RMS distance and angle to the demonstrations' mean, the share of time in their\n"
      "+-2 sigma envelope, the share of the demonstrations' duration the log spans (coverage;\n"
      "covers_task: it starts and ends within one sampling step of them), and the nominal goal\n"
      "(<= %g m, <= %g deg, on a log that covers the task; docs/results.md).\n\noptions:\n"
      "  --demos DIR           the demonstrations (required)\n"
      "  --object-pose POSE    the object frame of LOG (default: the first demonstration's)\n",
      kNominalPosRmseMaxM, kNominalAngMaxDeg);
}

int run_score(const bipose::cli::Args& args) {
  bipose::cli::ArgParser ap(args);
  std::string dir, pose_text;
  if (!ap.option("--demos", dir)) throw bipose::cli::UsageError("--demos DIR is required");
  const bool have_pose = ap.option("--object-pose", pose_text);
  const auto pos = ap.positionals();
  if (pos.size() != 1) throw bipose::cli::UsageError("usage: bipose score LOG --demos DIR [--object-pose POSE]");
  bipose::train::Warnings warnings;
  std::vector<Log> demos;
  for (const std::string& f : bipose::train::demonstration_files(dir))
    demos.push_back(load_log(f, &warnings, bipose::train::kMinDemoRows));
  V3 op;
  Q oq;
  object_pose(demos[0], op, oq);
  if (have_pose) {
    const auto x = bipose::cli::parse_pose("--object-pose", pose_text);
    op = V3(x[0], x[1], x[2]);
    oq = Q(x[3], x[4], x[5], x[6]);
  }
  const Log log = load_log(pos[0], &warnings);
  for (const auto& w : warnings) std::fprintf(stderr, "bipose score: warning: %s\n", w.c_str());
  Json s = spread_metrics(log, op, oq, demos);
  for (const std::string hand : {"left", "right"}) {
    const double* p = s.number_at(hand + "_to_mean_rmse_m");
    const double* a = s.number_at(hand + "_to_mean_ang_deg");
    s[hand + "_nominal_goal_met"] = Json::boolean(covers_task(s) && p != nullptr && a != nullptr &&
                                                  *p <= kNominalPosRmseMaxM && *a <= kNominalAngMaxDeg);
  }
  s["nominal_goal"]["pos_rmse_max_m"] = kNominalPosRmseMaxM;
  s["nominal_goal"]["ang_max_deg"] = kNominalAngMaxDeg;
  const std::string text = s.dump();
  std::fwrite(text.data(), 1, text.size(), stdout);
  return 0;
}

}  // namespace
BIPOSE_SUBCOMMAND(score, "score", "how a reproduction tracks the demonstrations (object frame, JSON)", run_score, help);
