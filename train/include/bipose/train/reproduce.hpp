// Host reproduction of a trained TP-GMM (dense Eigen, heap allowed): what
// `bipose regress` reports and the trainer's relevance uses, straight from the
// training result (any invertible A, both time weights, exceptions on bad
// input). Not the reference the runtime conforms to: that is the one in
// testkit/ (bipose/testkit/straightforward.hpp, which works on a model file);
// a test comparing the runtime with this one checks that the host tool and the
// runtime agree.
//
// ReproductionOrder::product_then_gmr (default, the paper's eq. 4 then GMR on the input):
//   per state k: N(mu_k, Sigma_k) = prod_j N(A_j mu_k^(j) + b_j, A_j Sigma_k^(j) A_j^T)
//   (precision A Sigma^-1 A^T when A is orthogonal, as the runtime does; else
//   the Cholesky inverse of A Sigma A^T, so A may be any invertible matrix),
//   then GMR on variable 0 at `input`.
// ReproductionOrder::gmr_then_product (pbdlib-matlab v1.0's demo_TPGMR01): GMR on the
//   frame-local input (input - b_j0) / A_j00 in every frame, output covariance
//   by the law of total covariance + reg I, each output mapped by
//   A_j(out,out), b_j(out), then the product of the P output Gaussians. Needs
//   the input row and column of every A to be decoupled (A_j0c = A_jc0 = 0).
// GMR weights are computed in the log domain; quaternion blocks named in
// `quat_blocks` (indices into xi, e.g. {4, 11}) are normalised in the output
// mean after regression.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "bipose/core/frames.hpp"
#include "bipose/core/mixture.hpp"
#include "bipose/core/model_file.hpp"
#include "bipose/core/order.hpp"
#include "bipose/train/generic.hpp"
#include "bipose/train/tpgmm.hpp"

namespace bipose::train {

/// bipose::order_from_name that throws std::runtime_error on any other text.
bipose::ReproductionOrder parse_order(const std::string& s);

/// GMR output: mean and covariance of variables 1..D-1. input_clamped: the
/// input was outside the trained range and was evaluated at its nearest end.
struct Reproduction {
  Eigen::VectorXd mu;
  Eigen::MatrixXd sigma;
  bool input_clamped = false;
};

/// The trained range of the input, frame-local in frame 0
/// (bipose::trained_input_range, core/mixture.hpp; the runtime's Model::input_range).
bipose::InputRange<double> trained_range(const TPGMM& model);

/// Product of the linearly transformed frame Gaussians for every state
/// (global frame): mu[k] (D), sigma[k] (D x D). quat_blocks: the first index
/// (in 0..D-1) of each quaternion block; frame j's transformed Gaussian is put
/// in frame 0's hemisphere per block before the product
/// (bipose::opposite_hemisphere, docs/runtime.md "Hemispheres").
void product_of_frames(const TPGMM& model, const std::vector<TaskFrame>& frames, std::vector<Eigen::VectorXd>& mu,
                       std::vector<Eigen::MatrixXd>& sigma, const std::vector<int>& quat_blocks = {});

/// GMR on variable 0 of a joint mixture at `input`; covariance by the law of
/// total covariance + reg I.
Reproduction gmr(const std::vector<double>& priors, const std::vector<Eigen::VectorXd>& mu,
                 const std::vector<Eigen::MatrixXd>& sigma, double input, double reg);

/// Mixture weights of product-then-gmr (docs/training.md "Reproduction"):
/// input_marginal (default): each component's marginal of the input in frame 0
/// (the input is observed; needs frames that leave the input apart,
/// A_0c = A_c0 = 0, else the product's marginal is used); product_marginal:
/// the marginal of the product of the frames, as pbdlib-matlab's
/// productTPGMM0 + GMR (`--compat pbdlib`), which also weighs how well the
/// frames' outputs agree.
enum class TimeWeights { input_marginal, product_marginal };

/// One reproduction step (see the header comment). frames.size() == model.P.
/// normalise = false leaves the quaternion blocks' norms as GMR gives them
/// (still hemisphere-aligned): what `bipose regress --raw-quat-norms` reports.
/// With frames that leave the input apart, an input outside trained_range
/// (mapped by frame 0's input row, A_00 t' + b_0) is clamped into it, as in
/// the runtime (docs/runtime.md).
Reproduction reproduce(const TPGMM& model, double input, const std::vector<TaskFrame>& frames, bipose::ReproductionOrder order,
                       const std::vector<int>& quat_blocks = {}, TimeWeights weights = TimeWeights::input_marginal,
                       bool normalise = true);

/// Bimanual model: the measured left/right end-effector poses and the object
/// frame of one step, aligned to the model's hemisphere references
/// (info.quat_ref[0], [1], [2]), build the task frames named by
/// info.frame_kind; returns the 14 outputs [xL, eL, xR, eR] of the attractors,
/// quaternions normalised. `t` is the GMR input (time since the start).
Reproduction reproduce_bimanual(const TPGMM& model, const bipose::ModelInfo& info, double t,
                                const bipose::Pose<double>& left, const bipose::Pose<double>& right,
                                const bipose::Pose<double>& object, bipose::ReproductionOrder order, TimeWeights weights = TimeWeights::input_marginal);

/// The task frames reproduce_bimanual uses (after hemisphere alignment).
std::vector<TaskFrame> bimanual_frames(const bipose::ModelInfo& info, const bipose::Pose<double>& left,
                                       const bipose::Pose<double>& right, const bipose::Pose<double>& object);

}  // namespace bipose::train
