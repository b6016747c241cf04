// `bipose view LOG -o VIEW.csv [--object-pose P] [--reference DEMO]`: what a
// figure draws of a pose file (a demonstration or a sim log), computed by the
// experiments' own code (tools/experiments/analysis.hpp, plot_view_csv): each
// pose in the object frame (quaternions on the reference's hemisphere), its
// rotation matrix, its Euler angles in the world and in the object frame
// (unwrapped, on the reference's branch), and the hands' relative orientation.
// Plotting scripts (tools/scripts/plot_demos.py) draw these columns as they are.
// LOG and DEMO are read by the one pose reader (bipose::train::read_columns):
// the rule `bipose train` applies, t from the first row.
#include <cstdio>

#include "bipose/train/csv.hpp"
#include "bipose/train/files.hpp"
#include "cli.hpp"
#include "experiments/analysis.hpp"

namespace {

using namespace bipose::cli::exp;

std::string help() {
  return "usage: bipose view LOG -o VIEW.csv [--object-pose px,py,pz,qw,qx,qy,qz] [--reference DEMO]\n\n"
         "The plotted quantities of a demonstration or sim log, one row per row of LOG: t, then per pose\n"
         "(l, r, and l_att, r_att when present) PRE_obj_p{x,y,z}, PRE_obj_q{w,x,y,z} (object frame),\n"
         "PRE_R{row}{col} (rotation in the world), PRE_euler_{w,o}_{alpha,beta,gamma} (rotations about\n"
         "x3, x2, x1 in the world and in the object frame, unwrapped), o_R{row}{col} (the object frame),\n"
         "rel_euler_* (conj(q_l) q_r).\n\noptions:\n"
         "  -o VIEW.csv           the output (required)\n"
         "  --object-pose POSE    the object frame (default: LOG's o_* columns at its first row)\n"
         "  --reference DEMO      the file whose first row fixes the quaternions' hemisphere and the\n"
         "                        angles' 2 pi branch (default: LOG itself)\n";
}

int run_view(const bipose::cli::Args& args) {
  bipose::cli::ArgParser ap(args);
  std::string out, pose_text, reference;
  if (!ap.option("-o", out)) throw bipose::cli::UsageError("-o VIEW.csv is required");
  const bool have_pose = ap.option("--object-pose", pose_text);
  const bool have_ref = ap.option("--reference", reference);
  const auto pos = ap.positionals();
  if (pos.size() != 1) throw bipose::cli::UsageError("usage: bipose view LOG -o VIEW.csv");
  bipose::train::OutputFiles outputs;
  outputs.add(out, "-o");
  outputs.not_input(pos[0]);
  if (have_ref) outputs.not_input(reference);
  bipose::train::Warnings warnings;
  const Log log = load_log(pos[0], &warnings);
  const Log ref = have_ref ? load_log(reference, &warnings) : Log();
  for (const auto& w : warnings) std::fprintf(stderr, "bipose view: warning: %s\n", w.c_str());
  V3 op;
  Q oq;
  if (have_pose) {
    const auto x = bipose::cli::parse_pose("--object-pose", pose_text);
    op = V3(x[0], x[1], x[2]);
    oq = Q(x[3], x[4], x[5], x[6]);
  } else {
    object_pose(log, op, oq);
  }
  const ViewRefs refs = view_refs(have_ref ? ref : log);
  const std::string csv = plot_view_csv(log, op, oq, refs);
  if (const int line = bipose::train::first_non_finite_line(csv))
    throw std::runtime_error(pos[0] + ": row " + std::to_string(line) + " of the view is not finite");
  outputs.commit({csv});
  return 0;
}

}  // namespace
BIPOSE_SUBCOMMAND(view, "view", "what a figure draws of a pose file (object frame, Euler angles; CSV)", run_view, help);
