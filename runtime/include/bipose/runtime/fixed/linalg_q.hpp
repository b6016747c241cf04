// The fixed-point mirror of the kernel layer (core/linalg.hpp): the same
// operations under the same names with a _q suffix, in Q types, on the 14 x 14
// product of the gmr-then-product tick (docs/fixed-point.md). Storage differs
// from the float layer on purpose: the matrix enters as the upper triangle
// of a full row-major array and the factor is written to its lower triangle,
// because the fixed-point congruence produces rows of the upper triangle.
// Integer arithmetic only, no heap, bounded loops, noexcept.
#pragma once

#include <cstdint>

#include "bipose/runtime/fixed/qmath.hpp"

namespace bipose {
namespace fx {

/// la::cholesky: M = L L^T in place for the symmetric n x n M (upper
/// triangle, row-major, stride n, Q30, normalised so that 2^-30 < pivot <= 1):
/// L (Q30 int32) into the lower triangle, sums in Q60 int64 (bounded by M_ii),
/// L_ii and 1/L_ii (a Recip) by sqrt_rsqrt_q60 (Newton, no division). False
/// on a pivot below 2^-30 or above 1 (M not as scaled): numerical_failure.
template <int N>
inline bool cholesky_q(i32* L, Recip* inv_diag) noexcept {
  // Row i's sum of squares so far, sq, stays <= 2^61 or the factorisation
  // stops: its pivot M_ii - sq (M_ii <= 2^61 in Q60) would be < 0 anyway, so this
  // refuses exactly what the pivot check refuses, while every int64 sum stays
  // in range (a term is < 2^62; by Cauchy-Schwarz |sum li lj| <= 2^61).
  constexpr i64 kRowLimit = i64(1) << 61;
  for (int i = 0; i < N; ++i) {
    i32* li = L + i * N;
    i64 sq = 0;
    for (int jj = 0; jj < i; ++jj) {
      const i32* lj = L + jj * N;
      i64 acc = 0;  // a sum of products (smlal), subtracted once
      for (int p = 0; p < jj; ++p) acc += i64(li[p]) * lj[p];
      const i64 s30 = (i64(L[jj * N + i]) * (i64(1) << 30) - acc) >> 30;  // M(jj, i) from the upper triangle
      // s30 = L_ij L_jj fits an int32 for an SPD M (|L_ij| <= sqrt(M_ii) <= 1,
      // L_jj <= 1): one 32 x 32 product, the same value as mul64x32's.
      const int sh = inv_diag[jj].sh;  // in [16, 31] for a pivot in (2^-30, 1]
      li[jj] = s30 == i32(s30) ? (sh < 32 ? sat32_shr(s30 * inv_diag[jj].mant, sh)
                                          : sat32((s30 * inv_diag[jj].mant) >> sh))
                               : sat32(mul64x32(s30, inv_diag[jj].mant, sh));
      sq += i64(li[jj]) * li[jj];
      if (sq > kRowLimit) return false;
    }
    const i64 piv = i64(li[i]) * (i64(1) << 30) - sq;
    if (piv <= (i64(1) << 30)) return false;  // pivot < 2^-30
    if (piv > (i64(1) << 60)) return false;   // pivot > 1
    const u32 lii = sqrt_rsqrt_q60(u64(piv), inv_diag[i]);
    if (lii > u32(INT32_MAX)) return false;
    li[i] = i32(lii);
  }
  return true;
}

/// la::forward: z = L^-1 v in place (v int64 Q30, L from cholesky_q).
template <int N>
inline void forward_q(const i32* L, const Recip* inv_diag, i64* v) noexcept {
  for (int i = 0; i < N; ++i) {
    const i64 s = v[i] - dot64x32_q30<1>(v, L + i * N, i);
    v[i] = mul64x32(s, inv_diag[i].mant, inv_diag[i].sh);
  }
}

/// la::backward: y = L^-T z in place.
template <int N>
inline void backward_q(const i32* L, const Recip* inv_diag, i64* v) noexcept {
  for (int i = N - 1; i >= 0; --i) {
    const i64 s = v[i] - dot64x32_q30<N>(v + i + 1, L + (i + 1) * N + i, N - 1 - i);
    v[i] = mul64x32(s, inv_diag[i].mant, inv_diag[i].sh);
  }
}

}  // namespace fx
}  // namespace bipose
