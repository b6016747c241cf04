// `bipose train-poses DIR -o MODEL`: a folder of single-arm pose recordings, as
// recorded, -> generic pose model [t, px, py, pz, qw, qx, qy, qz] with task
// frames built from the data (docs/real-data.md, docs/data-formats.md).
#include <cstdio>
#include <string>
#include <vector>

#include "bipose/train/files.hpp"
#include "bipose/train/model_io.hpp"
#include "bipose/train/poses.hpp"
#include "bipose/train/train_model.hpp"
#include "bipose/train/tpgmm.hpp"
#include "cli.hpp"
#include "pose_options.hpp"

namespace {

using bipose::cli::UsageError;

const char* kUsage = "usage: bipose train-poses DIR -o MODEL [options]";

std::string help() {
  return std::string(kUsage) + "\n\n" +
         "Every *.csv in DIR is one demonstration: columns t, px, py, pz (metres) and a unit quaternion\n"
         "(qw, qx, qy, qz in any order), other columns ignored (docs/data-formats.md \"Pose recordings\").\n"
         "Each recording is resampled to one rate and aligned in time; the model is a generic pose model\n"
         "with its quaternion block declared and static task frames at each demonstration's first and/or\n"
         "last pose. The alignment is reported on stderr.\n\noptions:\n"
         "  -o MODEL              output model file (required; written only when training succeeds)\n" +
         bipose::cli::pose_options_help() + "  --quiet               no summary\n";
}

int run_train_poses(const bipose::cli::Args& args) {
  bipose::cli::ArgParser ap(args);
  bipose::train::PoseOptions po;
  bipose::train::EMOptions em;
  bipose::cli::parse_pose_options(ap, po, em);
  const bool quiet = ap.flag("--quiet");
  std::string out;
  if (!ap.option("-o", out)) throw UsageError("missing -o MODEL\n" + std::string(kUsage));
  const std::vector<std::string> pos = ap.positionals();
  if (pos.size() != 1) throw UsageError("expected one folder of recordings\n" + std::string(kUsage));
  if (bipose::train::pose_frame_count(po) == 0) throw UsageError("--frames-from: no frame");
  bipose::train::OutputFiles outputs;
  outputs.add(out, "-o");
  const std::vector<bipose::train::PoseRecording> recs = bipose::train::load_pose_dir(pos[0], po);
  std::vector<const bipose::train::PoseRecording*> all;
  for (const auto& r : recs) {
    outputs.not_input(r.file);
    all.push_back(&r);
  }
  bipose::train::AlignmentReport report;
  const bipose::train::GenericData g = bipose::train::pose_generic_data(all, po, nullptr, &report);
  bipose::train::TrainingSet set;
  set.data = bipose::train::generic_tpdata(g);
  set.info = bipose::train::generic_info(g);
  if (!quiet) std::fprintf(stderr, "bipose train-poses: %zu recordings; %s\n", recs.size(), report.text().c_str());
  bipose::train::TrainOptions topt;
  topt.em = em;
  topt.kmin = topt.kmax = em.K;
  const bipose::train::TrainResult trained = bipose::train::train_set(set, topt);
  const bipose::train::EMResult& r = trained.em;
  const std::vector<std::uint8_t>& bytes = trained.bytes;
  const bipose::train::HostModel written = bipose::train::parse_model(out, bytes);
  if (written.float_status != bipose::Status::ok) bipose::train::warn_float(stderr, "bipose train-poses", out, written);
  if (r.capped) std::fprintf(stderr, "bipose train-poses: warning: EM did not converge within %d iterations\n", r.iterations);
  outputs.commit({std::string(bytes.begin(), bytes.end())});
  if (!quiet)
    std::fprintf(stderr, "bipose train-poses: wrote %s (D = %d, K = %d, P = %d, %d iterations, avg-loglik %.10g)\n",
                 out.c_str(), r.model.D, r.model.K, r.model.P, r.iterations, r.loglik);
  return 0;
}

}  // namespace
BIPOSE_SUBCOMMAND(train_poses, "train-poses", "train a generic pose model from a folder of single-arm recordings",
                  run_train_poses, help);
