// `bipose train`: demonstrations -> TP-GMM model file (docs/training.md).
//   bipose train DIR -o MODEL [options]                       bimanual CSV directory
//   bipose train --generic samples.csv frames.csv -o MODEL    any D, P
#include <cmath>
#include <cstdio>
#include <deque>
#include <string>
#include <vector>

#include "bipose/train/bimanual.hpp"
#include "bipose/train/files.hpp"
#include "bipose/train/model_io.hpp"
#include "bipose/train/tpgmm.hpp"
#include "bipose/train/train_model.hpp"
#include "cli.hpp"

namespace {

using bipose::cli::UsageError;

const char* kUsage =
    "usage: bipose train DIR -o MODEL [options]\n"
    "       bipose train --generic samples.csv frames.csv -o MODEL [options]";

// Iteration counts beyond this are a typo, not a training plan.
constexpr long long kMaxIterations = 1000000;
constexpr long long kMaxSmoothWindow = 100001;
// Bimanual --reg default, above EMOptions' 1e-4 (kept for --generic): the partner frame
// predicts each hand from the other, so in closed loop the pair's common motion is held
// only by the object frame; its weight grows with the floor the regulariser puts under
// the tight partner-frame covariances. At 1e-4, 5 of 16 `bipose demos` seeds drifted to
// 10-15 mm in closed loop; at 1e-3 none above 7.5 mm (docs/training.md "Defaults").
constexpr double kBimanualReg = 1e-3;

std::string help() {
  using bipose::cli::format;
  const bipose::train::EMOptions em;
  const bipose::train::BimanualOptions bo;
  using Range = bipose::GainRange<double>;
  // Numbers as the shortest text that reads back as the code's value.
  std::deque<std::string> keep;  // push_back keeps every earlier element in place
  auto num = [&keep](double x) {
    keep.push_back(bipose::cli::format_number(x));
    return keep.back().c_str();
  };
  std::string h = std::string(kUsage) + "\n\n" +
      "Demonstrations (docs/data-formats.md) -> TP-GMM model file (docs/training.md).\n\noptions:\n" +
      "  -o MODEL              output model file (required; written only when training succeeds)\n" +
      "  --generic             generic samples.csv + frames.csv instead of a bimanual directory\n" +
      "  --quat W[,W...]       generic: the w variable of each quaternion block [w, x, y, z]: unit\n"
      "                        quaternions, hemisphere-consistent, normalised in reproduction\n"
      "                        (docs/data-formats.md; default: none)\n" +
      format("  --states K|A:B|auto   number of states 1..%d, or a range / auto (1:%d) chosen by lowest BIC "
             "(default %d)\n", bipose::train::kHostKMax, bipose::train::kAutoStatesMax, em.K) +
      format("  --frames 1|2          bimanual task frames: 2 = {partner, object}, 1 = {object} (default %d)\n",
             bo.frames) +
      "  --init time|kmeans    initialisation (default time)\n" +
      format("  --seed S              k-means seed (with --init kmeans), 0..2^63-1 (default %llu)\n",
             static_cast<unsigned long long>(em.seed)) +
      format("  --reg R               variance added to every covariance, [0, %s] (m^2 for positions, "
             "quaternion units^2 for orientations; default %s, %s with --generic)\n", num(bipose::kMaxReg),
             num(kBimanualReg), num(em.reg)) +
      format("  --min-iter N          no convergence test before iteration N+1, 0..%lld, below --max-iter "
             "(default %d)\n", kMaxIterations, em.min_iter) +
      format("  --max-iter N          EM iteration cap, 1..%lld (default %d; a warning when reached "
             "with --tol unmet)\n", kMaxIterations, em.max_iter) +
      format("  --tol T               stop when |change of the average log-likelihood per sample| < T, "
             ">= 0; 0 runs exactly --max-iter (default %s)\n", num(em.tol)) +
      "  --compat pbdlib       pbdlib-matlab's init, E-step and stopping rule (default off)\n" +
      format("  --smooth W            Savitzky-Golay window in samples, odd, 3..%lld (default off)\n",
             kMaxSmoothWindow) +
      format("  --smooth-order O      its polynomial order, 0..W-1, with --smooth (default %d)\n", bo.smooth_order) +
      format("  --guard-factor F      bimanual: the attractor guard's bound = F times the demonstrations' fastest\n"
             "                        attractor motion (99%% quantile over %s s windows), (0, %s] (default %s)\n",
             num(bipose::train::kGuardWindow), num(bipose::train::kMaxGuardFactor), num(bo.guard_factor)) +
      "  --quiet               no progress lines (warnings are still printed)\n";
  for (int a = 0; a < 2; ++a) {
    const bipose::ArmGains<double>& g = a == 0 ? bo.left : bo.right;
    const bipose::Vec3<double>* v[4] = {&g.kp, &g.kv, &g.ko, &g.kw};
    for (int k = 0; k < 4; ++k)
      h += format("  --%s-%-5s V|VX,VY,VZ  %s gain of the %s arm, [%s, %s] %s (default %s, the paper's)\n",
                  Range::name[k], a == 0 ? "left" : "right", Range::name[k], a == 0 ? "left" : "right",
                  num(Range::lo[k]), num(Range::hi[k]), Range::unit[k], num((*v[k])[0]));
  }
  return h;
}

// Gain flag `g` (0 kp, 1 kv, 2 ko, 3 kw): one value or three, each inside
// the physical range the model reader enforces (bipose::GainRange).
bipose::Vec3<double> parse_gain(const std::string& flag, int g, const std::string& s) {
  using Range = bipose::GainRange<double>;
  std::vector<double> v;
  std::size_t start = 0;
  for (;;) {
    const std::size_t c = s.find(',', start);
    v.push_back(bipose::cli::parse_double(flag, s.substr(start, c == std::string::npos ? std::string::npos : c - start)));
    if (c == std::string::npos) break;
    start = c + 1;
  }
  if (v.size() != 1 && v.size() != 3) throw UsageError(flag + ": give one value or three (x,y,z)");
  bipose::Vec3<double> gain = v.size() == 1 ? bipose::Vec3<double>::Constant(v[0]) : bipose::Vec3<double>(v[0], v[1], v[2]);
  for (int i = 0; i < 3; ++i)
    if (!Range::contains(g, gain[i]))
      throw UsageError(flag + ": " + bipose::cli::format_number(gain[i]) + " is outside the physical range [" +
                       bipose::cli::format_number(Range::lo[g]) + ", " + bipose::cli::format_number(Range::hi[g]) +
                       "] " + Range::unit[g] + " (docs/training.md)");
  return gain;
}

int run_train(const bipose::cli::Args& args) {
  bipose::cli::ArgParser ap(args);
  const bool generic = ap.flag("--generic");
  std::vector<std::string> quat_names;
  {
    std::string q;
    if (ap.option("--quat", q)) {
      std::size_t start = 0;
      for (;;) {
        const std::size_t c = q.find(',', start);
        quat_names.push_back(q.substr(start, c == std::string::npos ? std::string::npos : c - start));
        if (quat_names.back().empty()) throw UsageError("--quat: an empty variable name in '" + q + "'");
        if (c == std::string::npos) break;
        start = c + 1;
      }
    }
  }
  const bool quiet = ap.flag("--quiet");
  std::string out;
  if (!ap.option("-o", out)) throw UsageError("missing -o MODEL\n" + std::string(kUsage));
  bipose::train::EMOptions em;
  const std::string states = ap.option_or("--states", std::to_string(em.K));
  const std::string frames = ap.option_or("--frames", std::to_string(bipose::train::BimanualOptions{}.frames));
  const std::string init = ap.option_or("--init", "time");
  const std::string compat = ap.option_or("--compat", "none");
  std::string v;
  if (ap.option("--reg", v)) em.reg = bipose::cli::parse_double("--reg", v);
  else if (!generic) em.reg = kBimanualReg;
  if (ap.option("--min-iter", v)) em.min_iter = static_cast<int>(bipose::cli::parse_int("--min-iter", v, 0, kMaxIterations));
  if (ap.option("--max-iter", v)) em.max_iter = static_cast<int>(bipose::cli::parse_int("--max-iter", v, 1, kMaxIterations));
  if (ap.option("--tol", v)) em.tol = bipose::cli::parse_double("--tol", v);
  if (ap.option("--seed", v)) em.seed = static_cast<std::uint64_t>(bipose::cli::parse_int("--seed", v, 0, LLONG_MAX));
  if (!(em.reg >= 0.0 && em.reg <= bipose::kMaxReg))
    bipose::cli::throw_outside("--reg", em.reg, 0.0, bipose::kMaxReg, "(the range a model file may carry)");
  if (em.max_iter < 1) throw UsageError("--max-iter must be at least 1");
  if (em.min_iter < 0) throw UsageError("--min-iter must be >= 0");
  if (!(em.tol >= 0.0)) throw UsageError("--tol must be >= 0");
  if (init == "time")
    em.init = bipose::train::Init::time;
  else if (init == "kmeans")
    em.init = bipose::train::Init::kmeans;
  else
    throw UsageError("--init must be time or kmeans");
  if (compat == "pbdlib")
    em.compat = bipose::train::Compat::pbdlib;
  else if (compat != "none")
    throw UsageError("--compat must be pbdlib (or none)");
  if (em.compat == bipose::train::Compat::pbdlib && em.init != bipose::train::Init::time)
    throw UsageError("--compat pbdlib uses pbdlib's time-based init; drop --init kmeans");

  bipose::train::BimanualOptions bo;
  if (frames == "1" || frames == "2")
    bo.frames = frames == "1" ? 1 : 2;
  else
    throw UsageError("--frames must be 1 or 2");
  if (ap.option("--guard-factor", v)) {
    bo.guard_factor = bipose::cli::parse_double("--guard-factor", v);
    if (!(bo.guard_factor > 0.0 && bo.guard_factor <= bipose::train::kMaxGuardFactor))
      throw UsageError("--guard-factor: " + bipose::cli::format_number(bo.guard_factor) + " is not in (0, " +
                       bipose::cli::format_number(bipose::train::kMaxGuardFactor) +
                       "]: the factor over the demonstrations' fastest motion must be positive");
  }
  if (ap.option("--smooth", v)) bo.smooth_window = static_cast<int>(bipose::cli::parse_int("--smooth", v, 0, kMaxSmoothWindow));
  if (ap.option("--smooth-order", v))
    bo.smooth_order = static_cast<int>(bipose::cli::parse_int("--smooth-order", v, 0, kMaxSmoothWindow - 1));
  if (bo.smooth_window != 0 && (bo.smooth_window < 3 || bo.smooth_window % 2 == 0))
    throw UsageError("--smooth must be an odd window length >= 3");
  if (bo.smooth_window != 0 && (bo.smooth_order < 0 || bo.smooth_order >= bo.smooth_window))
    throw UsageError("--smooth-order must be in 0..window-1");
  const char* arms[2] = {"left", "right"};
  bipose::ArmGains<double>* g[2] = {&bo.left, &bo.right};
  for (int a = 0; a < 2; ++a) {
    const std::string sfx = std::string("-") + arms[a];
    bipose::Vec3<double>* dst[4] = {&g[a]->kp, &g[a]->kv, &g[a]->ko, &g[a]->kw};
    for (int k = 0; k < 4; ++k) {
      const std::string flag = std::string("--") + bipose::GainRange<double>::name[k] + sfx;
      if (ap.option(flag, v)) *dst[k] = parse_gain(flag, k, v);
    }
  }
  // Options that cannot take effect are refused, never dropped (bipose::cli::ArgParser::only_if).
  ap.only_if(generic, {"--quat"},
             "without --generic (--quat declares quaternion blocks of --generic data; bimanual data have theirs)");
  ap.only_if(!generic, {"--guard-factor"}, "with --generic (the attractor guard bounds the bimanual attractors)");
  ap.only_if(!generic, {"--frames", "--smooth", "--smooth-order"},
             "with --generic (the frames and the smoothing are those of bimanual demonstrations)");
  for (int a = 0; a < 2; ++a)
    for (int k = 0; k < 4; ++k) {
      const std::string flag = std::string("--") + bipose::GainRange<double>::name[k] + "-" + arms[a];
      ap.only_if(!generic, {flag.c_str()}, "with --generic (the gains are those of the bimanual attractors)");
    }
  ap.only_if(bo.smooth_window != 0, {"--smooth-order"}, "without --smooth W (smoothing is off)");
  ap.only_if(em.init == bipose::train::Init::kmeans, {"--seed"}, "without --init kmeans (it seeds k-means)");
  ap.only_if(em.min_iter < em.max_iter, {"--min-iter", "--tol"},
             "when --min-iter " + std::to_string(em.min_iter) + " >= --max-iter " + std::to_string(em.max_iter) +
                 ": EM stops before its convergence test starts (iteration --min-iter + 1)");
  const std::vector<std::string> pos = ap.positionals();
  // Where the model goes is checked before any work (docs/reliability.md).
  bipose::train::OutputFiles outputs;
  outputs.add(out, "-o");

  // States: K, A:B, or auto (1:kAutoStatesMax, capped where time bins run out of samples).
  bipose::train::TrainOptions to;
  if (states == "auto") {
    to.kmin = 1;
    to.kmax = bipose::train::kAutoStatesMax;
    to.auto_states = true;
  } else if (states.find(':') != std::string::npos) {
    const std::size_t c = states.find(':');
    to.kmin = static_cast<int>(bipose::cli::parse_int("--states", states.substr(0, c), 1, bipose::train::kHostKMax));
    to.kmax = static_cast<int>(bipose::cli::parse_int("--states", states.substr(c + 1), 1, bipose::train::kHostKMax));
  } else {
    to.kmin = to.kmax = static_cast<int>(bipose::cli::parse_int("--states", states, 1, bipose::train::kHostKMax));
  }
  if (to.kmin < 1 || to.kmax < to.kmin || to.kmax > bipose::train::kHostKMax)
    throw UsageError("--states: need 1 <= A <= B <= " + std::to_string(bipose::train::kHostKMax));

  bipose::train::TrainingSet set;
  if (generic) {
    if (pos.size() != 2) throw UsageError("--generic needs samples.csv and frames.csv\n" + std::string(kUsage));
    set = bipose::train::generic_set(pos[0], pos[1], quat_names, &outputs);
    if (set.data.D() > bipose::train::kHostDMax)
      throw UsageError("D = " + std::to_string(set.data.D()) + " exceeds " + std::to_string(bipose::train::kHostDMax));
  } else {
    if (pos.size() != 1) throw UsageError("expected one demonstration directory\n" + std::string(kUsage));
    set = bipose::train::bimanual_set(pos[0], bo, &outputs);
  }
  for (const auto& w : set.warnings) std::fprintf(stderr, "bipose train: warning: %s\n", w.c_str());
  if (!quiet)
    em.progress = [](int it, double ll, double dll) {
      if (std::isnan(dll))
        std::fprintf(stderr, "em: iter %3d  avg-loglik %.10g\n", it, ll);
      else
        std::fprintf(stderr, "em: iter %3d  avg-loglik %.10g  change %.3e\n", it, ll, dll);
    };
  to.em = em;
  const bipose::train::TrainResult t = bipose::train::train_set(set, to);
  const bipose::train::EMResult& r = t.em;
  if (!t.table.empty()) {
    std::printf("%6s %10s %9s %18s %8s %18s\n", "states", "iterations", "converged", "avg-loglik", "params", "BIC");
    for (const auto& row : t.table) {
      if (!row.error.empty())
        std::printf("%6d %10s %9s %18s %8zu %18s  (failed: %s)\n", row.K, "-", "-", "-", row.params, "-",
                    row.error.c_str());
      else
        std::printf("%6d %10d %9s %18.10g %8zu %18.10g%s\n", row.K, row.iterations, row.capped ? "no" : "yes",
                    row.loglik, row.params, row.bic, row.K == r.model.K ? "  <- lowest BIC" : "");
    }
  }
  if (r.capped) {
    const std::size_t n = r.ll_history.size();
    const double last = n >= 2 ? r.ll_history[n - 1] - r.ll_history[n - 2] : 0.0;
    // Printed even with --quiet: the model is usable but not the EM fixed point.
    std::fprintf(stderr,
                 "bipose train: warning: EM did not converge: it stopped at --max-iter %d with the last "
                 "change of the average log-likelihood %.3g, not below --tol %g; the model is recorded as "
                 "not converged (bipose inspect). Raise --max-iter, or --tol\n",
                 r.iterations, last, em.tol);
  }
  const bipose::train::HostModel written = bipose::train::parse_model(out, t.bytes);  // the rule every tool applies
  if (written.float_status != bipose::Status::ok) bipose::train::warn_float(stderr, "bipose train", out, written);
  outputs.commit({std::string(t.bytes.begin(), t.bytes.end())});
  if (!quiet)
    std::fprintf(stderr, "bipose train: wrote %s (D = %d, K = %d, P = %d, %d iterations, avg-loglik %.10g, BIC %.10g)\n",
                 out.c_str(), r.model.D, r.model.K, r.model.P, r.iterations, r.loglik, t.info.bic);
  return 0;
}

}  // namespace
BIPOSE_SUBCOMMAND(train, "train", "train a TP-GMM from demonstrations (bimanual DIR or --generic)", run_train, help);
