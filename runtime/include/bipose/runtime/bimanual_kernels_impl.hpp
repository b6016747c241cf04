// Definitions of the four unrolled kernels declared in bimanual_kernels.hpp.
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
      constexpr int oI = kBlockOff[I] - first, nI = kBlockLen[I], oJ = kBlockOff[J] - first, nJ = kBlockLen[J];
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

template <class S>
BIPOSE_RT_KERNEL void packed_block_information_acc(const BlockRotations<S>& A, const Vec3<S>& pa,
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

template <class S>
BIPOSE_NOINLINE BIPOSE_RT_KERNEL bool packed_condition_on_time(S* M, const S* eta, ConditionedComponent<S>& c) noexcept {
  constexpr int n = 14;
  S schur, uv;
  if (!la::condition_on_first<n>(M, eta, n, c.inv_diag, c.u, c.v, schur, uv)) return false;
  c.inv_stt = schur;
  c.mu_t = (eta[0] - uv) / schur;
  return true;
}

template <class S>
BIPOSE_RT_KERNEL void packed_back_substitute(const S* M, const ConditionedComponent<S>& c, S* x) noexcept {
  la::backward<14, 1>(M, c.inv_diag, 14, x);
}

}  // BIPOSE_RT_KERNEL_NS
}  // namespace rt
}  // namespace bipose
