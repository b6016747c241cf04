// The hemisphere rule (docs/runtime.md "Hemispheres"): q and -q are one
// rotation, so the poses are aligned to the model's references, and where two
// frames' predictions of a quaternion block lie in opposite hemispheres one
// frame's block is negated. A frame's prediction of the quaternions has its
// W-lanes variant (la::Lanes, the structure-of-arrays tick) beside it.
#pragma once

#include "bipose/core/frames.hpp"
#include "bipose/core/quaternion.hpp"
#include "bipose/runtime/frame_blocks.hpp"
#include "bipose/runtime/types.hpp"

namespace bipose {
namespace rt {

/// q or -q, whichever lies in ref's hemisphere; on the boundary (q . ref == 0)
/// the sign making the first non-zero component positive, so that q and -q
/// always give the same result.
template <class S>
inline Quat<S> align_to_reference(const Quat<S>& q, const Quat<S>& ref) noexcept {
  const S d = q.dot(ref);
  if (d < S(0)) return -q;
  if (d > S(0)) return q;
  for (int c = 0; c < 4; ++c) {
    if (q[c] < S(0)) return -q;
    if (q[c] > S(0)) return q;
  }
  return q;
}

/// E mu of both arms' quaternion blocks for frame blocks f and a frame-local
/// mean mu (D = 15, time first): the frame's prediction of the quaternions.
template <class S>
inline void transformed_quaternion_means(const BimanualFrameBlocks<S>& f, const S* mu, Quat<S>* out) noexcept {
  // Unrolled: Eigen's 4 x 4 product is a call per entry at -Os.
  block_times<false, 4>(f.Ea.data(), mu + bimanual::kLeftQuat, out[0].data());
  block_times<false, 4>(f.Eb.data(), mu + bimanual::kRightQuat, out[1].data());
}

#if BIPOSE_RT_SOA
/// E mu of both quaternion blocks for W components (mu: Model::lane_quat_mu's
/// lanes), E from rotation blocks 2 and 4 of R: out[0..4) left, [4..8) right.
template <class S>
BIPOSE_ALWAYS_INLINE void lane_quaternion_means(const LaneRotations<S>& R, const la::Lanes<S>* mu,
                                                la::Lanes<S>* out) noexcept {
  using L = la::Lanes<S>;
  for (int b = 0; b < 2; ++b) {
    const L* E = R.blk[2 + 2 * b];
    const L* m = mu + 4 * b;
    for (int r = 0; r < 4; ++r) out[4 * b + r] = E[r] * m[0] + E[r + 4] * m[1] + E[r + 8] * m[2] + E[r + 12] * m[3];
  }
}

#endif

/// The hemisphere rule (opposite_hemisphere) between two frames' predictions
/// of the two quaternion blocks (a[0], a[1] against b[0], b[1], each a
/// contiguous 4-vector): bit 0 set if the left blocks lie in opposite
/// hemispheres, bit 1 for the right. Symmetric in a and b.
template <class S>
inline int hemisphere_flips(const S* a_left, const S* a_right, const S* b_left, const S* b_right) noexcept {
  return (opposite_hemisphere(a_left, b_left) ? 1 : 0) | (opposite_hemisphere(a_right, b_right) ? 2 : 0);
}

/// Negates the left (bit 0) / right (bit 1) quaternion block of a 14-output vector.
template <class S>
inline void negate_quaternion_outputs(int flips, S* out) noexcept {
  for (int c = 0; c < 4; ++c) {
    if (flips & 1) out[bimanual::kLeftQuat - 1 + c] = -out[bimanual::kLeftQuat - 1 + c];
    if (flips & 2) out[bimanual::kRightQuat - 1 + c] = -out[bimanual::kRightQuat - 1 + c];
  }
}

}  // namespace rt
}  // namespace bipose
