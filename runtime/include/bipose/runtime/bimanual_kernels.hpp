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
// (the congruence is called for both frames). No heap, noexcept.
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

namespace bipose {
namespace rt {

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

#if BIPOSE_RT_SIMD
/// One block pair of the congruence below in 4-lane vectors: the rows of
/// T = L_IJ B_J^T are sums of L(oI + r, oJ + p) times column p of B_J, the rows of
/// M_IJ sums of B_I(r, p) times row p of T (a scalar times a vector each).
template <int oI, int nI, int oJ, int nJ, bool diagonal, class S>
BIPOSE_ALWAYS_INLINE void congruence_block_simd(const S* BI, const Lanes4<S>* colJ, const S* L, const S* base,
                                                S* M) noexcept {
  constexpr int NV = Lanes4<S>::NV, W = Lanes4<S>::W;
  Lanes4<S> T[static_cast<unsigned>(nI)];
  static_for<0, nI>([&](auto r) BIPOSE_LAMBDA_INLINE {
    const S l0 = L[pidx(oI + r, oJ)];
    static_for<0, NV>([&](auto h) BIPOSE_LAMBDA_INLINE { T[r].v[h] = l0 * colJ[0].v[h]; });
    static_for<1, nJ>([&](auto p) BIPOSE_LAMBDA_INLINE {
      const S l = L[pidx(oI + r, oJ + p)];
      static_for<0, NV>([&](auto h) BIPOSE_LAMBDA_INLINE { T[r].v[h] += l * colJ[p].v[h]; });
    });
  });
  static_for<0, nI>([&](auto r) BIPOSE_LAMBDA_INLINE {
    Lanes4<S> m;
    static_for<0, NV>([&](auto h) BIPOSE_LAMBDA_INLINE { m.v[h] = BI[r] * T[0].v[h]; });
    static_for<1, nI>([&](auto p) BIPOSE_LAMBDA_INLINE {
      const S b = BI[r + p * nI];
      static_for<0, NV>([&](auto h) BIPOSE_LAMBDA_INLINE { m.v[h] += b * T[p].v[h]; });
    });
    // Row oI + r of M from column oJ is contiguous; on the diagonal block only
    // c <= r belongs to it (the rest is the next row), and the padding lane of
    // a 3-column block is never written.
    constexpr int off = pidx(oI + r, oJ), ncols = diagonal ? r + 1 : nJ, nfull = ncols / W;
    static_for<0, nfull>([&](auto h) BIPOSE_LAMBDA_INLINE {
      vstore(M + off + h * W, vload(base + off + h * W) + m.v[h]);
    });
    static_for<nfull * W, ncols>([&](auto c) BIPOSE_LAMBDA_INLINE { M[off + c] = base[off + c] + m.v[c / W][c % W]; });
  });
}
#endif

/// M = base + A L A^T, lower triangle, for symmetric L, base and M in packed
/// lower row-major storage (15 x 15) and A = blkdiag(1, R_a, E_a, R_b, E_b):
/// per block pair (I >= J), M_IJ = base_IJ + B_I (L_IJ B_J^T). Every entry of
/// M is written exactly once, after reading the same entry of base, so base
/// may be M itself (accumulate). 948 multiply-adds.
template <class S>
inline void packed_block_congruence_acc(const BlockRotations<S>& A, const S* L, const S* base, S* M) noexcept {
  static_for<0, 5>([&](auto I) BIPOSE_LAMBDA_INLINE {
    static_for<0, I + 1>([&](auto J) BIPOSE_LAMBDA_INLINE {
      constexpr int oI = kBlockOff[I], nI = kBlockLen[I], oJ = kBlockOff[J], nJ = kBlockLen[J];
#if BIPOSE_RT_SIMD
      if constexpr (I > 0 && J > 0) {
        congruence_block_simd<oI, nI, oJ, nJ, I == J>(A.B[I], A.col[J], L, base, M);
        return;
      }
#endif
      // T = L_IJ B_J^T (nI x nJ): T(r, c) = sum_p L(oI + r, oJ + p) B_J(c, p).
      S T[static_cast<unsigned>(nI * nJ)];  // row-major
      static_for<0, nI>([&](auto r) BIPOSE_LAMBDA_INLINE {
        static_for<0, nJ>([&](auto c) BIPOSE_LAMBDA_INLINE {
          if constexpr (J == 0) {
            T[r * nJ + c] = L[pidx(oI + r, oJ + c)];
          } else {
            const S* BJ = A.B[J];
            S s = L[pidx(oI + r, oJ)] * BJ[c + 0];
            static_for<1, nJ>([&](auto p) BIPOSE_LAMBDA_INLINE { s += L[pidx(oI + r, oJ + p)] * BJ[c + p * nJ]; });
            T[r * nJ + c] = s;
          }
        });
      });
      // M(oI + r, oJ + c) = base(oI + r, oJ + c) + sum_p B_I(r, p) T(p, c); on the diagonal block only c <= r.
      static_for<0, nI>([&](auto r) BIPOSE_LAMBDA_INLINE {
        static_for<0, (I == J ? r + 1 : nJ)>([&](auto c) BIPOSE_LAMBDA_INLINE {
          if constexpr (I == 0) {
            M[pidx(oI + r, oJ + c)] = base[pidx(oI + r, oJ + c)] + T[r * nJ + c];
          } else {
            const S* BI = A.B[I];
            S s = BI[r + 0] * T[c + 0];
            static_for<1, nI>([&](auto p) BIPOSE_LAMBDA_INLINE { s += BI[r + p * nI] * T[p * nJ + c]; });
            M[pidx(oI + r, oJ + c)] = base[pidx(oI + r, oJ + c)] + s;
          }
        });
      });
    });
  });
}

/// eta += A (v + L A^T b) (= A L mu + (A L A^T) b for v = L mu), with
/// b = [0, p_a, 0, p_b, 0]: the information vector of a transformed Gaussian.
template <class S>
inline void packed_block_information_acc(const BlockRotations<S>& A, const Vec3<S>& pa,
                                                       const Vec3<S>& pb, const S* v, const S* L,
                                                       S* eta) noexcept {
  // A^T b, nonzero only in the two position blocks (1 and 3).
  S atb[2][3];
  static_for<0, 3>([&](auto c) BIPOSE_LAMBDA_INLINE {
    const S* Ra = A.B[1];
    const S* Rb = A.B[3];
    atb[0][c] = Ra[3 * c] * pa[0] + Ra[3 * c + 1] * pa[1] + Ra[3 * c + 2] * pa[2];
    atb[1][c] = Rb[3 * c] * pb[0] + Rb[3 * c + 1] * pb[1] + Rb[3 * c + 2] * pb[2];
  });
  S w[15];
  static_for<0, 15>([&](auto r) BIPOSE_LAMBDA_INLINE {
    S s = v[r];
    static_for<0, 3>([&](auto c) BIPOSE_LAMBDA_INLINE {
      s += L[pidx(r, kBlockOff[1] + c)] * atb[0][c];
      s += L[pidx(r, kBlockOff[3] + c)] * atb[1][c];
    });
    w[r] = s;
  });
  eta[0] += w[0];
  static_for<1, 5>([&](auto I) BIPOSE_LAMBDA_INLINE {
    constexpr int o = kBlockOff[I], n = kBlockLen[I];
    const S* B = A.B[I];
    static_for<0, n>([&](auto r) BIPOSE_LAMBDA_INLINE {
      S s = B[r] * w[o];
      static_for<1, n>([&](auto p) BIPOSE_LAMBDA_INLINE { s += B[r + p * n] * w[o + p]; });
      eta[o + r] += s;
    });
  });
}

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
inline bool packed_condition_on_time(S* M, const S* eta, ConditionedComponent<S>& c) noexcept {
  constexpr int n = 14;
  // Row i of Lambda_yy starts at (i+1)(i+2)/2 + 1 (the entry (1+i, 1)).
  bool ok = true;
  S uu = S(0), uv = S(0);
  static_for<0, n>([&](auto i) BIPOSE_LAMBDA_INLINE {
    S* ai = M + pidx(1 + i, 1);
    static_for<0, i>([&](auto j) BIPOSE_LAMBDA_INLINE {
      const S* aj = M + pidx(1 + j, 1);
      ai[j] = (ai[j] - dot<j>(ai, aj)) * c.inv_diag[j];
    });
    const S s = ai[i] - dot<i>(ai, ai);
    const S su = M[pidx(1 + i, 0)] - dot<i>(ai, c.u);
    const S sv = eta[1 + i] - dot<i>(ai, c.v);
    ok = ok && s > S(0) && s < S(3.0e38);
    const S d = std::sqrt(ok ? s : S(1));
    ai[i] = d;
    const S id = S(1) / d;
    c.inv_diag[i] = id;
    c.u[i] = su * id;
    c.v[i] = sv * id;
    uu += c.u[i] * c.u[i];
    uv += c.u[i] * c.v[i];
  });
  const S schur = M[0] - uu;
  if (!ok || !(schur > S(0))) return false;
  c.inv_stt = schur;
  c.mu_t = (eta[0] - uv) / schur;
  return true;
}

/// x = L^-T z in place (L from packed_condition_on_time in M), by columns of
/// L^T = rows of L, which are contiguous in packed lower storage.
template <class S>
inline void packed_back_substitute(const S* M, const ConditionedComponent<S>& c, S* x) noexcept {
  constexpr int n = 14;
  static_for<0, n>([&](auto ri) BIPOSE_LAMBDA_INLINE {
    constexpr int p = n - 1 - ri;
    const S* lp = M + pidx(1 + p, 1);
    const S xp = x[p] * c.inv_diag[p];
    x[p] = xp;
#if BIPOSE_RT_SIMD
    constexpr int W = Simd<S>::W;
    static_for<0, p / W>([&](auto h) BIPOSE_LAMBDA_INLINE {
      vstore(x + h * W, vload(x + h * W) - vload(lp + h * W) * xp);
    });
    static_for<p - p % W, p>([&](auto i) BIPOSE_LAMBDA_INLINE { x[i] -= lp[i] * xp; });
#else
    static_for<0, p>([&](auto i) BIPOSE_LAMBDA_INLINE { x[i] -= lp[i] * xp; });
#endif
  });
}

}  // namespace rt
}  // namespace bipose
