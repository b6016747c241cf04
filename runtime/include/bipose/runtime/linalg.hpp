// Small dense kernels of the runtime on raw arrays: packed symmetric storage,
// in-place Cholesky (row-major lower triangle), triangular solves. Bounded
// loops, no heap, noexcept. NC > 0 fixes the size at compile time (the
// bimanual gmr_then_product product: 14); NC = 0 uses the run-time n (load,
// generic models). The bimanual product_then_gmr kernels are in
// bimanual_kernels.hpp.
#pragma once

#include <cmath>

#include "bipose/core/limits.hpp"

namespace bipose {
namespace rt {

/// Entries of a packed triangle of an n x n symmetric matrix.
constexpr int packed_size(int n) noexcept { return n * (n + 1) / 2; }

/// Packs the lower triangle (row-major, stride ld) of the symmetric n x n
/// matrix a: entry (r, c), c <= r, at r (r + 1) / 2 + c (rt::pidx).
template <class S>
inline void pack_lower(const S* a, int n, int ld, S* packed) noexcept {
  int i = 0;
  for (int r = 0; r < n; ++r)
    for (int c = 0; c <= r; ++c) packed[i++] = a[r * ld + c];
}

/// Writes both triangles of the full n x n matrix (stride ld) from packed lower storage.
template <class S>
inline void unpack_lower(const S* packed, int n, int ld, S* a) noexcept {
  int i = 0;
  for (int r = 0; r < n; ++r)
    for (int c = 0; c <= r; ++c) {
      const S v = packed[i++];
      a[r * ld + c] = v;
      a[c * ld + r] = v;
    }
}

/// In-place Cholesky A = L L^T of a symmetric matrix (row-major view a[i*ld+j];
/// any storage order works since A is symmetric). On return the lower
/// triangle holds L and inv_diag[i] = 1 / L_ii. Returns false on a
/// non-positive or non-finite pivot (A not SPD to working precision).
template <int NC, class S>
inline bool cholesky_inplace(S* a, int n_rt, int ld_rt, S* inv_diag) noexcept {
  const int n = NC > 0 ? NC : n_rt;
  const int ld = ld_rt;  // a constant after inlining when the caller passes one
  for (int i = 0; i < n; ++i) {
    S* ai = a + i * ld;
    for (int j = 0; j < i; ++j) {
      const S* aj = a + j * ld;
      S s = ai[j];
      for (int p = 0; p < j; ++p) s -= ai[p] * aj[p];
      ai[j] = s * inv_diag[j];
    }
    S s = ai[i];
    for (int p = 0; p < i; ++p) s -= ai[p] * ai[p];
    if (!(s > S(0)) || !(s < S(kMaxCovariancePivot))) return false;
    const S d = std::sqrt(s);
    ai[i] = d;
    inv_diag[i] = S(1) / d;
  }
  return true;
}

/// Forward substitution L z = b in place (x holds b on entry).
template <int NC, class S>
inline void cholesky_forward(const S* L, const S* inv_diag, int n_rt, int ld_rt, S* x) noexcept {
  const int n = NC > 0 ? NC : n_rt;
  const int ld = ld_rt;  // a constant after inlining when the caller passes one
  for (int i = 0; i < n; ++i) {
    const S* li = L + i * ld;
    S s = x[i];
    for (int p = 0; p < i; ++p) s -= li[p] * x[p];
    x[i] = s * inv_diag[i];
  }
}

/// Back substitution L^T x = z in place.
template <int NC, class S>
inline void cholesky_backward(const S* L, const S* inv_diag, int n_rt, int ld_rt, S* x) noexcept {
  const int n = NC > 0 ? NC : n_rt;
  const int ld = ld_rt;  // a constant after inlining when the caller passes one
  for (int i = n - 1; i >= 0; --i) {
    S s = x[i];
    for (int p = i + 1; p < n; ++p) s -= L[p * ld + i] * x[p];
    x[i] = s * inv_diag[i];
  }
}

/// Solves L L^T x = b in place (x holds b on entry), L from cholesky_inplace.
template <int NC, class S>
inline void cholesky_solve(const S* L, const S* inv_diag, int n_rt, int ld_rt, S* x) noexcept {
  cholesky_forward<NC>(L, inv_diag, n_rt, ld_rt, x);
  cholesky_backward<NC>(L, inv_diag, n_rt, ld_rt, x);
}

/// inv = A^-1 (full, row-major, stride ld) from the Cholesky factor of A.
template <int NC, class S>
inline void cholesky_inverse(const S* L, const S* inv_diag, int n_rt, int ld_rt, S* inv, S* col) noexcept {
  const int n = NC > 0 ? NC : n_rt;
  const int ld = ld_rt;  // a constant after inlining when the caller passes one
  for (int c = 0; c < n; ++c) {
    for (int i = 0; i < n; ++i) col[i] = i == c ? S(1) : S(0);
    cholesky_solve<NC>(L, inv_diag, n, ld, col);
    for (int i = 0; i < n; ++i) inv[i * ld + c] = col[i];
  }
  // Exact symmetry (the two triangles come from different solves).
  for (int r = 0; r < n; ++r)
    for (int c = r + 1; c < n; ++c) {
      const S v = S(0.5) * (inv[r * ld + c] + inv[c * ld + r]);
      inv[r * ld + c] = v;
      inv[c * ld + r] = v;
    }
}

}  // namespace rt
}  // namespace bipose
