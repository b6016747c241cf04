// Definitions of the unrolled kernels declared in bimanual_kernels.hpp, by
// concept (congruence, information vector, conditioning), each kernel's
// scalar and lanes variants side by side.
// Included by that header (inline, header-only: the default), or compiled
// once per scalar type in runtime/src/bimanual_kernels.cpp when
// BIPOSE_RUNTIME_COMPILED_KERNELS is defined (target bipose::runtime_kernels;
// docs/runtime.md "Compile time").
#pragma once

#include "bipose/core/limits.hpp"
#include "bipose/runtime/bimanual_kernels.hpp"

namespace bipose {
namespace rt {
inline namespace BIPOSE_RT_KERNEL_NS {

// --- Congruence M = base + A L A^T: one block pair in plain arithmetic on V
// (S, or la::Lanes<S>), the same pair in 4-lane vectors, then the kernels
// for one component and for W on the lanes.

/// Block pair (I, J) of M = base + A L A^T (packed_block_congruence_acc) in
/// plain arithmetic on V: S for one component, or la::Lanes for W components
/// side by side (the structure-of-arrays tick; B then holds each lane's
/// rotation blocks, signs of the hemisphere rule included). B[I]: block I's
/// column-major rotation (I >= 1).
template <int T0, int I, int J, class V>
BIPOSE_ALWAYS_INLINE void congruence_pair(const V* const* B, const V* L, const V* base, V* M) noexcept {
  constexpr int first = 1 - T0;
  constexpr int oI = block_offset(I) - first, nI = block_size(I), oJ = block_offset(J) - first, nJ = block_size(J);
  // T = L_IJ B_J^T (nI x nJ): T(r, c) = sum_p L(oI + r, oJ + p) B_J(c, p).
  V T[static_cast<unsigned>(nI * nJ)];  // row-major
  static_for<0, nI>([&](auto r) BIPOSE_LAMBDA_INLINE {
    static_for<0, nJ>([&](auto c) BIPOSE_LAMBDA_INLINE {
      if constexpr (J == 0) {
        T[r * nJ + c] = L[pidx(oI + r, oJ + c)];
      } else {
        const V* BJ = B[J];
        V s = L[pidx(oI + r, oJ)] * BJ[c + 0];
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
        const V* BI = B[I];
        V s = BI[r + 0] * T[c + 0];
        static_for<1, nI>([&](auto p) BIPOSE_LAMBDA_INLINE { s += BI[r + p * nI] * T[p * nJ + c]; });
        M[pidx(oI + r, oJ + c)] = base[pidx(oI + r, oJ + c)] + s;
      }
    });
  });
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

template <int T0, class S>
BIPOSE_RT_KERNEL void packed_block_congruence_acc(const BlockRotations<S>& A, const S* L, const S* base, S* M) noexcept {
  static_assert(T0 == 0 || T0 == 1, "with (1) or without (0) the time block");
  constexpr int first = 1 - T0;  // without time: blocks 1..4, shifted down by one
  static_for<first, 5>([&](auto I) BIPOSE_LAMBDA_INLINE {
    static_for<first, I + 1>([&](auto J) BIPOSE_LAMBDA_INLINE {
#if BIPOSE_RT_SIMD
      if constexpr (I > 0 && J > 0) {
        constexpr int oI = block_offset(I) - first, nI = block_size(I), oJ = block_offset(J) - first, nJ = block_size(J);
        congruence_block_simd<oI, nI, oJ, nJ, I == J>(A.B[I], A.col[J], L, base, M);
        return;
      }
#endif
      congruence_pair<T0, I, J>(A.B, L, base, M);
    });
  });
}

/// M = base + A L A^T, every block pair in plain arithmetic on V (above).
template <int T0, class V>
BIPOSE_ALWAYS_INLINE void congruence_lanes(const V* const* B, const V* L, const V* base, V* M) noexcept {
  constexpr int first = 1 - T0;
  static_for<first, 5>([&](auto I) BIPOSE_LAMBDA_INLINE {
    static_for<first, I + 1>([&](auto J) BIPOSE_LAMBDA_INLINE { congruence_pair<T0, I, J>(B, L, base, M); });
  });
}

#if BIPOSE_RT_SOA
template <class S>
BIPOSE_RT_KERNEL void lanes_block_congruence_acc(const la::Lanes<S>* const* B, const la::Lanes<S>* L,
                                                 const la::Lanes<S>* base, la::Lanes<S>* M) noexcept {
  congruence_lanes<1>(B, L, base, M);
}
#endif

// --- Information vector eta += A (v + L u): one component, W on the lanes.

/// eta += A (v + L u) (packed_block_information_acc) in plain arithmetic
/// on V, as congruence_pair.
template <class V, class S>
BIPOSE_ALWAYS_INLINE void information_acc(const V* const* B, const Vec3<S>& ua, const Vec3<S>& ub, const V* v,
                                          const V* L, V* eta) noexcept {
  V w[bimanual::D];  // v + L u, u nonzero only in the two position blocks (1 and 3)
  static_for<0, bimanual::D>([&](auto r) BIPOSE_LAMBDA_INLINE {
    V s = v[r];
    static_for<0, 3>([&](auto c) BIPOSE_LAMBDA_INLINE {
      s += L[pidx(r, block_offset(bimanual::kLeftPosBlock) + c)] * ua[c];
      s += L[pidx(r, block_offset(bimanual::kRightPosBlock) + c)] * ub[c];
    });
    w[r] = s;
  });
  eta[0] += w[0];
  static_for<1, bimanual::kBlockCount>([&](auto I) BIPOSE_LAMBDA_INLINE {
    constexpr int o = block_offset(I), n = block_size(I);
    const V* BI = B[I];
    static_for<0, n>([&](auto r) BIPOSE_LAMBDA_INLINE {
      V s = BI[r] * w[o];
      static_for<1, n>([&](auto p) BIPOSE_LAMBDA_INLINE { s += BI[r + p * n] * w[o + p]; });
      eta[o + r] += s;
    });
  });
}

template <class S>
BIPOSE_RT_KERNEL void packed_block_information_acc(const BlockRotations<S>& A, const Vec3<S>& ua,
                                                       const Vec3<S>& ub, const S* v, const S* L,
                                                       S* eta) noexcept {
  information_acc(A.B, ua, ub, v, L, eta);
}

#if BIPOSE_RT_SOA
template <class S>
BIPOSE_RT_KERNEL void lanes_block_information_acc(const la::Lanes<S>* const* B, const Vec3<S>& ua,
                                                  const Vec3<S>& ub, const la::Lanes<S>* v, const la::Lanes<S>* L,
                                                  la::Lanes<S>* eta) noexcept {
  information_acc(B, ua, ub, v, L, eta);
}
#endif

// --- Conditioning on t and the back substitution (S or la::Lanes<S>).

template <class S>
BIPOSE_NOINLINE BIPOSE_RT_KERNEL bool packed_condition_on_time(S* M, const S* eta, ConditionedComponent<S>& c) noexcept {
  constexpr int n = bimanual::kOutputs;
  S schur;
  if (!la::condition_on_first<n>(M, eta, n, c.inv_diag, c.u, c.v, schur, static_cast<S*>(nullptr))) return false;
  c.inv_stt = schur;
  return true;
}

template <class S>
BIPOSE_NOINLINE BIPOSE_RT_KERNEL bool packed_condition_at_time(S* M, const S* eta, la::scalar_of<S> t,
                                                               ConditionedComponent<S>& c, S* z) noexcept {
  return la::condition_at_first<bimanual::kOutputs>(M, eta, bimanual::kOutputs, t, c.inv_diag, z);
}

template <class S>
BIPOSE_RT_KERNEL void packed_back_substitute(const S* M, const ConditionedComponent<S>& c, S* x) noexcept {
  la::backward<bimanual::kOutputs, 1>(M, c.inv_diag, bimanual::kOutputs, x);
}

}  // BIPOSE_RT_KERNEL_NS
}  // namespace rt
}  // namespace bipose
