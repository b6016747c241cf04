// Frame relevance of a trained TP-GMM over time (docs/training.md "Frame
// relevance"): how much each task frame decides each output block.
//
// For state k, frame j and output block b (consecutive variables sharing a
// name stem, e.g. l_att_px..l_att_pz), Lambda_jkb is the precision of the
// block conditioned on the input (variable 0), frame-local. Its trace is
// unchanged by the frames' orthogonal A, so the relevance is a property of
// the model alone:
//   r_jkb = tr(Lambda_jkb) / sum_i tr(Lambda_ikb),
//   w_jb(t) = sum_k h_k(t) r_jkb,
// h_k(t) the GMR weights of product-then-gmr (each state's marginal of t in
// frame 0). With isotropic covariances r_jkb is exactly the share of frame
// j's prediction in the product's mean (the sensitivity of the fused
// attractor to that frame); otherwise it is the direction average weighted
// by precision. Also the share of the conditional variance that is the
// training regularisation, reg * dim / tr(Sigma_jkb), mixed the same way.
#pragma once

#include <string>
#include <vector>

#include "bipose/core/model_file.hpp"
#include "bipose/train/tpgmm.hpp"

namespace bipose::train {

struct OutputBlock {
  std::string name;  // the variables' common stem (l_att_p, l_att_q, ...), unique among the blocks
  int first = 0, size = 0;
};

/// Output variables 1..D-1 grouped by name stem (the name without its last
/// character). A stem that already names an earlier block (x1, y1, x2) gets
/// the index of its first variable ("x_3"), so block names are unique.
std::vector<OutputBlock> output_blocks(const TPGMM& model);

struct FrameRelevance {
  std::vector<std::string> frames;  // frame names (model_io.hpp frame_name), model order, unique
  std::vector<OutputBlock> blocks;
  std::vector<double> t;
  // [time][block][frame]
  std::vector<std::vector<std::vector<double>>> weight, reg_share;
};

/// The time step of `bipose inspect --frame-relevance / --gain-profile` and of
/// the experiments' relevance summary when none is given [s], and its range.
constexpr double kDefaultProfileStep = 0.05;
constexpr double kMinProfileStep = 1e-3;
constexpr double kMaxProfileStep = 10.0;
/// Most rows (times) of a profile: a step finer than the trained range allows
/// for this many is widened (ProfileTimes::widened). 10^4 rows is the whole
/// range of a 10 s demonstration at the finest step.
constexpr std::size_t kMaxProfileRows = 10001;

/// The times of a profile: the multiples of `step` inside the model's trained
/// input range (trained_range, reproduce.hpp: frame 0's marginal of the
/// input), or its centre alone when no multiple falls inside; at most
/// kMaxProfileRows of them, the step widened to the range / (kMaxProfileRows - 1)
/// when `step` would give more.
struct ProfileTimes {
  std::vector<double> t;
  double begin = 0, end = 0;  // the trained range
  double step = 0;            // the step of t
  bool widened = false;       // step is wider than the one asked for
};
/// Throws std::runtime_error for a step outside [kMinProfileStep,
/// kMaxProfileStep] or a trained range that is not finite.
ProfileTimes profile_times(const TPGMM& model, double step);

/// The times of a profile as text: six significant digits, more when the
/// range is far from 0 (t = 1e5 + 0.05 k), so no two rows print one time.
std::vector<std::string> format_times(const std::vector<double>& t);

/// Relevance at each time of `t`. Throws std::runtime_error on a model
/// without outputs or with a singular conditional covariance.
FrameRelevance frame_relevance(const TPGMM& model, const bipose::ModelInfo& info, const std::vector<double>& t);
/// profile_times(model, step).t.
std::vector<double> relevance_times(const TPGMM& model, double step);

/// JSON: definition, frames, blocks, t, weight[block][frame][time], reg_share likewise.
std::string relevance_json(const FrameRelevance& r);
/// CSV: t, then w_<block>_<frame> for every block and frame.
std::string relevance_csv(const FrameRelevance& r);

}  // namespace bipose::train
