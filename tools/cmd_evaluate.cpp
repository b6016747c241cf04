// `bipose evaluate DIR`: leave-one-out generalisation of the model
// `bipose train-poses DIR` trains (same options): position and orientation
// RMSE of each held-out demonstration's reproduction, both orders.
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "bipose/core/order.hpp"
#include "bipose/train/csv.hpp"
#include "bipose/train/files.hpp"
#include "bipose/train/poses.hpp"
#include "cli.hpp"
#include "pose_options.hpp"

namespace {

using bipose::cli::UsageError;

const char* kUsage = "usage: bipose evaluate DIR [options]";

std::string help() {
  return std::string(kUsage) + "\n\n" +
         "Leave-one-out over the recordings of DIR (read as bipose train-poses reads them): for each one,\n"
         "a model trained on the others reproduces it on its aligned time axis with its own task frames,\n"
         "in both orders; prints position RMSE (m) and orientation RMSE (degrees) per held-out\n"
         "demonstration and their means (docs/real-data.md).\n\noptions:\n" +
         bipose::cli::pose_options_help() +
         "  --held-out aligned|linear  the held-out recording's times: aligned to the training set as a\n"
         "                        training recording would be (dtw, phase: by its own poses / labels), or\n"
         "                        linear = scaled onto the aligned duration (default aligned)\n"
         "  --json                one JSON object instead of the table\n"
         "  --reproductions DIR   also write, for each held-out recording, DIR/<its file name>: t, the\n"
         "                        recording and its reproduction in both orders, the poses the RMSEs\n"
         "                        compare (columns: docs/real-data.md; default: none)\n";
}

std::string json_string(const std::string& s) {
  std::string o = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\')
      o += std::string("\\") + c;
    else if (static_cast<unsigned char>(c) < 0x20 || static_cast<unsigned char>(c) > 0x7e)
      o += bipose::cli::format("\\u%04x", unsigned(static_cast<unsigned char>(c)));
    else
      o += c;
  }
  return o + "\"";
}

int run_evaluate(const bipose::cli::Args& args) {
  bipose::cli::ArgParser ap(args);
  bipose::train::PoseOptions po;
  bipose::train::EMOptions em;
  bipose::cli::parse_pose_options(ap, po, em);
  const bool json = ap.flag("--json");
  std::string rep_dir;
  const bool reps = ap.option("--reproductions", rep_dir);
  const std::string held = ap.option_or("--held-out", "aligned");
  if (held != "aligned" && held != "linear")
    throw UsageError("--held-out must be aligned or linear, got '" + held + "'");
  const bipose::train::HeldOutTiming timing =
      held == "aligned" ? bipose::train::HeldOutTiming::aligned : bipose::train::HeldOutTiming::linear;
  const std::vector<std::string> pos = ap.positionals();
  if (pos.size() != 1) throw UsageError("expected one folder of recordings\n" + std::string(kUsage));
  if (bipose::train::pose_frame_count(po) == 0) throw UsageError("--frames-from: no frame");
  const std::vector<bipose::train::PoseRecording> recs = bipose::train::load_pose_dir(pos[0], po);
  if (recs.size() < 3) throw UsageError(pos[0] + ": leave-one-out needs at least 3 recordings, got " + std::to_string(recs.size()));
  // Every reproduction file is checked before the work and written together after it; the
  // folder (and missing parents) is removed again when the command fails.
  std::unique_ptr<bipose::train::NewDirectories> folder;
  bipose::train::OutputFiles outputs;
  std::vector<std::string> rep_paths;
  if (reps) {
    folder = std::make_unique<bipose::train::NewDirectories>(rep_dir, "--reproductions");
    for (const auto& rec : recs) {
      rep_paths.push_back(rep_dir + "/" + rec.file.substr(rec.file.find_last_of('/') + 1));
      outputs.add(rep_paths.back(), "--reproductions");
      outputs.not_input(rec.file);
    }
  }
  const bipose::train::LooResult r = bipose::train::evaluate_loo(recs, po, em, timing);
  if (reps) {
    std::vector<std::string> contents;
    for (std::size_t i = 0; i < r.rows.size(); ++i) {
      contents.push_back(bipose::train::loo_csv(r.rows[i]));
      if (const int line = bipose::train::first_non_finite_line(contents.back()))
        throw std::runtime_error(rep_paths[i] + ": row " + std::to_string(line) + " of the reproductions is not finite");
    }
    outputs.commit(contents);
    folder->keep();
  }
  const char* o0 = bipose::order_name(bipose::ReproductionOrder::product_then_gmr);
  const char* o1 = bipose::order_name(bipose::ReproductionOrder::gmr_then_product);
  if (json) {
    std::string s = "{\"K\": " + std::to_string(em.K) + ", \"align\": \"" + bipose::train::align_name(po.align) +
                    "\", \"held_out_times\": \"" + held + "\", \"orders\": [\"" + o0 + "\", \"" + o1 + "\"], \"held_out\": [";
    for (std::size_t i = 0; i < r.rows.size(); ++i) {
      const auto& row = r.rows[i];
      s += std::string(i ? ", " : "") + "{\"file\": " + json_string(row.file) + ", \"samples\": " +
           std::to_string(row.samples) + ", \"pos_rmse_m\": [" + bipose::train::format_double(row.pos_rmse[0]) + ", " +
           bipose::train::format_double(row.pos_rmse[1]) + "], \"ori_rmse_deg\": [" +
           bipose::train::format_double(row.ori_rmse_deg[0]) + ", " + bipose::train::format_double(row.ori_rmse_deg[1]) +
           "]" + (reps ? ", \"reproductions\": " + json_string(rep_paths[i]) : std::string()) + "}";
    }
    s += "], \"mean\": {\"pos_rmse_m\": [" + bipose::train::format_double(r.mean_pos[0]) + ", " +
         bipose::train::format_double(r.mean_pos[1]) + "], \"ori_rmse_deg\": [" +
         bipose::train::format_double(r.mean_ori[0]) + ", " + bipose::train::format_double(r.mean_ori[1]) + "]}}\n";
    std::fputs(s.c_str(), stdout);
    return 0;
  }
  std::printf("leave-one-out, K = %d, alignment %s, held-out times %s; position RMSE (m), orientation RMSE (deg)\n",
              em.K, bipose::train::align_name(po.align), held.c_str());
  std::printf("%-28s %7s  %-24s %-24s\n", "held out", "samples", o0, o1);
  std::printf("%-28s %7s  %11s %12s %11s %12s\n", "", "", "pos", "ori", "pos", "ori");
  for (const auto& row : r.rows) {
    std::string name = row.file.substr(row.file.find_last_of('/') + 1);
    std::printf("%-28s %7d  %11.4f %12.2f %11.4f %12.2f\n", name.c_str(), row.samples, row.pos_rmse[0],
                row.ori_rmse_deg[0], row.pos_rmse[1], row.ori_rmse_deg[1]);
  }
  std::printf("%-28s %7s  %11.4f %12.2f %11.4f %12.2f\n", "mean", "", r.mean_pos[0], r.mean_ori[0], r.mean_pos[1],
              r.mean_ori[1]);
  return 0;
}

}  // namespace
BIPOSE_SUBCOMMAND(evaluate, "evaluate", "leave-one-out position and orientation error of pose recordings", run_evaluate,
                  help);
