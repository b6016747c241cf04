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
  std::string name;  // the variables' common stem (l_att_p, l_att_q, ...)
  int first = 0, size = 0;
};

/// Output variables 1..D-1 grouped by name stem (the name without its last character).
std::vector<OutputBlock> output_blocks(const TPGMM& model);

struct FrameRelevance {
  std::vector<std::string> frames;  // frame kind names, model order
  std::vector<OutputBlock> blocks;
  std::vector<double> t;
  // [time][block][frame]
  std::vector<std::vector<std::vector<double>>> weight, reg_share;
};

/// The time step of `bipose inspect --frame-relevance / --gain-profile` and of
/// the experiments' relevance summary when none is given [s].
constexpr double kDefaultProfileStep = 0.05;

/// Relevance at each time of `t`. Throws std::runtime_error on a model
/// without outputs or with a singular conditional covariance.
FrameRelevance frame_relevance(const TPGMM& model, const bipose::ModelInfo& info, const std::vector<double>& t);
/// Times 0, step, ... up to the end of the model's time span (the largest
/// state time mean plus two of its standard deviations).
std::vector<double> relevance_times(const TPGMM& model, double step);

/// JSON: definition, frames, blocks, t, weight[block][frame][time], reg_share likewise.
std::string relevance_json(const FrameRelevance& r);
/// CSV: t, then w_<block>_<frame> for every block and frame.
std::string relevance_csv(const FrameRelevance& r);

}  // namespace bipose::train
