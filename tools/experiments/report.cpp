#include "report.hpp"

#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <functional>

#include "analysis.hpp"
#include "bipose/core/order.hpp"

namespace bipose::cli::exp {

namespace {

std::string fmt(const char* f, ...) __attribute__((format(printf, 1, 2)));
std::string fmt(const char* f, ...) {
  char buf[512];
  va_list ap;
  va_start(ap, f);
  std::vsnprintf(buf, sizeof buf, f, ap);
  va_end(ap);
  return buf;
}

struct Goal {
  std::string metric, goal;
  std::function<bool(double)> check;  // empty: reported only
  std::string source;
};

/// The goals: the paper's claims are qualitative; every threshold is this
/// project's, with where it comes from.
std::vector<Goal> goals() {
  const double P = kNominalPosRmseMaxM, A = kNominalAngMaxDeg;
  auto le = [](double x) { return [x](double v) { return v <= x; }; };
  auto ge = [](double x) { return [x](double v) { return v >= x; }; };
  auto near = [](double c, double tol) { return [c, tol](double v) { return std::fabs(v - c) <= tol; }; };
  std::vector<Goal> g = {
      {"nominal.P2.left_to_mean_rmse_m", fmt("<= %g", P), le(P),
       "project: the former 1 cm nominal tolerance, now against the demonstrations' mean (their own spread is several cm)"},
      {"nominal.P2.right_to_mean_rmse_m", fmt("<= %g", P), le(P), "as above"},
      {"nominal.P2.left_to_mean_ang_deg", fmt("<= %g", A), le(A), "project: the former 2 degree tolerance, against the mean"},
      {"nominal.P2.right_to_mean_ang_deg", fmt("<= %g", A), le(A), "as above"},
      {"nominal.P2.left_in_envelope_share", ">= 0.9", ge(0.9),
       "project: a demonstration lies inside its +-2 sigma band 95% of the time (normal spread); 0.9 leaves room "
       "for 4 demonstrations' noisy sigma"},
      {"nominal.P2.right_in_envelope_share", ">= 0.9", ge(0.9), "as above"},
      {"nominal.P2.left_pos_rmse_m", "reported", {}, "against demonstration 1 alone: includes its own stroke variation"},
      {"nominal.P2.right_pos_rmse_m", "reported", {}, "as above"},
      {"nominal.P2.left_ang_err_deg", "reported", {}, "as above"},
      {"nominal.P2.right_ang_err_deg", "reported", {}, "as above"},
      {"nominal.P2.left_demos_to_mean_rmse_m", "reported", {}, "the demonstrations' own spread, for scale"},
      {"nominal_loo.P2.left_to_mean_rmse_m", "reported", {}, "model without the last demonstration, in its area"},
      {"nominal_loo.P2.right_to_mean_rmse_m", "reported", {}, "as above"},
      {"nominal_loo.P2.left_in_envelope_share", "reported", {}, "as above"},
      {"perturbation.P2.left_shift_ratio", ">= 0.8", ge(0.8),
       "paper (Fig. 4): with P = 2 the left arm follows the pushed right arm; 0.8 is this project's 'follows'"},
      {"perturbation.P1.left_shift_ratio", "<= 0.2 (abs)", near(0, 0.2),
       "paper: with P = 1 it keeps its course; 0.2 is this project's 'does not follow'"},
      {"perturbation.drift_ratio_P2_P1", "<= 0.7", le(0.7),
       "paper (Fig. 5): P = 2 keeps the relative orientation better; with a rigid grip both hands weigh the "
       "partner alike and the quasi-static bound is 1 / (1 + w) >= 0.5; 0.7 is this project's"},
      {"perturbation.drift_ratio_error", "<= 0.1 (abs)", near(0, 0.1),
       "project: measured minus the frame relevance's quasi-static prediction; the model explains the drift"},
      {"perturbation.P2.rel_orient_drift_rad", "reported", {}, ""},
      {"perturbation.P1.rel_orient_drift_rad", "reported", {}, "= T / Ko when nothing follows"},
      {"extrapolation.P2.left_yaw_offset_rad", "-0.785 +- 0.1", near(-0.785, 0.1),
       "paper (Fig. 6): the orientation turns with the area (-45 degrees); 0.1 rad is this project's"},
      {"extrapolation.P2.right_yaw_offset_rad", "-0.785 +- 0.1", near(-0.785, 0.1), "as above"},
      {"extrapolation.P2.left_ang_err_obj_deg", "<= 3", le(3),
       "paper (Fig. 7): in the new area frame the motion is the demonstrated one; 3 degrees is this project's"},
      {"extrapolation.P2.right_ang_err_obj_deg", "<= 3", le(3), "as above"},
      {"frame_relevance.torque_window.l_att_p.partner", "reported", {}, "partner weight, left position, formation phase"},
      {"frame_relevance.start_mark.l_att_p.partner", "reported", {}, "the same at the start mark"},
      {"variable_impedance.nominal.left_ratio", "1 +- 0.1", near(1, 0.1),
       "issue of the variable gains: nominal tracking (RMSE to the demonstrations' mean) equal within 10%"},
      {"variable_impedance.nominal.right_ratio", "1 +- 0.1", near(1, 0.1), "as above"},
      {"variable_impedance.varied.deviation_ratio", "reported", {},
       "variable / fixed deviation of the right hand under the push where the demonstrations varied"},
      {"variable_impedance.agreed.deviation_ratio", "reported", {}, "the same where they agreed"},
      {"quat_norm_violation_max", "(0, 0.05)", [](double v) { return v > 0 && v < 0.05; },
       "project: measured at all, and the GMR quaternions stay near unit norm"},
  };
  // The fixed-point runtime in the loop against the double one (docs/fixed-point.md).
  constexpr double kFixedPosMaxMm = 0.1, kFixedAngMaxDeg = 0.05;
  for (const char* run : {"nominal", "perturbation", "extrapolation"}) {
    const bool first = std::string(run) == "nominal";
    g.push_back({std::string("fixed_point.") + run + ".att_pos_max_mm", fmt("<= %g", kFixedPosMaxMm), le(kFixedPosMaxMm),
                 first ? "project: the fixed-point runtime's closed loop agrees with the double one (worst tick, both arms)"
                       : "as above"});
    g.push_back({std::string("fixed_point.") + run + ".att_ang_max_deg", fmt("<= %g", kFixedAngMaxDeg),
                 le(kFixedAngMaxDeg), "as above"});
  }
  return g;
}

double num(const Json& M, const std::string& path) {
  const double* v = M.number_at(path);
  return v ? *v : std::nan("");
}

std::string cell(const Json& r, const std::string& key, const char* f) {
  const double* v = r.number_at(key);
  return v ? fmt(f, *v) : "failed";
}

/// Whether a metric was measured on logs that cover the task (analysis.hpp,
/// put_coverage): the "covers_task" of its nearest enclosing object that has
/// one; a metric derived from several runs (a ratio beside them) needs every
/// run of its top-level group to cover it.
bool whole_task(const Json& M, const std::string& metric) {
  for (std::string path = metric; path.find('.') != std::string::npos;) {
    path.resize(path.rfind('.'));
    const Json* obj = M.at(path);
    if (obj != nullptr && obj->has("covers_task")) return covers_task(*obj);
  }
  const std::function<bool(const Json&)> all = [&](const Json& j) {
    if (j.has("covers_task") && !covers_task(j)) return false;
    for (const auto& [k, v] : j.members())
      if (!all(v)) return false;
    return true;
  };
  const Json* group = M.at(metric.substr(0, metric.find('.')));
  return group == nullptr || all(*group);
}

}  // namespace

void evaluate_goals(Json& M) {
  Json rows = Json::array();
  for (const Goal& g : goals()) {
    Json r = Json::object();
    r["metric"] = g.metric;
    r["goal"] = g.goal;
    r["source"] = g.source;
    const double* v = M.number_at(g.metric);
    r["value"] = v ? Json(*v) : Json();
    r["met"] = !g.check ? Json() : Json::boolean(v != nullptr && g.check(*v) && whole_task(M, g.metric));
    rows.push(r);
  }
  M["goals"] = rows;
}

std::string results_markdown(const Json& M, const ReportSetup& S, const std::string& revision,
                             const std::string& out_rel,
                             const std::vector<std::pair<std::string, std::string>>& figures,
                             const std::vector<std::string>& commands, const std::string& notes) {
  std::vector<std::string> L;
  L.push_back("# Results (generated by `bipose experiments`; do not edit)");
  L.push_back("");
  L.push_back("Generated from git revision " + revision + " by `bash scripts/run.sh` (= `bipose experiments -o " +
              out_rel + "`), " + fmt("%.0f", num(M, "demonstrations")) + " demonstrations, K = " +
              fmt("%.0f", num(M, "states")) + ", in " + fmt("%.0f", num(M, "wall_time_s")) +
              " s. Headline experiments use the **" + M.at("order")->string() + "** order (both orders side by side below).");
  L.push_back("");
  L.push_back("| metric | value | goal | met | where the threshold comes from |");
  L.push_back("|---|---|---|---|---|");
  for (const Json& r : M.at("goals")->items()) {
    const std::string name = r.at("metric")->string(), goal = r.at("goal")->string(), src = r.at("source")->string();
    const double* v = r.number_at("value");
    if (!v) {
      L.push_back("| `" + name + "` | n/a | " + goal + " | | " + src + " |");
      continue;
    }
    const Json& met = *r.at("met");
    const std::string mark = met.kind() != Json::Kind::boolean ? "" : met.truth() ? "yes" : "**no**";
    L.push_back("| `" + name + "` | " + fmt("%.4g", *v) + " | " + goal + " | " + mark + " | " + src + " |");
  }
  L.push_back("");
  L.push_back("## Both reproduction orders");
  L.push_back("");
  L.push_back(
      "| order | nominal L/R pos RMSE to the demonstrations' mean [m] | nominal L/R ang to the mean [deg] | "
      "extrapolation L/R yaw offset [rad] | extrapolation L/R ang in object [deg] |");
  L.push_back("|---|---|---|---|---|");
  const std::string ptg = bipose::order_name(bipose::ReproductionOrder::product_then_gmr),
                    gtp = bipose::order_name(bipose::ReproductionOrder::gmr_then_product);
  for (const std::string& order : {ptg, gtp}) {
    const Json* r = M.at("orders." + order);
    if (r == nullptr) continue;
    const Json& n = *r->at("nominal");
    const Json& e = *r->at("extrapolation");
    L.push_back("| " + order + " | " + cell(n, "left_to_mean_rmse_m", "%.4f") + " / " +
                cell(n, "right_to_mean_rmse_m", "%.4f") + " | " + cell(n, "left_to_mean_ang_deg", "%.2f") + " / " +
                cell(n, "right_to_mean_ang_deg", "%.2f") + " | " + cell(e, "left_yaw_offset_rad", "%.3f") + " / " +
                cell(e, "right_yaw_offset_rad", "%.3f") + " | " + cell(e, "left_ang_err_obj_deg", "%.2f") + " / " +
                cell(e, "right_ang_err_obj_deg", "%.2f") + " |");
  }
  {
    const double ea = num(M, "orders." + ptg + ".extrapolation.left_ang_err_obj_deg") +
                      num(M, "orders." + ptg + ".extrapolation.right_ang_err_obj_deg");
    const double eb = num(M, "orders." + gtp + ".extrapolation.left_ang_err_obj_deg") +
                      num(M, "orders." + gtp + ".extrapolation.right_ang_err_obj_deg");
    if (std::isfinite(ea) && std::isfinite(eb)) {
      const std::string better = ea <= eb ? ptg : gtp;
      L.push_back("");
      if (std::fmax(ea, eb) <= 1.1 * std::fmin(ea, eb))
        L.push_back("On extrapolation both orders generalise equally well here: summed orientation error in the " +
                    fmt("object frame %.2f deg (", ea) + ptg + fmt(") and %.2f deg (", eb) + gtp +
                    "), within 10% of each other.");
      else
        L.push_back("On extrapolation, **" + better + "** generalises better here: summed orientation error in the " +
                    fmt("object frame %.2f deg against %.2f deg.", std::fmin(ea, eb), std::fmax(ea, eb)));
      L.push_back("");
    }
  }
  const Json& failed = *M.at("failed_runs");
  if (!failed.items().empty()) {
    L.insert(L.end(), {"", "## Runs that failed", ""});
    for (const Json& f : failed.items())
      L.push_back("- `bipose " + f.at("command")->string() + "`: " + f.at("reason")->string());
    L.push_back("");
  }
  const double t0p = M.at("perturbation_window_s")->items()[0].number(),
               t1p = M.at("perturbation_window_s")->items()[1].number(),
               t0r = M.at("perturbation_window_s")->items()[2].number(),
               t1r = M.at("perturbation_window_s")->items()[3].number();
  L.push_back("## Perturbation");
  L.push_back("");
  L.push_back(fmt("A force of %.0f N along -x2 on the right end-effector from t = %.2f s to %.2f s, then a torque of "
                  "%.0f Nm about x3 from %.2f s to %.2f s (separate windows, so the following and the orientation "
                  "keeping are measured apart). ",
                  S.force_n, t0p, t1p, S.torque_nm, t0r, t1r) +
              fmt("The right arm's controller is the paper's virtual unit mass (Kp = %g, Kv = %g), so these are the "
                  "forces that move it by F/Kp = %.0f cm and turn it by T/Ko = %.2f rad when nothing else reacts (the "
                  "paper's Fig. 4 and 5 show perturbations of this size). ",
                  S.kp_right, S.kv_right, S.force_n / S.kp_right * 100, S.torque_nm / S.ko_right) +
              "Applied through the controller (the virtual unit mass and inertia), as the paper does.");
  L.push_back("");
  const auto& blocks = kBlockLabels;
  if (const Json* fr = M.at("frame_relevance")) {
    L.insert(L.end(), {"## Frame relevance", "",
                       "Partner-frame weight of each output block of the P = 2 model (`bipose inspect "
                       "--frame-relevance`, definition in docs/training.md \"Frame relevance\"; the object frame's "
                       "weight is 1 minus it), averaged over each phase, with the share of the training "
                       "regularisation in the conditional variance (mean over the two frames); `frame_relevance` in "
                       "metrics.json, figure below.",
                       ""});
    std::string h = "| phase | t [s] | ", sep = "|---|---|";
    for (int b = 0; b < 4; ++b) {
      h += std::string(blocks[b][1]) + (b < 3 ? " | " : " |");
      sep += "---|";
    }
    L.push_back(h);
    L.push_back(sep);
    for (const char* ph : {"start_mark", "force_window", "torque_window", "end_mark"}) {
      std::string label = ph;
      for (char& c : label)
        if (c == '_') c = ' ';
      const auto& span = fr->at(std::string("phases_s.") + ph)->items();
      std::string row = "| " + label + fmt(" | %.1f-%.1f | ", span[0].number(), span[1].number());
      for (int b = 0; b < 4; ++b)
        row += fmt("%.2f (reg %.0f%%)", num(*fr, std::string(ph) + "." + blocks[b][0] + ".partner"),
                   100 * num(*fr, std::string(ph) + "." + blocks[b][0] + ".reg_share")) +
               (b < 3 ? " | " : " |");
      L.push_back(row);
    }
    L.push_back("");
    const double wl = num(*fr, "torque_window.l_att_q.partner"), wr = num(*fr, "torque_window.r_att_q.partner");
    const double* r = M.number_at("perturbation.drift_ratio_P2_P1");
    L.push_back(
        "At the marks every demonstration is at the same place in the area, so the object frame is as precise as the "
        "grip and both weigh about half. Between them the strokes differ in the area while the grip is rigid, and the "
        "partner frame takes over. **Quasi-static drift.** Under the torque on the right hand the left attractor turns "
        "with the right hand by wL (partner weight of the left orientation) and the right attractor with the left hand "
        "by wR; at rest the relative drift is (1 - wL) / (1 - wL wR) of P = 1's. " +
        fmt("With the torque window's weights wL = %.2f, wR = %.2f: predicted %.2f, measured ", wl, wr,
            num(*fr, "predicted_drift_ratio")) +
        (r ? fmt("%.2f", *r) : std::string("None")) +
        " (max over the run). The grip is rigid, so both hands vary alike in the area and wL = wR = w: the prediction "
        "is 1 / (1 + w), at best 1/2. The measurement lies above it because the pair is not at rest: with both "
        "attractors following the other hand, the common turn is held only by the object frame's weight, keeps growing "
        "over the 1.5 s window, and each hand lags its attractor by Kw/Ko times that speed (notes below).");
    L.push_back("");
  }
  const Json* vi = M.at("variable_impedance");
  if (vi != nullptr && !vi->has("failed")) {
    auto v = [&](const std::string& k) { return num(*vi, k); };
    L.insert(L.end(), {"## Variable impedance", ""});
    L.push_back(fmt("The P = 2 model with the stiffness from the attractor covariance (`bipose sim --gains variable "
                    "--sigma-pos %.4g`, policy in docs/runtime.md \"Variable impedance\"; the other parameters at "
                    "their defaults) against its fixed gains. ",
                    v("sigma_pos_m")) +
                fmt("The reference deviation is calibrated so that the right arm's median stiffness over the task "
                    "equals its fixed gain (%g 1/s^2): the runs differ in where the stiffness is, not in its level. ",
                    v("kp_fixed_right")) +
                fmt("A %g N push (controller mode, along -x2, %g s) on the right arm in the window where the "
                    "demonstrations' right hands varied most and in the one where they agreed most "
                    "(`variable_impedance` in metrics.json).",
                    v("push_N"), S.vi_push_s));
    L.push_back("");
    L.push_back(fmt("Nominal tracking, RMSE to the demonstrations' mean: left %.2f mm fixed, %.2f mm variable (ratio "
                    "%.2f); right %.2f / %.2f mm (ratio %.2f). ",
                    1000 * v("nominal.left_fixed_m"), 1000 * v("nominal.left_variable_m"), v("nominal.left_ratio"),
                    1000 * v("nominal.right_fixed_m"), 1000 * v("nominal.right_variable_m"),
                    v("nominal.right_ratio")) +
                fmt("Right-arm stiffness over the variable run: %.0f to %.0f 1/s^2 (median %.0f); the policy's own "
                    "gains on %.1f%% of the ticks.",
                    v("stiffness_right.min"), v("stiffness_right.max"), v("stiffness_right.median"),
                    100 * v("gain_source_variable_share")));
    L.push_back("");
    L.push_back("| phase | t [s] | demos' spread [mm] | stiffness fixed / variable [1/s^2] | deviation fixed / variable "
                "[mm] | ratio | controller reaction fixed / variable [N] |");
    L.push_back("|---|---|---:|---:|---:|---:|---:|");
    for (const std::string ph : {"varied", "agreed"}) {
      const auto& span = vi->at("phases_s." + ph)->items();
      L.push_back("| " + ph + fmt(" | %.2f-%.2f | %.1f | %.0f / %.0f | %.1f / %.1f | %.2f | %.1f / %.1f |",
                                  span[0].number(), span[1].number(), 1000 * v(ph + ".demos_spread_m"),
                                  v(ph + ".fixed_stiffness"), v(ph + ".variable_stiffness"),
                                  1000 * v(ph + ".fixed_deviation_m"), 1000 * v(ph + ".variable_deviation_m"),
                                  v(ph + ".deviation_ratio"), v(ph + ".fixed_reaction_N"),
                                  v(ph + ".variable_reaction_N")));
    }
    L.push_back("");
    L.push_back(fmt("The variable stiffness in the agreed phase is %.2f times that in the varied phase, while the "
                    "demonstrations' spread differs by %.1f times. ",
                    v("agreed.variable_stiffness") / v("varied.variable_stiffness"),
                    v("varied.demos_spread_m") / std::fmax(v("agreed.demos_spread_m"), 1e-9)) +
                "The attractor covariance is the product of the two frames' Gaussians: the partner frame (the rigid "
                "grip) is precise in every phase, so the fused covariance, and with it the stiffness, follows the area "
                "frame's spread only as far as the product lets it (frame relevance above).");
    L.push_back("");
  }
  if (const Json* fp = M.at("fixed_point")) {
    L.insert(L.end(),
             {"## Fixed-point runtime in the loop", "",
              "The P = 2 model's nominal, perturbed (the pushes above) and extrapolated reproductions with the "
              "fixed-point runtime in the closed loop (`bipose sim --runtime fixed`, `fx::ReproducerQ`, "
              "docs/fixed-point.md), against the same runs with the double runtime, both in gmr-then-product (the "
              "fixed-point runtime's order). Worst difference over every tick and both arms (`fixed_point` in "
              "metrics.json).",
              "",
              "| run | attractor position [mm] | attractor orientation [deg] | end-effector position [mm] | "
              "end-effector orientation [deg] |",
              "|---|---:|---:|---:|---:|"});
    for (const std::string run : {"nominal", "perturbation", "extrapolation"}) {
      const Json* r = fp->at(run);
      if (r == nullptr || r->has("failed")) {
        L.push_back("| " + run + " | failed | | | |");
        continue;
      }
      L.push_back("| " + run + fmt(" | %.4f | %.5f | %.4f | %.5f |", num(*r, "att_pos_max_mm"),
                                   num(*r, "att_ang_max_deg"), num(*r, "ee_pos_max_mm"), num(*r, "ee_ang_max_deg")));
    }
    L.push_back("");
  }
  L.insert(L.end(), {"## Figures", ""});
  for (const auto& [path, caption] : figures) L.insert(L.end(), {"### " + caption, "", "![" + caption + "](" + path + ")", ""});
  L.insert(L.end(), {"## Commands of this run", "", "```"});
  for (const std::string& c : commands) L.push_back("bipose " + c);
  L.insert(L.end(), {"```", ""});
  if (!notes.empty()) L.push_back(notes);
  std::string s;
  for (std::size_t i = 0; i < L.size(); ++i) s += L[i] + (i + 1 < L.size() ? "\n" : "");
  return s;
}

}  // namespace bipose::cli::exp
