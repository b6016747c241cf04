// Fixed-size kernels of the bimanual product-then-gmr tick (D = 15, time at
// index 0, blocks [t | xL(3) | eL(4) | xR(3) | eR(4)]), on PACKED LOWER
// ROW-MAJOR symmetric storage: entry (r, c) of a symmetric matrix lives at
// pidx(r, c) = r (r + 1) / 2 + c for c <= r (and at pidx(c, r) otherwise).
// Rows of the lower triangle are contiguous, so Cholesky dot products run over
// contiguous memory and no per-tick unpacking to a full matrix is needed.
//
// Every loop bound is a compile-time constant and static_for unrolls it
// completely: the index arithmetic folds away, leaving loads and
// multiply-adds (the tick's cost is dominated by loop overhead otherwise:
// the inner trip counts are 1 to 14). The kernels themselves are plain
// inline functions, so a size-optimised build keeps one copy of each
// (the congruence is called for both frames). No heap, noexcept. Their
// definitions are in bimanual_kernels_impl.hpp (see below).
//
// On x86-64 (SSE2 is part of the base ISA) the congruence and the back
// substitution use 16-byte vectors through GCC/Clang vector extensions: 2
// doubles or 4 floats per operation, no -march flag needed. Elsewhere
// (Cortex-M, or with -DBIPOSE_NO_SIMD) the same kernels run in scalar code;
// the two differ only in the association of sums (rounding, ~1e-16 relative in
// double). The Cholesky's dot products stay scalar: each row's entries are
// read right after they are stored, and a 16-byte load of two fresh 8-byte
// stores cannot be forwarded from the store buffer (measured slower in double).
#pragma once

#include <cmath>
#include <cstring>
#include <type_traits>

#include "bipose/runtime/types.hpp"

// The unrolled bodies must be inlined for the indices to fold into constants
// (GCC declines to inline the larger ones on its own, especially at -Os).
#if defined(__GNUC__)
#define BIPOSE_ALWAYS_INLINE __attribute__((always_inline)) inline
#define BIPOSE_LAMBDA_INLINE __attribute__((always_inline))
#else
#define BIPOSE_ALWAYS_INLINE inline
#define BIPOSE_LAMBDA_INLINE
#endif

#if defined(__SSE2__) && defined(__GNUC__) && !defined(BIPOSE_NO_SIMD)
#define BIPOSE_RT_SIMD 1
#else
#define BIPOSE_RT_SIMD 0
#endif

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
/// One 16-byte vector of S: W lanes.
template <class S>
struct Simd;
template <>
struct Simd<double> {
  typedef double V __attribute__((vector_size(16)));
  static constexpr int W = 2;
};
template <>
struct Simd<float> {
  typedef float V __attribute__((vector_size(16)));
  static constexpr int W = 4;
};

/// Unaligned load / store (memcpy: no aliasing or alignment assumption; one
/// movupd / movups).
template <class S>
BIPOSE_ALWAYS_INLINE typename Simd<S>::V vload(const S* p) noexcept {
  typename Simd<S>::V v;
  std::memcpy(&v, p, sizeof v);
  return v;
}
template <class S>
BIPOSE_ALWAYS_INLINE void vstore(S* p, const typename Simd<S>::V& v) noexcept {
  std::memcpy(p, &v, sizeof v);
}

/// A 3- or 4-vector zero-padded to 4 lanes: 2 vectors of double, 1 of float.
template <class S>
struct Lanes4 {
  static constexpr int W = Simd<S>::W, NV = 4 / W;
  typename Simd<S>::V v[static_cast<unsigned>(NV)];
};
#endif

/// Index of (r, c) in packed lower row-major storage (symmetric: any order).
constexpr int pidx(int r, int c) noexcept { return r >= c ? r * (r + 1) / 2 + c : c * (c + 1) / 2 + r; }

template <int I>
using Int = std::integral_constant<int, I>;

/// f(Int<B>{}), f(Int<B+1>{}), ..., f(Int<E-1>{}): a loop unrolled at compile time.
template <int B, int E, class F>
BIPOSE_ALWAYS_INLINE void static_for(F&& f) noexcept {
  if constexpr (B < E) {
    f(Int<B>{});
    static_for<B + 1, E>(f);
  }
}

/// sum_{p < N} a[p] b[p] with two interleaved partial sums: a fixed, documented
/// association (deterministic), and pairs of adjacent products the compiler
/// can issue as one 2-wide SIMD operation (SSE2 doubles).
template <int N, class S>
BIPOSE_ALWAYS_INLINE S dot(const S* a, const S* b) noexcept {
  if constexpr (N == 0) {
    return S(0);
  } else if constexpr (N == 1) {
    return a[0] * b[0];
  } else {
    S s0 = a[0] * b[0], s1 = a[1] * b[1];
    static_for<1, N / 2>([&](auto h) BIPOSE_LAMBDA_INLINE {
      s0 += a[2 * h] * b[2 * h];
      s1 += a[2 * h + 1] * b[2 * h + 1];
    });
    if constexpr (N % 2 == 1) s0 += a[N - 1] * b[N - 1];
    return s0 + s1;
  }
}

/// The five variable blocks of the bimanual data vector: offsets and sizes.
constexpr int kBlockOff[5] = {0, 1, 4, 8, 11};
constexpr int kBlockLen[5] = {1, 3, 4, 3, 4};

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
  static_for<1, 5>([&](auto I) BIPOSE_LAMBDA_INLINE {
    constexpr int n = kBlockLen[I];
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
/// lower row-major storage (15 x 15) and A = blkdiag(1, R_a, E_a, R_b, E_b):
/// per block pair (I >= J), M_IJ = base_IJ + B_I (L_IJ B_J^T). Every entry of
/// M is written exactly once, after reading the same entry of base, so base
/// may be M itself (accumulate). 948 multiply-adds.
template <class S>
BIPOSE_RT_KERNEL void packed_block_congruence_acc(const BlockRotations<S>& A, const S* L, const S* base,
                                                  S* M) noexcept;

/// eta += A (v + L A^T b) (= A L mu + (A L A^T) b for v = L mu), with
/// b = [0, p_a, 0, p_b, 0]: the information vector of a transformed Gaussian.
template <class S>
BIPOSE_RT_KERNEL void packed_block_information_acc(const BlockRotations<S>& A, const Vec3<S>& pa,
                                                   const Vec3<S>& pb, const S* v, const S* L, S* eta) noexcept;

/// Conditioning of one component's product on t, from its joint precision
/// (packed lower, 15 x 15, time 0) and information vector, IN PLACE: the
/// output block Lambda_yy (rows/cols 1..14) is overwritten by its Cholesky
/// factor L, u = L^-1 Lambda_yt and v = L^-1 eta_y are computed in the same
/// sweep (fused forward solves). Then
///   1/Sigma_tt = Lambda_tt - u.u (the Schur complement), mu_t = (eta_t - u.v) Sigma_tt,
///   y(t) = L^-T (v - u t).
/// Returns false when Lambda_yy or the Schur complement is not SPD in S.
template <class S>
struct ConditionedComponent {
  S inv_diag[14];
  S u[14], v[14];
  S inv_stt, mu_t;
};

template <class S>
BIPOSE_RT_KERNEL bool packed_condition_on_time(S* M, const S* eta, ConditionedComponent<S>& c) noexcept;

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
