// Evaluation of a loaded Model at one input (docs/runtime.md): the bimanual
// entry regress_bimanual, which aligns the poses, builds the frames and runs
// the model's order (bimanual_product_then_gmr.hpp,
// bimanual_gmr_then_product.hpp), and the generic path evaluate (generic.hpp).
// Workspaces are in workspace.hpp, the steps by concept in the headers
// regression_steps.hpp lists, the kernels in core/linalg.hpp and
// bimanual_kernels.hpp.
#pragma once

#include <cstddef>

#include "bipose/core/frames.hpp"
#include "bipose/core/mixture.hpp"
#include "bipose/runtime/bimanual_gmr_then_product.hpp"
#include "bipose/runtime/bimanual_product_then_gmr.hpp"
#include "bipose/runtime/covariance.hpp"
#include "bipose/runtime/frame_blocks.hpp"
#include "bipose/runtime/generic.hpp"
#include "bipose/runtime/gmr.hpp"
#include "bipose/runtime/hemisphere.hpp"
#include "bipose/runtime/model.hpp"
#include "bipose/runtime/types.hpp"
#include "bipose/runtime/workspace.hpp"

namespace bipose {

/// Open-loop regression of a bimanual model for measured poses with unit
/// quaternions (tick() normalises them; the frames' blocks are orthogonal
/// only then), hemisphere alignment to the model references included: out[14] = [x^L, e^L, x^R, e^R]
/// of the attractors, quaternions unit. Frame 2 (object) is cached in ws until
/// the object pose changes (exact comparison). Returns numerical_failure if a
/// product is not SPD in working precision (out untouched), bad_schema for a
/// non-bimanual model, no_model if none is loaded. A t outside the model's
/// trained range (Model::input_range) is regressed at the nearest end of the
/// range and returns time_clamped, with valid outputs (docs/runtime.md). With
/// cov (opt-in) it also computes the attractors' covariance (covariance.hpp);
/// cov->valid says whether it did.
template <class S, int D_MAX, int K_MAX, int P_MAX, class Cov = NoCovariance>
inline Status regress_bimanual(const Model<S, D_MAX, K_MAX, P_MAX>& m, Workspace<S, K_MAX>& ws,
                               S t_in, const Pose<S>& left_in, const Pose<S>& right_in, const Pose<S>& object_in,
                               S* out, Cov cov = Cov{}) noexcept {
  static_assert(D_MAX >= bimanual::D, "bimanual models need D_MAX >= 15");
  constexpr int O = bimanual::D - 1;
  constexpr bool kCov = kWithCovariance<Cov>;
  static_assert(!kCov || std::is_same<Cov, CovarianceWorkspace<S, K_MAX>*>::value,
                "cov: a CovarianceWorkspace<S, K_MAX>* of the model's capacity, or NoCovariance");
  if constexpr (kCov)
    if (cov != nullptr) cov->valid = false;
  if (!m.loaded()) return Status::no_model;
  if (m.info.schema != Schema::bimanual) return Status::bad_schema;
  bool clamped = false;
  const S t = clamp_input(t_in, m.input_range, clamped);
  // Hemisphere alignment to the model's references (left block, right block, object).
  Pose<S> left = left_in, right = right_in, object = object_in;
  left.q = rt::align_to_reference(left.q, m.quat_ref[0]);
  right.q = rt::align_to_reference(right.q, m.quat_ref[1]);
  object.q = rt::align_to_reference(object.q, m.quat_ref[2]);
  rt::BimanualFrameBlocks<S> partner, obj;
  partner.set(right, left);  // left-arm variables seen from the right end-effector, and vice versa
  obj.set(object, object);
  S* x = ws.out;
  const bool ok = m.order == ReproductionOrder::product_then_gmr
                      ? rt::regress_product_then_gmr(m, ws.product, t, partner, obj, object, x, cov)
                      : rt::regress_gmr_then_product(m, ws.gmr_first, t, partner, obj, x, cov);
  if (!ok) return Status::numerical_failure;
  if constexpr (kCov)
    if (cov != nullptr && !rt::project_rotation_covariance(x, *cov)) return Status::numerical_failure;
  if (!rt::normalise_quaternion_blocks(m, x)) return Status::numerical_failure;
  for (int i = 0; i < O; ++i) out[i] = x[i];
  if constexpr (kCov)
    if (cov != nullptr) cov->valid = true;
  return clamped ? Status::time_clamped : Status::ok;
}

}  // namespace bipose
