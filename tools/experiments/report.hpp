// The goals of the paper's experiments and docs/results.md, from metrics.json.
#pragma once

#include <string>
#include <utility>
#include <vector>

#include "json.hpp"

namespace bipose::cli::exp {

/// The bimanual model's output blocks (the stems of its variable names, as
/// `bipose inspect --frame-relevance` names them) and how the report calls them.
constexpr const char* kBlockLabels[4][2] = {{"l_att_p", "left position"},
                                            {"l_att_q", "left orientation"},
                                            {"r_att_p", "right position"},
                                            {"r_att_q", "right orientation"}};

/// Parameters of the perturbation and variable-impedance runs the report
/// describes (the pipeline's constants, cmd_experiments.cpp).
struct ReportSetup {
  double force_n = 0, torque_nm = 0, vi_push_s = 0;
  double kp_right = 0, ko_right = 0, kv_right = 0;  ///< the right arm's fixed gains
};

/// Adds "goals" to M: every goal row with its metric, value (or null), goal,
/// met (true, false, or null when reported only) and source.
void evaluate_goals(Json& M);

/// docs/results.md: the goal table, the orders, perturbation, frame relevance,
/// variable impedance, fixed point, the figures (name, caption; relative to
/// md's directory) and the commands of the run, then `notes` (markdown).
/// revision: "`abc1234`", with " (with uncommitted changes)" when so.
std::string results_markdown(const Json& M, const ReportSetup& setup, const std::string& revision,
                             const std::string& out_rel,
                             const std::vector<std::pair<std::string, std::string>>& figures,
                             const std::vector<std::string>& commands, const std::string& notes);

}  // namespace bipose::cli::exp
