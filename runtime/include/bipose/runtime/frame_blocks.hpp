// The frames of a bimanual tick and what each does to a vector: the blocks of
// a frame's A = blkdiag([1,] R_a, E_a, R_b, E_b) and b (core/frames.hpp), one
// frame in another's coordinates, the rotation blocks as the kernels take them
// (BlockRotations for one component, LaneRotations for W components side by
// side), the frames a model's products compare, and A v + b, A v, A^T v.
#pragma once

#include "bipose/core/frames.hpp"
#include "bipose/core/linalg.hpp"
#include "bipose/core/model_file.hpp"
#include "bipose/core/quaternion.hpp"
#include "bipose/runtime/bimanual_kernels.hpp"
#include "bipose/runtime/types.hpp"

namespace bipose {
namespace rt {

/// y = a x (Transpose: a^T x) for a column-major n x n block; y may be x.
template <bool Transpose, int n, class S>
BIPOSE_ALWAYS_INLINE void block_times(const S* a, const S* x, S* y) noexcept {
  S t[unsigned(n)];
  la::static_for<0, n>([&](auto r) BIPOSE_LAMBDA_INLINE {
    auto at = [&](int p) noexcept { return Transpose ? a[p + r * n] : a[r + p * n]; };
    S s = at(0) * x[0];
    la::static_for<1, n>([&](auto p) BIPOSE_LAMBDA_INLINE { s += at(p) * x[p]; });
    t[r] = s;
  });
  la::static_for<0, n>([&](auto r) BIPOSE_LAMBDA_INLINE { y[r] = t[r]; });
}

/// Blocks of a bimanual A (frames.hpp): R, E of the pose used for the left-arm
/// variables (a) and of the one used for the right-arm variables (b), and b.
template <class S>
struct BimanualFrameBlocks {
  Mat3<S> Ra, Rb;
  Mat4<S> Ea, Eb;
  Vec3<S> pa, pb;
  Quat<S> qa, qb;  ///< the unit quaternions of Ea, Eb (E = qmatrix(q))
  void set(const Pose<S>& for_left, const Pose<S>& for_right) noexcept {
    Ra = quat_to_rotation(for_left.q);
    Ea = qmatrix(for_left.q);
    Rb = quat_to_rotation(for_right.q);
    Eb = qmatrix(for_right.q);
    pa = for_left.p;
    pb = for_right.p;
    qa = for_left.q;
    qb = for_right.q;
  }
  /// The frame with its left (bit 0) and/or right (bit 1) quaternion block
  /// negated (the hemisphere rule: E(-q) = -E(q), R(-q) = R(q)).
  void negate_quaternion_blocks(int flips) noexcept {
    if (flips & 1) {
      Ea = -Ea;
      qa = -qa;
    }
    if (flips & 2) {
      Eb = -Eb;
      qb = -qb;
    }
  }
  /// The rotation of frame 1 in frame 0's coordinates: the blocks of
  /// A_0^T A_1 (orthogonal blocks: A_0^-1 = A_0^T), A_1 with the quaternion
  /// blocks that flips negates; no offset. The blocks come from one
  /// quaternion product per arm instead of matrix products:
  /// E(a)^T E(b) = E(a* b) and R(a)^T R(b) = R(a* b) (a, b unit).
  void relative(const BimanualFrameBlocks& f0, const BimanualFrameBlocks& f1, int flips) noexcept {
    qa = qmul(qconj(f0.qa), f1.qa);
    qb = qmul(qconj(f0.qb), f1.qb);
    Ra = quat_to_rotation(qa);
    Ea = qmatrix(qa);
    Rb = quat_to_rotation(qb);
    Eb = qmatrix(qb);
    negate_quaternion_blocks(flips);
    pa.setZero();
    pb.setZero();
  }
  /// The identity frame (A = I, b = 0): a frame in its own coordinates.
  void set_identity() noexcept {
    Ra.setIdentity();
    Ea.setIdentity();
    Rb.setIdentity();
    Eb.setIdentity();
    qa = quat_identity<S>();
    qb = quat_identity<S>();
    pa.setZero();
    pb.setZero();
  }
  /// The position blocks of A^T b (R_a^T p_a, R_b^T p_b): the offset in the
  /// frame's own coordinates, as the information kernels take it. The same
  /// for A_1 and for C = A_0^T A_1 against A_0^T b_1, so a relative frame
  /// takes frame 1's.
  void local_offsets(Vec3<S>& ua, Vec3<S>& ub) const noexcept {
    block_times<true, 3>(Ra.data(), pa.data(), ua.data());
    block_times<true, 3>(Rb.data(), pb.data(), ub.data());
  }
  BlockRotations<S> rotations() const noexcept { return make_block_rotations(Ra.data(), Ea.data(), Rb.data(), Eb.data()); }
};

#if BIPOSE_RT_SOA
/// A frame's rotation blocks broadcast to the lanes of W components and,
/// with flip(), each lane's quaternion blocks negated where its component's
/// hemisphere rule says so (flips[w], as negate_quaternion_blocks).
template <class S>
struct LaneRotations {
  using L = la::Lanes<S>;
  L (*blk)[16];  // 5 blocks of storage (BimanualProductState::lane_rot)
  const L* B[5];
  explicit LaneRotations(L (*storage)[16]) noexcept : blk(storage) {}
  void fill(const BimanualFrameBlocks<S>& f) noexcept {
    const S* src[5] = {nullptr, f.Ra.data(), f.Ea.data(), f.Rb.data(), f.Eb.data()};
    B[0] = nullptr;
    for (int I = 1; I < 5; ++I) {
      for (int e = 0; e < block_size(I) * block_size(I); ++e) blk[I][e] = L(src[I][e]);
      B[I] = blk[I];
    }
  }
  /// plain's blocks with the quaternion blocks negated in the lanes where
  /// flips[w] says so; the position blocks are plain's own (not copied).
  void flip(const LaneRotations& plain, const int* flips) noexcept {
    B[0] = nullptr;
    B[1] = plain.B[1];
    B[3] = plain.B[3];
    for (int b = 0; b < 2; ++b) {
      L sign(S(1));
      for (int w = 0; w < L::W; ++w) sign.set(w, (flips[w] & (1 << b)) != 0 ? S(-1) : S(1));
      const int I = 2 + 2 * b;
      for (int e = 0; e < 16; ++e) blk[I][e] = plain.blk[I][e] * sign;
      B[I] = blk[I];
    }
  }
};

#endif

/// The first partner and the first object frame of a model (-1: none):
/// the frames the hemisphere rule compares.
struct FirstFrames {
  int partner = -1, object = -1;
};
template <class M>
inline FirstFrames first_frames(const M& m) noexcept {
  FirstFrames f;
  for (int j = 0; j < m.P; ++j) {
    if (m.kind[j] == FrameKind::partner && f.partner < 0) f.partner = j;
    if (m.kind[j] == FrameKind::object && f.object < 0) f.object = j;
  }
  return f;
}

/// out = A v + b for the block-diagonal A of a bimanual frame and
/// b = [.., pa, 0, pb, 0]; N entries, O = 1 with time first (left as it is).
template <int N, int O, class S>
inline void block_affine(const BimanualFrameBlocks<S>& f, const S* v, S* out) noexcept {
  using VecNN = Eigen::Matrix<S, N, 1>;
  Eigen::Map<const VecNN> vv(v);
  Eigen::Map<VecNN> o(out);
  using bimanual::output_offset;
  if (O == 1) o[0] = vv[0];
  o.template segment<3>(O + output_offset(0)).noalias() = f.Ra * vv.template segment<3>(O + output_offset(0)) + f.pa;
  o.template segment<4>(O + output_offset(1)).noalias() = f.Ea * vv.template segment<4>(O + output_offset(1));
  o.template segment<3>(O + output_offset(2)).noalias() = f.Rb * vv.template segment<3>(O + output_offset(2)) + f.pb;
  o.template segment<4>(O + output_offset(3)).noalias() = f.Eb * vv.template segment<4>(O + output_offset(3));
}

/// out = A v (Transpose: A^T v) for the rotation blocks of a bimanual frame
/// (14 outputs, no time); out may be v.
template <bool Transpose, class S>
inline void block_rotate(const BimanualFrameBlocks<S>& f, const S* v, S* out) noexcept {
  block_times<Transpose, 3>(f.Ra.data(), v + bimanual::kLeftPos - 1, out + bimanual::kLeftPos - 1);
  block_times<Transpose, 4>(f.Ea.data(), v + bimanual::kLeftQuat - 1, out + bimanual::kLeftQuat - 1);
  block_times<Transpose, 3>(f.Rb.data(), v + bimanual::kRightPos - 1, out + bimanual::kRightPos - 1);
  block_times<Transpose, 4>(f.Eb.data(), v + bimanual::kRightQuat - 1, out + bimanual::kRightQuat - 1);
}

}  // namespace rt
}  // namespace bipose
