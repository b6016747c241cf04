// `bipose regress`: open-loop GMR outputs of a model as CSV.
//   bipose regress MODEL --input repro_input.csv --frames repro_frames.csv [--order O] [-o OUT]
//   bipose regress MODEL --poses FILE [--order O] [--raw-quat-norms] [-o OUT]  (bimanual model)
// --raw-quat-norms appends l_att_qnorm_raw, r_att_qnorm_raw: the norm of each
// GMR quaternion block before the normalisation (the paper normalises).
// O: product-then-gmr (default) | gmr-then-product. Without -o the CSV goes to stdout.
#include <cstdio>
#include <string>

#include "bipose/train/bimanual.hpp"
#include "bipose/train/csv.hpp"
#include "bipose/train/files.hpp"
#include "bipose/train/generic.hpp"
#include "bipose/train/model_io.hpp"
#include "bipose/train/reproduce.hpp"
#include "cli.hpp"

namespace {

/// The runtime's attractor guard (runtime/reproducer.hpp, TickSteps::limit)
/// on two consecutive regressions mu (the outputs after t): whether either
/// arm's step is beyond speed dt or rate dt.
struct GuardCheck {
  const bipose::ModelInfo& info;
  bool beyond(double dt, const Eigen::VectorXd& a, const Eigen::VectorXd& b) const {
    using namespace bipose::bimanual;
    if (!(dt >= 0) || a.size() < D - 1 || b.size() < D - 1) return false;
    const int pos[2] = {kLeftPos - 1, kRightPos - 1}, qs[2] = {kLeftQuat - 1, kRightQuat - 1};
    for (int k = 0; k < 2; ++k) {
      const double v = info.max_attractor_speed[k], w = info.max_attractor_rate[k];
      if (v > 0 && (b.segment<3>(pos[k]) - a.segment<3>(pos[k])).norm() > v * dt) return true;
      const bipose::Quat<double> qa = a.segment<4>(qs[k]).normalized(), qb = b.segment<4>(qs[k]).normalized();
      if (w > 0 && bipose::quat_angle(qa, qb) > w * dt) return true;
    }
    return false;
  }
};

using bipose::cli::UsageError;

const char* kUsage =
    "usage: bipose regress MODEL --input repro_input.csv --frames repro_frames.csv [--order O] [-o OUT]\n"
    "       bipose regress MODEL --poses FILE [--order O] [-o OUT]";

std::string help() {
  return std::string(kUsage) +
         "\n\nOpen-loop reproduction of a model as CSV (docs/training.md \"Reproduction\").\n\noptions:\n"
         "  --poses FILE          bimanual model (required for one): a demonstration CSV (t [s], poses [m, unit quaternion])\n"
         "  --input FILE          generic model (required for one): the GMR input per row\n"
         "  --frames FILE         generic model (required for one): the task frames (A, b) per row\n"
         "  --order O             product-then-gmr | gmr-then-product (default product-then-gmr)\n"
         "  --compat pbdlib       product-then-gmr weights from the product's marginal of t, as pbdlib-matlab\n"
         "                        (default none: from each component's own marginal of t)\n"
         "  --raw-quat-norms      bimanual: append the quaternion blocks' norms before normalisation\n"
         "  -o OUT                output CSV (default: stdout)\n";
}

int run_regress(const bipose::cli::Args& args) {
  bipose::cli::ArgParser ap(args);
  std::string out, input, frames, poses;
  const bool have_out = ap.option("-o", out);
  const bool have_in = ap.option("--input", input);
  const bool have_fr = ap.option("--frames", frames);
  const bool have_poses = ap.option("--poses", poses);
  const bool raw_norms = ap.flag("--raw-quat-norms");
  const bipose::ReproductionOrder order = bipose::train::parse_order(ap.option_or("--order", "product-then-gmr"));
  const std::string compat = ap.option_or("--compat", "none");
  if (compat != "none" && compat != "pbdlib") throw UsageError("--compat must be none or pbdlib, got '" + compat + "'");
  const bipose::train::TimeWeights weights =
      compat == "pbdlib" ? bipose::train::TimeWeights::product_marginal : bipose::train::TimeWeights::input_marginal;
  const auto pos = ap.positionals();
  if (pos.size() != 1) throw UsageError(kUsage);
  // pbdlib's weights are those of the product's marginal: no product before
  // GMR, nothing to weigh. A warning, not a refusal: a script runs both
  // orders with the same options (pbdlib's reference does).
  if (const std::string m = ap.no_effect(order == bipose::ReproductionOrder::product_then_gmr || compat == "none",
                                         {"--compat"}, "with --order gmr-then-product (it sets product-then-gmr's "
                                                       "time weights; the output is that of --compat none)");
      !m.empty())
    std::fprintf(stderr, "bipose regress: warning: %s\n", m.c_str());
  bipose::train::OutputFiles outputs;
  if (have_out) {
    outputs.add(out, "-o");
    for (const std::string* in : std::initializer_list<const std::string*>{&pos[0], &input, &frames, &poses})
      if (!in->empty()) outputs.not_input(*in);
  }
  const bipose::train::HostModel m = bipose::train::load_model(pos[0]);
  const bipose::train::TPGMM& g = m.gmm;
  std::string csv;
  // No output row with a NaN or Inf: a model or an input outside what GMR can
  // evaluate in double (e.g. covariances near the floating-point limit) is
  // refused, naming the input row.
  // Inputs outside the trained range are evaluated at its nearest end (as the
  // runtime does); counted and named once on stderr, the output keeps the input.
  std::size_t clamped = 0, rows = 0, guarded = 0;
  std::string first_guarded;
  std::string first_where;
  double first_input = 0;
  auto count = [&](const std::string& where, double first, const bipose::train::Reproduction& rep) {
    ++rows;
    if (rep.input_clamped && clamped++ == 0) {
      first_where = where;
      first_input = first;
    }
  };
  auto row = [&csv](const std::string& where, double first, const Eigen::VectorXd& rest) {
    if (!rest.allFinite())
      throw std::runtime_error(where + "the regression is not finite at input " + bipose::train::format_double(first) +
                               " (the model cannot be evaluated there); nothing written");
    csv += bipose::train::format_double(first);
    for (Eigen::Index i = 0; i < rest.size(); ++i) csv += "," + bipose::train::format_double(rest[i]);
    csv += "\n";
  };
  if (m.info.schema == bipose::Schema::bimanual) {
    if (!have_poses || have_in || have_fr) throw UsageError("a bimanual model takes --poses FILE\n" + std::string(kUsage));
    bipose::train::Warnings warnings;
    const bipose::train::BimanualDemo d = bipose::train::load_bimanual_csv(poses, warnings, 1);
    for (const auto& w : warnings) std::fprintf(stderr, "bipose regress: warning: %s\n", w.c_str());
    csv = "t";
    for (int i = 1; i < g.D; ++i) csv += "," + bipose::train::bimanual_vars()[std::size_t(i)];
    if (raw_norms) csv += ",l_att_qnorm_raw,r_att_qnorm_raw";
    csv += "\n";
    // The runtime's attractor guard on consecutive rows (dt = the rows' t
    // step): rows whose step it would rate-limit (status attractor_limited).
    const GuardCheck guard{m.info};
    Eigen::VectorXd prev_mu;
    for (std::size_t n = 0; n < d.size(); ++n) {
      const std::string where = poses + ":" + std::to_string(d.line[n]) + ": ";
      const bipose::train::Reproduction rep =
          bipose::train::reproduce_bimanual(g, m.info, d.t[n], d.left[n], d.right[n], d.object[n], order, weights);
      count(where, d.t[n], rep);
      if (n > 0 && guard.beyond(d.t[n] - d.t[n - 1], prev_mu, rep.mu) && guarded++ == 0) first_guarded = where;
      prev_mu = rep.mu;
      Eigen::VectorXd mu = rep.mu;
      if (raw_norms) {
        // Same frames, no normalisation of the quaternion blocks.
        const auto tf = bipose::train::bimanual_frames(m.info, d.left[n], d.right[n], d.object[n]);
        const Eigen::VectorXd raw = bipose::train::reproduce(
            g, d.t[n], tf, order, {bipose::bimanual::kLeftQuat, bipose::bimanual::kRightQuat}, weights, false).mu;
        mu.conservativeResize(mu.size() + 2);
        mu[mu.size() - 2] = raw.segment<4>(bipose::bimanual::kLeftQuat - 1).norm();
        mu[mu.size() - 1] = raw.segment<4>(bipose::bimanual::kRightQuat - 1).norm();
      }
      row(where, d.t[n], mu);
    }
  } else {
    if (raw_norms) throw UsageError("--raw-quat-norms is for bimanual models");
    if (!have_in || !have_fr || have_poses)
      throw UsageError("a generic model takes --input FILE --frames FILE\n" + std::string(kUsage));
    std::vector<int> qb;
    for (int q = 0; q < m.info.Q; ++q)
      if (m.info.quat_start[q] > 0) qb.push_back(m.info.quat_start[q]);
    const bipose::train::ReproInput r = bipose::train::load_repro(input, frames, g.D, g.P, qb);
    csv = r.input_name;
    for (int i = 1; i < g.D; ++i) csv += "," + g.vars[std::size_t(i)];
    csv += "\n";
    for (std::size_t n = 0; n < r.input.size(); ++n) {
      const std::string where = input + ":" + std::to_string(r.line[n]) + ": ";
      const bipose::train::Reproduction rep = bipose::train::reproduce(g, r.input[n], r.frames[n], order, qb, weights);
      count(where, r.input[n], rep);
      row(where, r.input[n], rep.mu);
    }
  }
  if (clamped > 0) {
    const bipose::InputRange<double> tr = bipose::train::trained_range(g);
    std::fprintf(stderr,
                 "bipose regress: warning: %zu of %zu row(s) outside the model's trained range of '%s' [%.6g, %.6g] "
                 "(frame 0; first %sinput %.6g): evaluated at the nearest end of the range, as the runtime does "
                 "(status time_clamped)\n",
                 clamped, rows, g.vars.empty() ? "t" : g.vars[0].c_str(), tr.begin, tr.end, first_where.c_str(),
                 first_input);
  }
  if (guarded > 0)
    std::fprintf(stderr,
                 "bipose regress: warning: %zu of %zu row(s) step further from the previous row than the model's "
                 "attractor guard allows (first %s): the runtime would rate-limit them (status attractor_limited); "
                 "the output is the regression itself\n",
                 guarded, rows, first_guarded.c_str());
  if (have_out)
    outputs.commit({csv});
  else
    std::fwrite(csv.data(), 1, csv.size(), stdout);
  return 0;
}
}  // namespace
BIPOSE_SUBCOMMAND(regress, "regress", "open-loop GMR of a model as CSV (--input/--frames or --poses)", run_regress, help);
