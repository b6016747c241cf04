// Rigid poses and the bimanual task parameters of the paper (section V-A).
//
// Pose: position p (metres, world frame W) and unit quaternion q ([w,x,y,z],
// maps pose-frame vectors into W). compose(a, b) is "b expressed in a, seen
// from W": p = a.p + R(a.q) b.p, q = a.q * b.q.
//
// Bimanual data vector (D = 15, index 0 = time):
//   xi = [t, xL(3), eL(4), xR(3), eR(4)]
// Frame 1 "partner": b = [0, xR, 0, xL, 0],
//   A = blkdiag(1, R(eR), E(eR), R(eL), E(eL))   (measured poses at the step)
// Frame 2 "object" (sweep area o_p, o_q): b = [0, o_p, 0, o_p, 0],
//   A = blkdiag(1, R(o_q), E(o_q), R(o_q), E(o_q))
// Every A here is orthogonal (rotation and unit-quaternion blocks), which is
// what the runtime's fast path relies on (precision A Lambda A^T).
#pragma once

#include "bipose/core/eigen.hpp"

#include "bipose/core/quaternion.hpp"

namespace bipose {

/// An Eigen vector and matrix of run-time size up to DMAX (a compile-time
/// maximum: one instantiation serves any D <= DMAX and never allocates; with
/// DMAX = Eigen::Dynamic, Eigen's heap types).
template <typename S, int DMAX>
using VecN = Eigen::Matrix<S, Eigen::Dynamic, 1, 0, DMAX, 1>;
template <typename S, int DMAX>
using MatN = Eigen::Matrix<S, Eigen::Dynamic, Eigen::Dynamic, 0, DMAX, DMAX>;

template <typename S>
struct Pose {
  Vec3<S> p = Vec3<S>::Zero();
  Quat<S> q = quat_identity<S>();
};

template <typename S>
inline Pose<S> compose(const Pose<S>& a, const Pose<S>& b) noexcept {
  Pose<S> c;
  c.p = a.p + qrotate(a.q, b.p);
  c.q = qmul(a.q, b.q);
  return c;
}

template <typename S>
inline Pose<S> inverse(const Pose<S>& a) noexcept {
  Pose<S> c;
  c.q = qconj(a.q);
  c.p = -qrotate(c.q, a.p);
  return c;
}

/// Layout of the bimanual data vector: the one block table. Every consumer
/// (the kernels, the covariance, the fixed point, the host replay, `bipose
/// schema --json`) reads offsets, sizes and kinds from here.
namespace bimanual {
enum class BlockKind : unsigned char { time, position, quaternion };
struct Block {
  int offset;  ///< first variable of the block in xi
  int size;
  BlockKind kind;
};
constexpr const char* block_kind_name(BlockKind k) noexcept {
  return k == BlockKind::time ? "time" : (k == BlockKind::position ? "position" : "quaternion");
}
constexpr int kBlockCount = 5;
constexpr Block kBlocks[kBlockCount] = {{0, 1, BlockKind::time},
                                        {1, 3, BlockKind::position},
                                        {4, 4, BlockKind::quaternion},
                                        {8, 3, BlockKind::position},
                                        {11, 4, BlockKind::quaternion}};
constexpr int block_offset(int b) noexcept { return kBlocks[b].offset; }
constexpr int block_size(int b) noexcept { return kBlocks[b].size; }
/// Block indices: the time, then left position and quaternion, then right.
enum BlockIndex : int { kTimeBlock = 0, kLeftPosBlock, kLeftQuatBlock, kRightPosBlock, kRightQuatBlock };
constexpr int D = kBlocks[kBlockCount - 1].offset + kBlocks[kBlockCount - 1].size;
constexpr int kTime = kBlocks[kTimeBlock].offset;
constexpr int kLeftPos = kBlocks[kLeftPosBlock].offset;
constexpr int kLeftQuat = kBlocks[kLeftQuatBlock].offset;
constexpr int kRightPos = kBlocks[kRightPosBlock].offset;
constexpr int kRightQuat = kBlocks[kRightQuatBlock].offset;
constexpr int kOutputs = D - kBlocks[kTimeBlock].size;  ///< xi without t: what GMR on time gives
/// The outputs (xi without t): output block b (0 left pos, 1 left quat, 2
/// right pos, 3 right quat) is variable block b + 1, shifted by the time.
constexpr int kOutputBlockCount = kBlockCount - 1;
constexpr int output_offset(int b) noexcept { return kBlocks[b + 1].offset - kBlocks[kTimeBlock].size; }
constexpr int output_size(int b) noexcept { return kBlocks[b + 1].size; }
static_assert(kTime == 0 && kBlocks[kTimeBlock].size == 1, "time is the first variable, the GMR input");
constexpr bool blocks_contiguous() noexcept {
  for (int b = 1; b < kBlockCount; ++b)
    if (kBlocks[b].offset != kBlocks[b - 1].offset + kBlocks[b - 1].size) return false;
  return true;
}
static_assert(blocks_contiguous(), "the blocks tile xi");
}  // namespace bimanual

/// A task frame xi_W = A xi_local + b of fixed size D (the bimanual frames).
template <typename S, int D>
struct Frame {
  Eigen::Matrix<S, D, D> A = Eigen::Matrix<S, D, D>::Identity();
  Eigen::Matrix<S, D, 1> b = Eigen::Matrix<S, D, 1>::Zero();
};

/// A generic task frame xi_W = A xi_local + b, A any invertible D x D matrix,
/// D chosen at run time up to D_MAX: the runtime's generic path (fixed
/// capacity, no heap) and, with D_MAX = Eigen::Dynamic, the trainer's.
template <class S, int D_MAX = Eigen::Dynamic>
struct TaskFrame {
  MatN<S, D_MAX> A;
  VecN<S, D_MAX> b;
};

/// A = blkdiag(1, R(qa), E(qa), R(qb), E(qb)), b = [0, pa, 0, pb, 0]: the
/// left-arm blocks use pose a, the right-arm blocks pose b.
template <typename S>
inline Frame<S, bimanual::D> bimanual_frame(const Pose<S>& for_left, const Pose<S>& for_right) noexcept {
  using namespace bimanual;
  Frame<S, D> f;
  f.A.setZero();
  f.A(kTime, kTime) = S(1);
  f.A.template block<3, 3>(kLeftPos, kLeftPos) = quat_to_rotation(for_left.q);
  f.A.template block<4, 4>(kLeftQuat, kLeftQuat) = qmatrix(for_left.q);
  f.A.template block<3, 3>(kRightPos, kRightPos) = quat_to_rotation(for_right.q);
  f.A.template block<4, 4>(kRightQuat, kRightQuat) = qmatrix(for_right.q);
  f.b.setZero();
  f.b.template segment<3>(kLeftPos) = for_left.p;
  f.b.template segment<3>(kRightPos) = for_right.p;
  return f;
}

/// Frame 1 "partner": the left arm's variables seen from the right end-effector
/// and vice versa (measured poses).
template <typename S>
inline Frame<S, bimanual::D> partner_frame(const Pose<S>& left, const Pose<S>& right) noexcept {
  return bimanual_frame(right, left);
}

/// Frame 2 "object": both arms seen from the sweep area.
template <typename S>
inline Frame<S, bimanual::D> object_frame(const Pose<S>& object) noexcept {
  return bimanual_frame(object, object);
}

/// Task parameters of one step: P = 2 -> {partner, object}; P = 1 -> {object}
/// (the paper's ablation). Returns the number of frames written.
template <typename S>
inline int bimanual_task_frames(int P, const Pose<S>& left, const Pose<S>& right, const Pose<S>& object,
                                Frame<S, bimanual::D>* out) noexcept {
  if (P == 2) {
    out[0] = partner_frame(left, right);
    out[1] = object_frame(object);
    return 2;
  }
  if (P == 1) {
    out[0] = object_frame(object);
    return 1;
  }
  return 0;
}

}  // namespace bipose
