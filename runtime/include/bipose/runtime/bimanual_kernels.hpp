// Fixed-size kernels of the bimanual ticks: the congruence A L A^T and the
// information vector of a frame whose A is block-diagonal orthogonal,
// A = blkdiag([1,] R_a, E_a, R_b, E_b) (the bimanual frames, frames.hpp), on
// packed lower symmetric storage (core/linalg.hpp), and the conditioning of
// one component's product on t (product-then-gmr). Two layouts: with the time
// block first (T0 = 1: D = 15, blocks [t | xL(3) | eL(4) | xR(3) | eR(4)],
// product-then-gmr) and without it (T0 = 0: the 14 outputs,
// gmr-then-product). The factorisation and solves are the kernel layer's
// (la::cholesky<14, 1> etc.); only the block structure lives here.
//
// Every loop bound is a compile-time constant and static_for unrolls it
// completely: the index arithmetic folds away, leaving loads and
// multiply-adds (the tick's cost is dominated by loop overhead otherwise:
// the inner trip counts are 1 to 14). The kernels themselves are plain
// inline functions, so a size-optimised build keeps one copy of each
// (the congruence is called for both frames). On x86-64 product-then-gmr
// runs W components at once instead (structure of arrays: the lanes_*
// kernels on la::Lanes, with the same block structure and arithmetic); the
// congruence of one component (gmr-then-product) uses 16-byte vectors within
// its blocks (BIPOSE_RT_SIMD). Each kernel is declared here with its lanes
// twin beside it; the definitions are in bimanual_kernels_impl.hpp, in the
// same order (see below).
#pragma once

#include <cmath>
#include <cstring>
#include <type_traits>

#include "bipose/core/linalg.hpp"
#include "bipose/runtime/types.hpp"

// Header-only (default): the four kernels below are inline and compiled in
// every translation unit that ticks a bimanual model. With
// BIPOSE_RUNTIME_COMPILED_KERNELS (set by linking bipose::runtime_kernels)
// they are only declared here and compiled once per scalar type in
// runtime/src/bimanual_kernels.cpp: the same source, minutes less compile
// time for a project with many such translation units. The inline namespace
// gives each variant (header/compiled, vector/scalar) its own symbols, so
// objects built either way link together without clashing.
#if defined(BIPOSE_RUNTIME_COMPILED_KERNELS)
#define BIPOSE_RT_KERNEL
#if BIPOSE_RT_SIMD
#define BIPOSE_RT_KERNEL_NS compiled_simd
#else
#define BIPOSE_RT_KERNEL_NS compiled_scalar
#endif
#else
#define BIPOSE_RT_KERNEL inline
#if BIPOSE_RT_SIMD
#define BIPOSE_RT_KERNEL_NS header_simd
#else
#define BIPOSE_RT_KERNEL_NS header_scalar
#endif
#endif

namespace bipose {
namespace rt {
inline namespace BIPOSE_RT_KERNEL_NS {

#if BIPOSE_RT_SIMD
using la::Simd;
using la::vload;
using la::vstore;

/// A 3- or 4-vector zero-padded to 4 lanes: 2 vectors of double, 1 of float.
template <class S>
struct Lanes4 {
  static constexpr int W = Simd<S>::W, NV = 4 / W;
  typename Simd<S>::V v[static_cast<unsigned>(NV)];
};
#endif

using la::Int;
using la::pidx;
using la::static_for;

/// The variable blocks of the bimanual data vector (core/frames.hpp).
using bimanual::block_offset;
using bimanual::block_size;

/// Rotation blocks of a block-diagonal orthogonal A = blkdiag(1, R_a, E_a,
/// R_b, E_b) as column-major arrays (Eigen's storage): block 1 is R_a, 2 E_a,
/// 3 R_b, 4 E_b; block 0 is the time identity and has no array.
template <class S>
struct BlockRotations {
  const S* B[5];
#if BIPOSE_RT_SIMD
  Lanes4<S> col[5][4];  // col[I][p] = column p of block I, zero-padded (I >= 1)
#endif
};

/// The rotation blocks of one frame (column-major R_a, E_a, R_b, E_b), padded
/// for the vector kernels once per tick, not once per component.
template <class S>
BlockRotations<S> make_block_rotations(const S* Ra, const S* Ea, const S* Rb, const S* Eb) noexcept {
  BlockRotations<S> A;
  A.B[0] = nullptr;
  A.B[1] = Ra;
  A.B[2] = Ea;
  A.B[3] = Rb;
  A.B[4] = Eb;
#if BIPOSE_RT_SIMD
  static_for<1, bimanual::kBlockCount>([&](auto I) BIPOSE_LAMBDA_INLINE {
    constexpr int n = block_size(I);
    static_for<0, n>([&](auto p) BIPOSE_LAMBDA_INLINE {
      S c[4] = {S(0), S(0), S(0), S(0)};
      static_for<0, n>([&](auto r) BIPOSE_LAMBDA_INLINE { c[r] = A.B[I][r + p * n]; });
      std::memcpy(A.col[I][p].v, c, sizeof c);
    });
  });
#endif
  return A;
}

/// M = base + A L A^T, lower triangle, for symmetric L, base and M in packed
/// lower row-major storage and A = blkdiag([1,] R_a, E_a, R_b, E_b): 15 x 15
/// with the time block (T0 = 1), 14 x 14 without (T0 = 0). Per block pair
/// (I >= J), M_IJ = base_IJ + B_I (L_IJ B_J^T). Every entry of M is written
/// exactly once, after reading the same entry of base, so base may be M
/// itself (accumulate). 866 multiplications with T0 = 1.
template <int T0, class S>
BIPOSE_RT_KERNEL void packed_block_congruence_acc(const BlockRotations<S>& A, const S* L, const S* base,
                                                  S* M) noexcept;

#if BIPOSE_RT_SOA
/// packed_block_congruence_acc (T0 = 1) for W components at once (la::Lanes,
/// structure of arrays): B[I] holds each lane's rotation block I (I >= 1),
/// signs of the hemisphere rule included.
template <class S>
BIPOSE_RT_KERNEL void lanes_block_congruence_acc(const la::Lanes<S>* const* B, const la::Lanes<S>* L,
                                                 const la::Lanes<S>* base, la::Lanes<S>* M) noexcept;
#endif

/// eta += A (v + L u) with u = A^T b = [0, u_a, 0, u_b, 0] (= A L mu +
/// (A L A^T) b for v = L mu): the information vector of a transformed
/// Gaussian. u is the frame's offset in its own coordinates
/// (BimanualFrameBlocks::local_offsets), the same for every component.
template <class S>
BIPOSE_RT_KERNEL void packed_block_information_acc(const BlockRotations<S>& A, const Vec3<S>& ua,
                                                   const Vec3<S>& ub, const S* v, const S* L, S* eta) noexcept;

#if BIPOSE_RT_SOA
/// packed_block_information_acc for W components at once, B as
/// lanes_block_congruence_acc's.
template <class S>
BIPOSE_RT_KERNEL void lanes_block_information_acc(const la::Lanes<S>* const* B, const Vec3<S>& ua,
                                                  const Vec3<S>& ub, const la::Lanes<S>* v, const la::Lanes<S>* L,
                                                  la::Lanes<S>* eta) noexcept;
#endif

/// Conditioning of one component's product on t, from its joint precision
/// (packed lower, 15 x 15, time 0) and information vector, IN PLACE: the
/// output block Lambda_yy (rows/cols 1..14) is overwritten by its Cholesky
/// factor L, u = L^-1 Lambda_yt and v = L^-1 eta_y in the same sweep
/// (la::cholesky<14, 1>). Then
///   1/Sigma_tt = Lambda_tt - u.u (the Schur complement), y(t) = L^-T (v - u t).
/// The product's own mean of t is not formed: the GMR weights come from the
/// model's time marginal (docs/runtime.md "Time weights").
/// Returns false when Lambda_yy or the Schur complement is not SPD in S.
/// S may be la::Lanes (W components at once), as for the solves below.
template <class S>
struct ConditionedComponent {
  S inv_diag[bimanual::kOutputs];
  S u[bimanual::kOutputs], v[bimanual::kOutputs];
  S inv_stt;
};

template <class S>
BIPOSE_RT_KERNEL bool packed_condition_on_time(S* M, const S* eta, ConditionedComponent<S>& c) noexcept;

/// packed_condition_on_time at a known t, when only y(t) is wanted (a
/// component whose product changes every tick): factors Lambda_yy in place
/// as above and z = L^-1 (eta_y - Lambda_yt t) into z (la::condition_at_first),
/// so y(t) = L^-T z by packed_back_substitute; c.u, c.v and c.inv_stt are
/// not formed. Returns false when Lambda_yy is not SPD in S.
template <class S>
BIPOSE_RT_KERNEL bool packed_condition_at_time(S* M, const S* eta, la::scalar_of<S> t, ConditionedComponent<S>& c,
                                               S* z) noexcept;

/// x = L^-T z in place (L from packed_condition_on_time in M), by columns of
/// L^T = rows of L, which are contiguous in packed lower storage.
template <class S>
BIPOSE_RT_KERNEL void packed_back_substitute(const S* M, const ConditionedComponent<S>& c, S* x) noexcept;

}  // BIPOSE_RT_KERNEL_NS
}  // namespace rt
}  // namespace bipose

#if !defined(BIPOSE_RUNTIME_COMPILED_KERNELS)
#include "bipose/runtime/bimanual_kernels_impl.hpp"
#endif
