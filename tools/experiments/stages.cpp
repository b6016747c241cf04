#include "experiments/stages.hpp"

#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <climits>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iterator>
#include <memory>
#include <sstream>

#include "bipose/core/columns.hpp"
#include "bipose/core/quaternion.hpp"
#include "bipose/runtime/impedance.hpp"
#include "bipose/train/bimanual.hpp"
#include "bipose/train/csv.hpp"
#include "bipose/train/gain_profile.hpp"
#include "bipose/train/model_io.hpp"
#include "bipose/train/relevance.hpp"
#include "experiments/report.hpp"

extern char** environ;

#ifndef BIPOSE_SCRIPTS_DIR
#define BIPOSE_SCRIPTS_DIR ""
#endif

namespace fs = std::filesystem;

namespace bipose::cli::exp {

namespace {

// Both reproduction orders, the paper's first.
constexpr bipose::ReproductionOrder kOrders[2] = {bipose::ReproductionOrder::product_then_gmr,
                                                  bipose::ReproductionOrder::gmr_then_product};

std::string self_path() {
  char buf[PATH_MAX];
  const ssize_t n = ::readlink("/proc/self/exe", buf, sizeof buf - 1);
  if (n <= 0) throw std::runtime_error("cannot locate the bipose executable (/proc/self/exe)");
  return std::string(buf, static_cast<std::size_t>(n));
}

std::string fmt_pose(const V3& p, const Q& q) {
  char buf[256];
  std::snprintf(buf, sizeof buf, "%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g", p[0], p[1], p[2], q[0], q[1], q[2], q[3]);
  return buf;
}

Json pose_json(const V3& p, const Q& q) {
  Json j = Json::object();
  j["p"] = Json::numbers({p[0], p[1], p[2]});
  j["q"] = Json::numbers({q[0], q[1], q[2], q[3]});
  const bipose::Mat3<double> R = bipose::quat_to_rotation(q);
  j["R"] = Json::numbers({R(0, 0), R(0, 1), R(0, 2), R(1, 0), R(1, 1), R(1, 2), R(2, 0), R(2, 1), R(2, 2)});
  return j;
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

/// The mean over [t0, t1] of each block's frame weights and of the
/// regularisation's share (mean over the frames).
Json relevance_over(const bipose::train::FrameRelevance& r, double t0, double t1) {
  Json out = Json::object();
  for (std::size_t b = 0; b < r.blocks.size(); ++b) {
    Json& blk = out[r.blocks[b].name];
    double reg = 0;
    for (std::size_t f = 0; f < r.frames.size(); ++f) {
      double w = 0, g = 0;
      int n = 0;
      for (std::size_t i = 0; i < r.t.size(); ++i)
        if (r.t[i] >= t0 - 1e-9 && r.t[i] <= t1 + 1e-9) {
          w += r.weight[i][b][f];
          g += r.reg_share[i][b][f];
          ++n;
        }
      blk[r.frames[f]] = n ? w / n : std::nan("");
      reg += n ? g / n : std::nan("");
    }
    blk["reg_share"] = reg / double(r.frames.size());
  }
  return out;
}

const Log* find_log(const Logs& logs, const std::string& name) {
  const auto it = logs.find(name);
  return it == logs.end() ? nullptr : &it->second;
}

/// `bipose sim` of `model` in the area (op, oq) -> logs[name]; a failed run
/// is recorded in R and left out of logs.
void simulate(Runner& R, const std::string& out, Logs& logs, const std::string& name, const std::string& model,
              const V3& op, const Q& oq, const std::string& order, const std::vector<std::string>& extra) {
  const std::string path = out + "/" + name + ".csv";
  std::vector<std::string> a{"sim", model, "--object-pose", fmt_pose(op, oq), "--order", order};
  a.insert(a.end(), extra.begin(), extra.end());
  a.insert(a.end(), {"-o", path});
  if (R.run(a, "reproduction " + name, true)) logs[name] = load_log(path);
}

std::vector<std::string> perturbs(const std::vector<std::string>& specs) {
  std::vector<std::string> a;
  for (const std::string& s : specs) a.insert(a.end(), {"--perturb", s});
  return a;
}

}  // namespace

std::string scripts_dir() {
  const std::string exe = self_path();
  const std::string dir = exe.substr(0, exe.find_last_of('/'));
  for (const std::string& cand : {std::string(BIPOSE_SCRIPTS_DIR), dir + "/../share/bipose/scripts"})
    if (!cand.empty() && ::access((cand + "/plot_experiments.py").c_str(), R_OK) == 0) return cand;
  throw std::runtime_error("plot_experiments.py not found (looked in " + std::string(BIPOSE_SCRIPTS_DIR) +
                           " and the install prefix)");
}

std::string read_text(const std::string& path) {
  const std::vector<std::uint8_t> b = bipose::train::read_file_bytes(path, bipose::train::kMaxCsvBytes);
  return std::string(b.begin(), b.end());
}

int spawn(const std::vector<std::string>& argv, const std::string& out_path, const std::string& err_path) {
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, 1, out_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_addopen(&fa, 2, err_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  std::vector<char*> args;
  for (const std::string& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  pid_t pid = 0;
  const int rc = posix_spawn(&pid, args[0], &fa, nullptr, args.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  if (rc != 0) return -1;
  int status = 0;
  if (::waitpid(pid, &status, 0) < 0) return -1;
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + (WIFSIGNALED(status) ? WTERMSIG(status) : 0);
}

Runner::Runner(std::string out) : bipose_(self_path()), out_(std::move(out)) {}

bool Runner::run(const std::vector<std::string>& args, const std::string& what, bool allow_failure,
                 const std::string& stdout_to) {
  const std::string cwd = fs::current_path().string() + "/";
  std::string line;
  for (const std::string& a : args)
    line += (line.empty() ? "" : " ") + (a.rfind(cwd, 0) == 0 ? a.substr(cwd.size()) : a);
  commands.push_back(line);
  std::printf("[experiments] %s ...\n", what.c_str());
  std::fflush(stdout);
  const auto t0 = std::chrono::steady_clock::now();
  std::vector<std::string> argv{bipose_};
  argv.insert(argv.end(), args.begin(), args.end());
  const std::string out = stdout_to.empty() ? out_ + "/.stage.out" : stdout_to, err = out_ + "/.stage.err";
  const int rc = spawn(argv, out, err);
  if (rc != 0) {
    const std::string text = read_text(err);
    std::fputs(text.c_str(), stderr);
    std::string last = "?";
    std::istringstream ls(text);
    for (std::string l; std::getline(ls, l);)
      if (!l.empty()) last = l;
    if (!allow_failure)
      throw std::runtime_error("`bipose " + line + "` failed (exit " + std::to_string(rc) + ")");
    failures.emplace_back(line, last);
    std::printf("[experiments]   FAILED (recorded in the results)\n");
    return false;
  }
  std::printf("[experiments]   done in %.1f s\n",
              std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  std::fflush(stdout);
  return true;
}

std::string source_revision(const std::string& out, const std::string& scripts) {
  std::string revision = "`unknown`";
  const std::string rev_out = out + "/.stage.out", err = out + "/.stage.err";
  if (spawn({"/usr/bin/git", "-C", scripts, "rev-parse", "--short", "HEAD"}, rev_out, err) == 0) {
    std::string r = read_text(rev_out);
    while (!r.empty() && (r.back() == '\n' || r.back() == '\r')) r.pop_back();
    if (!r.empty()) revision = "`" + r + "`";
    if (spawn({"/usr/bin/git", "-C", scripts, "status", "--porcelain", "--untracked-files=no"}, rev_out, err) == 0 &&
        !read_text(rev_out).empty())
      revision += " (with uncommitted changes)";
  }
  return revision;
}

Demos make_demos(Runner& R, bipose::train::WrittenRecord& written, const std::string& demos_dir,
                 const std::string& seed) {
  R.run({"demos", "-o", demos_dir, "--seed", seed}, "generating demonstrations");
  written.record(demos_dir);  // made by `bipose demos`: the folder was gone
  Demos d;
  d.dir = demos_dir;
  d.files = bipose::train::demonstration_files(demos_dir);
  for (const std::string& f : d.files) d.logs.push_back(load_log(f));
  std::printf("[experiments] %zu demonstrations\n", d.logs.size());
  if (d.logs.size() < 2) throw std::runtime_error(demos_dir + ": fewer than two demonstrations");
  return d;
}

Models train_models(Runner& R, bipose::train::WrittenRecord& written, const std::string& out, const Demos& demos,
                    const std::string& loo_dir, const std::string& states) {
  Models models;
  for (int P : {2, 1}) {
    models["P" + std::to_string(P)] = out + "/model_P" + std::to_string(P) + ".bpm";
    R.run({"train", demos.dir, "--states", states, "--frames", std::to_string(P), "--quiet", "-o",
           models["P" + std::to_string(P)]},
          "training P = " + std::to_string(P));
  }
  // Leave-one-out: trained on all but the last demonstration.
  if (!fs::create_directory(loo_dir)) throw std::runtime_error(loo_dir + ": appeared during the run; not touched");
  written.record(loo_dir);
  for (std::size_t i = 0; i + 1 < demos.files.size(); ++i)
    fs::copy_file(demos.files[i], loo_dir + "/" + fs::path(demos.files[i]).filename().string());
  written.record(loo_dir);
  models["loo"] = out + "/model_P2_loo.bpm";
  R.run({"train", loo_dir, "--states", states, "--frames", "2", "--quiet", "-o", models["loo"]},
        "training P = 2 on all but the last demonstration");
  return models;
}

Scene make_scene(const Demos& demos) {
  Scene sc;
  const Log& ref = demos.logs[0];
  object_pose(ref, sc.op0, sc.oq0);
  sc.t_end = ref.t().back();
  object_pose(demos.logs.back(), sc.oph, sc.oqh);
  // The perturbation windows during the sweep.
  const double t_end = sc.t_end;
  sc.t0p = 0.3 * t_end, sc.t1p = 0.3 * t_end + 1.5, sc.t0r = 0.6 * t_end, sc.t1r = 0.6 * t_end + 1.5;
  char spec[256];
  std::snprintf(spec, sizeof spec, "arm=right,t0=%.3f,t1=%.3f,fx=0,fy=%g,fz=0,tx=0,ty=0,tz=0,mode=controller", sc.t0p,
                sc.t1p, -kPerturbForceN);
  sc.pert = spec;
  std::snprintf(spec, sizeof spec, "arm=right,t0=%.3f,t1=%.3f,fx=0,fy=0,fz=0,tx=0,ty=0,tz=%g,mode=controller", sc.t0r,
                sc.t1r, kPerturbTorqueNm);
  sc.pert_rot = spec;
  // Extrapolation: the area shifted 0.28 m along -x1, 0.05 m along +x2 and
  // turned 45 degrees clockwise about x3 (seen from above, x3 up).
  const double yaw = -3.14159265358979323846 / 4;
  const Q dq(std::cos(yaw / 2), 0, 0, std::sin(yaw / 2));
  sc.opx = sc.op0 + V3(-0.28, 0.05, 0.0);
  sc.oqx = bipose::qmul(dq, sc.oq0);
  return sc;
}

void reproduce_paper(Runner& R, const std::string& out, const Models& models, const Scene& sc, Logs& logs) {
  auto sim = [&](const std::string& name, const std::string& model, const V3& op, const Q& oq,
                 const std::string& order, const std::vector<std::string>& extra = {}) {
    simulate(R, out, logs, name, model, op, oq, order, extra);
  };
  const std::string main_order = bipose::order_name(kMainOrder);
  // 1. Nominal reproduction (object frame of demonstration 0), both orders.
  for (auto o : kOrders) {
    const std::string on = bipose::order_name(o);
    std::vector<std::string> extra;
    if (on == main_order) extra = {"--arm-points", out + "/nominal_P2_" + on + "_arm_points.csv"};
    sim("nominal_P2_" + on, models.at("P2"), sc.op0, sc.oq0, on, extra);
  }
  sim("nominal_loo_P2", models.at("loo"), sc.oph, sc.oqh, main_order);

  // 2. Perturbation during the sweep.
  for (int P : {2, 1}) {
    const std::string m = models.at("P" + std::to_string(P));
    sim("unperturbed_P" + std::to_string(P), m, sc.op0, sc.oq0, main_order);
    sim("perturbed_P" + std::to_string(P), m, sc.op0, sc.oq0, main_order, perturbs({sc.pert, sc.pert_rot}));
  }

  // 3. Extrapolation (make_scene's area).
  for (auto o : kOrders)
    sim(std::string("extrapolation_P2_") + bipose::order_name(o), models.at("P2"), sc.opx, sc.oqx, bipose::order_name(o));
}

void calibrate_impedance(Runner& R, const std::string& out, const Models& models, const Demos& demos, Scene& sc) {
  // Pushes on the right arm in the VI_PUSH window of largest and of smallest
  // mean spread of the right hand (its start in [0.3 s, t_end - push - 0.3 s]).
  // The reference deviation is calibrated so that the right arm's median
  // stiffness over the task equals its fixed gain (k scales with sigma_ref^2
  // inside [k_min, k_max]).
  sc.right = demos_in_object(demos.logs, "r");
  sc.spread = right_spread(sc.right);
  const DemoSpread& right = sc.right;
  const std::vector<double>& spread = sc.spread;
  const double dt = right.t[1] - right.t[0];
  const std::size_t nw = std::max<std::size_t>(1, std::size_t(std::lround(kViPushS / dt)));
  std::size_t i_var = 0, i_agree = 0;
  double best_var = -1, best_agree = 1e300;
  for (std::size_t i = 0; i + nw <= spread.size(); ++i) {
    if (!(right.t[i] >= 0.3 && right.t[i] <= sc.t_end - kViPushS - 0.3)) continue;
    double m = 0;
    for (std::size_t j = 0; j < nw; ++j) m += spread[i + j];
    m /= double(nw);
    if (m > best_var) best_var = m, i_var = i;
    if (m < best_agree) best_agree = m, i_agree = i;
  }
  sc.phases[0] = {"varied", {right.t[i_var], right.t[i_var] + kViPushS}};
  sc.phases[1] = {"agreed", {right.t[i_agree], right.t[i_agree] + kViPushS}};
  const std::string prof_path = out + "/gain_profile_default.csv";
  R.run({"inspect", models.at("P2"), "--gain-profile", "csv"}, "gain profile (policy defaults)", false, prof_path);
  const Log prof = load_log(prof_path);
  sc.hm = bipose::train::load_model(models.at("P2"));
  sc.kp_fixed = sc.hm.info.gains[1][0][0];
  // The reference deviation (--sigma-pos) at which the right arm's median
  // stiffness over the task is its fixed gain: bisection on log sigma_ref. The
  // median grows with sigma_ref, as sigma_ref^2 only where the policy does not
  // clamp to [k_min, k_max], so one rescaling of the default profile is not enough.
  const std::vector<std::uint8_t> bytes = bipose::train::read_model_bytes(models.at("P2"));
  const bipose::train::ProfileTimes times = bipose::train::profile_times(sc.hm.gmm, prof.t()[1] - prof.t()[0]);
  // The right arm's translational stiffness: r_kp_0..2 of the profile's columns::kStiffness order.
  const std::size_t rkp = std::size_t(
      std::find_if(std::begin(bipose::columns::kStiffness), std::end(bipose::columns::kStiffness),
                   [](const char* name) { return std::string(name) == "r_kp_0"; }) -
      std::begin(bipose::columns::kStiffness));
  auto median_right_kp = [&](double sigma) {
    bipose::ImpedanceConfig<double> cfg;
    for (auto& p : cfg.pos) p.sigma_ref = sigma;
    const bipose::train::GainProfile g = bipose::train::gain_profile(bytes, models.at("P2"), times, cfg);
    std::vector<double> k(g.t.size());
    for (std::size_t i = 0; i < k.size(); ++i)
      k[i] = (g.stiffness[i][rkp] + g.stiffness[i][rkp + 1] + g.stiffness[i][rkp + 2]) / 3.0;
    return median(k);
  };
  double lo = std::log(1e-4), hi = std::log(1.0);
  for (int it = 0; it < 40; ++it) {
    const double mid = 0.5 * (lo + hi);
    (median_right_kp(std::exp(mid)) < sc.kp_fixed ? lo : hi) = mid;
  }
  sc.sigma = std::exp(0.5 * (lo + hi));
}

void reproduce_impedance_and_fixed_point(Runner& R, const std::string& out, const Models& models, const Scene& sc,
                                         Logs& logs) {
  auto sim = [&](const std::string& name, const std::string& model, const V3& op, const Q& oq,
                 const std::string& order, const std::vector<std::string>& extra = {}) {
    simulate(R, out, logs, name, model, op, oq, order, extra);
  };
  const std::string main_order = bipose::order_name(kMainOrder);
  const std::string& P2 = models.at("P2");
  // 5. Variable impedance (beyond the paper): the pushes of calibrate_impedance.
  char spec[256];
  std::vector<std::string> pushes;
  for (const auto& ph : sc.phases) {
    std::snprintf(spec, sizeof spec, "arm=right,t0=%.3f,t1=%.3f,fx=0,fy=%g,fz=0,tx=0,ty=0,tz=0,mode=controller",
                  ph.second.first, ph.second.second, -kViPushN);
    pushes.push_back(spec);
  }
  char sig[64];
  std::snprintf(sig, sizeof sig, "%.6g", sc.sigma);
  const std::vector<std::string> vgains{"--gains", "variable", "--sigma-pos", sig};
  sim("vi_unperturbed_variable", P2, sc.op0, sc.oq0, main_order, vgains);
  sim("vi_perturbed_fixed", P2, sc.op0, sc.oq0, main_order, perturbs(pushes));
  {
    std::vector<std::string> e = perturbs(pushes);
    e.insert(e.end(), vgains.begin(), vgains.end());
    sim("vi_perturbed_variable", P2, sc.op0, sc.oq0, main_order, e);
  }

  // 6. The fixed-point runtime in the loop (docs/fixed-point.md) against the
  //    double runtime, both gmr-then-product (the fixed-point runtime's order).
  const std::string gtp = bipose::order_name(bipose::ReproductionOrder::gmr_then_product);
  sim("perturbed_P2_" + gtp, P2, sc.op0, sc.oq0, gtp, perturbs({sc.pert, sc.pert_rot}));
  const std::vector<std::string> fixed{"--runtime", "fixed"};
  sim("fixed_point_nominal_P2", P2, sc.op0, sc.oq0, gtp, fixed);
  {
    std::vector<std::string> e = perturbs({sc.pert, sc.pert_rot});
    e.insert(e.end(), fixed.begin(), fixed.end());
    sim("fixed_point_perturbation_P2", P2, sc.op0, sc.oq0, gtp, e);
  }
  sim("fixed_point_extrapolation_P2", P2, sc.opx, sc.oqx, gtp, fixed);
}

Json measure(Runner& R, const std::string& out, const Models& models, const Demos& dm, const Scene& sc,
             const Logs& logs, const std::string& states) {
  const std::vector<Log>& demos = dm.logs;
  const Log& ref = demos[0];
  const Log& held = demos.back();
  const auto& orders = kOrders;
  const std::string main_order = bipose::order_name(kMainOrder);
  const std::string gtp = bipose::order_name(bipose::ReproductionOrder::gmr_then_product);
  const V3 &op0 = sc.op0, &oph = sc.oph, &opx = sc.opx;
  const Q &oq0 = sc.oq0, &oqh = sc.oqh, &oqx = sc.oqx;
  const double t_end = sc.t_end, t0p = sc.t0p, t1p = sc.t1p, t0r = sc.t0r, t1r = sc.t1r;
  const DemoSpread& right = sc.right;
  const std::vector<double>& spread = sc.spread;
  const auto& phases = sc.phases;
  const double sigma = sc.sigma, kp_fixed = sc.kp_fixed;
  const bipose::train::HostModel& hm = sc.hm;
  auto get = [&](const std::string& name) { return find_log(logs, name); };
  Json failed_obj = Json::object();
  failed_obj["failed"] = Json::boolean(true);
  Json M = Json::object();
  M["order"] = main_order;
  // Nominal: tracking of the demonstration whose area the run is in, and the
  // spread of the demonstrations the model was trained on.
  auto nominal = [&](const std::string& run, const Log& demo, const V3& op, const Q& oq,
                     const std::vector<Log>& group) {
    const Log* l = get(run);
    if (l == nullptr) return failed_obj;
    Json n = nominal_metrics(*l, demo);
    const Json sp = spread_metrics(*l, op, oq, group);
    for (const auto& [k, x] : sp.members()) n[k] = x;
    return n;
  };
  M["nominal"]["P2"] = nominal("nominal_P2_" + main_order, ref, op0, oq0, demos);
  M["nominal_loo"]["P2"] = nominal("nominal_loo_P2", held, oph, oqh, std::vector<Log>(demos.begin(), demos.end() - 1));
  for (int P : {2, 1}) {
    const std::string p = std::to_string(P);
    const Log *a = get("unperturbed_P" + p), *b = get("perturbed_P" + p);
    if (a == nullptr || b == nullptr) {
      M["perturbation"]["P" + p] = failed_obj;
      continue;
    }
    Json m = perturbation_metrics(*a, *b, ref, t0p, t1p);
    m["force_N"] = kPerturbForceN;
    m["torque_Nm"] = kPerturbTorqueNm;
    m["force_window_s"] = Json::numbers({t0p, t1p});
    m["torque_window_s"] = Json::numbers({t0r, t1r});
    M["perturbation"]["P" + p] = m;
  }
  // How the P = 2 model weighs its frames over the task, summarised at the
  // marks and in the perturbation windows, and the quasi-static drift
  // prediction from the orientation weights in the torque window.
  std::unique_ptr<bipose::train::FrameRelevance> rel;
  try {
    rel = std::make_unique<bipose::train::FrameRelevance>(bipose::train::frame_relevance(
        hm.gmm, hm.info, bipose::train::relevance_times(hm.gmm, bipose::train::kDefaultProfileStep)));
    bipose::train::write_file_atomic(out + "/frame_relevance.json", bipose::train::relevance_json(*rel));
  } catch (const std::exception& e) {
    R.failures.emplace_back("inspect " + models.at("P2") + " --frame-relevance json", e.what());
  }
  if (rel) {
    Json fr = Json::object();
    const std::pair<const char*, std::pair<double, double>> ph[4] = {{"start_mark", {0.0, kMarkWindowS}},
                                                                     {"force_window", {t0p, t1p}},
                                                                     {"torque_window", {t0r, t1r}},
                                                                     {"end_mark", {t_end - kMarkWindowS, t_end}}};
    for (const auto& [name, span] : ph) {
      fr[name] = relevance_over(*rel, span.first, span.second);
      fr["phases_s"][name] = Json::numbers({span.first, span.second});
    }
    const double* wl = fr.number_at("torque_window.l_att_q.partner");
    const double* wr = fr.number_at("torque_window.r_att_q.partner");
    if (wl && wr) fr["predicted_drift_ratio"] = (1 - *wl) / (1 - *wl * *wr);
    M["frame_relevance"] = fr;
  }
  {
    const double* d1 = M.number_at("perturbation.P1.rel_orient_drift_rad");
    const double* d2 = M.number_at("perturbation.P2.rel_orient_drift_rad");
    if (d1 && d2 && *d1 > 0) {
      M["perturbation"]["drift_ratio_P2_P1"] = *d2 / *d1;
      if (const double* pr = M.number_at("frame_relevance.predicted_drift_ratio"))
        M["perturbation"]["drift_ratio_error"] = *d2 / *d1 - *pr;
    }
  }
  auto extrapolation = [&](const std::string& name) {
    const Log* l = get(name);
    return l ? extrapolation_metrics(*l, demos, oq0, opx, oqx) : failed_obj;
  };
  M["extrapolation"]["P2"] = extrapolation("extrapolation_P2_" + main_order);
  for (auto o : orders) {
    const std::string on = bipose::order_name(o);
    const Log* l = get("nominal_P2_" + on);
    M["orders"][on]["nominal"] = l ? spread_metrics(*l, op0, oq0, demos) : failed_obj;
    M["orders"][on]["extrapolation"] = extrapolation("extrapolation_P2_" + on);
  }
  // Unit-norm violation of the GMR quaternions before normalisation along the
  // nominal closed-loop run (its log is a valid pose file for `bipose regress`).
  M["quat_norm_violation_max"] = Json();
  if (get("nominal_P2_" + main_order)) {
    const std::string raw_path = out + "/nominal_raw_quat_norms.csv";
    R.run({"regress", models.at("P2"), "--poses", out + "/nominal_P2_" + main_order + ".csv", "--order", main_order,
           "--raw-quat-norms", "-o", raw_path},
          "raw GMR quaternion norms along the nominal run");
    const Log raw = load_log(raw_path);
    double worst = 0;
    for (const char* c : {"l_att_qnorm_raw", "r_att_qnorm_raw"})
      for (double x : raw.col(c)) worst = std::max(worst, std::fabs(x - 1.0));
    M["quat_norm_violation_max"] = worst;
  }
  // Variable impedance: nominal tracking of both policies (to the
  // demonstrations' mean), and per phase the right hand's largest deviation
  // from its unpushed run (over the push and as long again), the controller's
  // largest reaction (the change of the commanded acceleration on the unit
  // mass, N), the mean stiffness and the demonstrations' spread there.
  {
    const Log *fa = get("unperturbed_P2"), *va = get("vi_unperturbed_variable"), *fb = get("vi_perturbed_fixed"),
              *vb = get("vi_perturbed_variable");
    if (!fa || !va || !fb || !vb) {
      M["variable_impedance"] = failed_obj;
    } else {
      Json vi = Json::object();
      vi["sigma_pos_m"] = sigma;
      vi["kp_fixed_right"] = kp_fixed;
      vi["push_N"] = kViPushN;
      for (const auto& ph : phases) vi["phases_s"][ph.first] = Json::numbers({ph.second.first, ph.second.second});
      const Json nf = spread_metrics(*fa, op0, oq0, demos), nv = spread_metrics(*va, op0, oq0, demos);
      for (const std::string hand : {"left", "right"}) {
        const double f = *nf.number_at(hand + "_to_mean_rmse_m"), x = *nv.number_at(hand + "_to_mean_rmse_m");
        vi["nominal"][hand + "_fixed_m"] = f;
        vi["nominal"][hand + "_variable_m"] = x;
        vi["nominal"][hand + "_ratio"] = x / f;
      }
      const std::pair<const char*, std::pair<const Log*, const Log*>> runs[2] = {{"fixed", {fa, fb}},
                                                                                 {"variable", {va, vb}}};
      for (const auto& ph : phases) {
        const double t0 = ph.second.first, t1 = ph.second.second;
        Json r = Json::object();
        double s = 0;
        int ns = 0;
        for (std::size_t i = 0; i < right.t.size(); ++i)
          if (right.t[i] >= t0 && right.t[i] < t1) s += spread[i], ++ns;
        r["demos_spread_m"] = s / ns;
        for (const auto& [name, ab] : runs) {
          const Log &a = *ab.first, &b = *ab.second;
          const std::size_t n = std::min(a.rows, b.rows);
          const PoseSeries pa = pose(a, "r"), pb = pose(b, "r");
          const std::vector<double> k = mean_stiffness(b, "r");
          double dev = 0, react = 0, ksum = 0;
          int nk = 0;
          for (std::size_t i = 0; i < n; ++i) {
            const double t = b.t()[i];
            if (t >= t0 && t < t1 + kViPushS) {
              dev = std::max(dev, (pb.p[i] - pa.p[i]).norm());
              double r2 = 0;
              for (const char* c : {"r_acc_x", "r_acc_y", "r_acc_z"}) r2 += std::pow(b.col(c)[i] - a.col(c)[i], 2);
              react = std::max(react, std::sqrt(r2));
            }
            if (t >= t0 && t < t1) ksum += k[i], ++nk;
          }
          r[std::string(name) + "_deviation_m"] = dev;
          r[std::string(name) + "_reaction_N"] = react;
          r[std::string(name) + "_stiffness"] = ksum / nk;
        }
        r["deviation_ratio"] = *r.number_at("variable_deviation_m") / *r.number_at("fixed_deviation_m");
        vi[ph.first] = r;
      }
      const std::vector<double> k = mean_stiffness(*va, "r");
      vi["stiffness_right"]["min"] = *std::min_element(k.begin(), k.end());
      vi["stiffness_right"]["median"] = median(k);
      vi["stiffness_right"]["max"] = *std::max_element(k.begin(), k.end());
      // The profile over time, every 0.1 s: mean eigenvalue per arm and part.
      const std::size_t every = std::max<std::size_t>(1, std::size_t(std::lround(0.1 / (va->t()[1] - va->t()[0]))));
      std::vector<double> ts;
      for (std::size_t i = 0; i < va->rows; i += every) ts.push_back(va->t()[i]);
      vi["stiffness_profile"]["t"] = Json::numbers(ts);
      for (const char* arm : {"l", "r"})
        for (const char* part : {"kp", "ko"}) {
          const std::vector<double> m = mean_stiffness(*va, arm, part);
          std::vector<double> s;
          for (std::size_t i = 0; i < m.size(); i += every) s.push_back(m[i]);
          vi["stiffness_profile"][std::string(arm) + "_" + part + "_mean"] = Json::numbers(s);
        }
      const std::vector<std::string>& src = va->text.at("gain_source");
      vi["gain_source_variable_share"] =
          double(std::count(src.begin(), src.end(), std::string("variable"))) / double(src.size());
      M["variable_impedance"] = vi;
    }
  }
  for (const std::string run : {"nominal", "perturbation", "extrapolation"}) {
    const Log* f = get("fixed_point_" + run + "_P2");
    const Log* d = get((run == "nominal" ? "nominal_P2_" : run == "perturbation" ? "perturbed_P2_" : "extrapolation_P2_") + gtp);
    M["fixed_point"][run] = f && d ? agreement_metrics(*f, *d) : failed_obj;
  }
  M["perturbation_window_s"] = Json::numbers({t0p, t1p, t0r, t1r});
  Json fails = Json::array();
  for (const auto& [c, r] : R.failures) {
    Json f = Json::object();
    f["command"] = c;
    f["reason"] = r;
    fails.push(f);
  }
  M["failed_runs"] = fails;
  M["demonstrations"] = int(demos.size());
  M["states"] = std::stoi(states);
  // What the plots need besides the logs: the two areas (R row-major).
  M["areas"]["nominal"] = pose_json(op0, oq0);
  M["areas"]["extrapolation"] = pose_json(opx, oqx);
  for (const auto& b : kBlockLabels) M["block_labels"][b[0]] = b[1];
  evaluate_goals(M);
  return M;
}

void write_plot_data(const std::string& out, const Demos& dm, const Scene& sc, const Logs& logs) {
  const std::vector<Log>& demos = dm.logs;
  const Log& ref = demos[0];
  const std::string main_order = bipose::order_name(kMainOrder);
  const V3 &op0 = sc.op0, &opx = sc.opx;
  const Q &oq0 = sc.oq0, &oqx = sc.oqx;
  const DemoSpread& right = sc.right;
  const std::vector<double>& spread = sc.spread;
  auto get = [&](const std::string& name) { return find_log(logs, name); };
  const std::string plot = out + "/plot";
  fs::create_directories(plot);
  const ViewRefs refs = view_refs(ref);
  for (std::size_t i = 0; i < demos.size(); ++i) {
    V3 op;
    Q oq;
    object_pose(demos[i], op, oq);
    bipose::train::write_file_atomic(plot + "/demo_" + std::to_string(i) + ".csv", plot_view_csv(demos[i], op, oq, refs));
  }
  const std::pair<std::string, std::pair<V3, Q>> views[] = {{"nominal_P2_" + main_order, {op0, oq0}},
                                                            {"extrapolation_P2_" + main_order, {opx, oqx}},
                                                            {"perturbed_P2", {op0, oq0}},
                                                            {"perturbed_P1", {op0, oq0}}};
  for (const auto& [name, area] : views)
    if (const Log* l = get(name)) bipose::train::write_file_atomic(plot + "/" + name + ".csv", plot_view_csv(*l, area.first, area.second, refs));
  {
    std::string s = "t,spread_m\n";
    for (std::size_t i = 0; i < spread.size(); ++i) s += bipose::train::format_double(right.t[i]) + "," +
                                                         bipose::train::format_double(spread[i]) + "\n";
    bipose::train::write_file_atomic(plot + "/right_spread.csv", s);
  }
}

Figures draw_figures(const std::string& out, const std::string& scripts) {
  std::printf("[experiments] figures ...\n");
  std::fflush(stdout);
  // Debian's interpreter, where python3-numpy/matplotlib are installed (a
  // PATH python3, e.g. pyenv's, may lack them).
  const std::string python = ::access("/usr/bin/python3", X_OK) == 0 ? "/usr/bin/python3" : "python3";
  const std::string fig_list = out + "/figures.tsv";
  fs::remove(fig_list);
  const int prc = spawn({python, scripts + "/plot_experiments.py", out}, out + "/.plot.out", out + "/.plot.err");
  std::fputs(read_text(out + "/.plot.out").c_str(), stdout);
  if (prc != 0) {
    std::fputs(read_text(out + "/.plot.err").c_str(), stderr);
    throw std::runtime_error("the figures failed (" + python + " " + scripts + "/plot_experiments.py, exit " +
                             std::to_string(prc) + ")");
  }
  Figures figs;
  {
    std::istringstream ls(read_text(fig_list));
    for (std::string l; std::getline(ls, l);) {
      const std::size_t tab = l.find('\t');
      if (tab != std::string::npos) figs.emplace_back(l.substr(0, tab), l.substr(tab + 1));
    }
  }
  return figs;
}

std::string write_results(const std::string& out, const std::string& results_md, const Json& M, const Scene& sc,
                          const std::string& revision, const Figures& figs, const Runner& R,
                          const std::string& scripts) {
  const bipose::train::HostModel& hm = sc.hm;
  const std::string md = results_md.empty() ? out + "/results.md" : fs::absolute(results_md).lexically_normal().string();
  const std::string md_dir = fs::path(md).parent_path().string();
  fs::create_directories(md_dir);
  std::string fig_dir = out;
  if (fs::path(md_dir) != fs::path(out)) {  // results.md in docs/: its figures beside it
    fig_dir = md_dir + "/figures";
    fs::create_directories(fig_dir);
    for (const auto& f : figs)
      fs::copy_file(out + "/" + f.first, fig_dir + "/" + f.first, fs::copy_options::overwrite_existing);
  }
  std::vector<std::pair<std::string, std::string>> fig_rel;
  for (const auto& f : figs) fig_rel.emplace_back(fs::relative(fig_dir + "/" + f.first, md_dir).string(), f.second);
  ReportSetup setup;
  setup.force_n = kPerturbForceN;
  setup.torque_nm = kPerturbTorqueNm;
  setup.vi_push_s = kViPushS;
  setup.kp_right = hm.info.gains[1][0][0];
  setup.kv_right = hm.info.gains[1][1][0];
  setup.ko_right = hm.info.gains[1][2][0];
  const std::string out_rel = fs::path(out).lexically_relative(fs::current_path()).string();
  bipose::train::write_file_atomic(md, results_markdown(M, setup, revision, out_rel, fig_rel, R.commands,
                                  fs::exists(scripts + "/results_notes.md") ? read_text(scripts + "/results_notes.md") : ""));
  return md;
}

}  // namespace bipose::cli::exp
