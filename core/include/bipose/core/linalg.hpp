// The one kernel layer of the model reader and the runtime (docs/runtime.md
// "Storage and kernels"): a packed-symmetric storage convention and the
// factorisations and solves on it, for float and double. The fixed-point
// runtime mirrors the same operations in Q types (runtime/fixed/linalg_q.hpp).
//
// Storage: an n x n symmetric matrix, or the lower-triangular factor of one,
// is stored PACKED LOWER ROW-MAJOR: entry (r, c), c <= r, at pidx(r, c) =
// r (r + 1) / 2 + c. Rows are contiguous, so the dot products of the
// Cholesky and the row updates below run over contiguous memory. A kernel's
// SKIP > 0 works on the trailing block (rows and columns SKIP..) of a larger
// packed matrix in place: its row i starts at pidx(SKIP + i, SKIP) (the
// bimanual product's output block, after the time row).
//
// Sizes: NC > 0 fixes n at compile time and unrolls every loop (static_for:
// the index arithmetic folds into constants; the bimanual tick, n = 14);
// NC = 0 takes the run-time n (load, generic models). Both evaluate the same
// expressions in the same order, so they agree to the last bit. Dense
// matrices (the generic path's A) are row-major with a leading dimension.
//
// Freestanding: no heap, no exceptions, bounded loops, noexcept.
#pragma once

#include <cmath>
#include <cstring>
#include <limits>
#include <type_traits>

#include "bipose/core/limits.hpp"

// The unrolled bodies must be inlined for the indices to fold into constants
// (GCC declines to inline the larger ones on its own, especially at -Os).
// BIPOSE_NOINLINE keeps a large unrolled kernel out of its caller, where
// it would compete for registers with the caller's own loops.
#if defined(__GNUC__)
#define BIPOSE_ALWAYS_INLINE __attribute__((always_inline)) inline
#define BIPOSE_LAMBDA_INLINE __attribute__((always_inline))
#define BIPOSE_NOINLINE __attribute__((noinline))
#else
#define BIPOSE_ALWAYS_INLINE inline
#define BIPOSE_LAMBDA_INLINE
#define BIPOSE_NOINLINE
#endif

// 16-byte vectors through GCC/Clang vector extensions on x86-64 (SSE2 is
// part of the base ISA): 2 doubles or 4 floats per operation, no -march flag
// needed. Elsewhere (Cortex-M, or with -DBIPOSE_NO_SIMD) the same kernels run
// in scalar code; the two differ only in the association of sums (~1e-16
// relative in double).
#if defined(__SSE2__) && defined(__GNUC__) && !defined(BIPOSE_NO_SIMD)
#define BIPOSE_RT_SIMD 1
#else
#define BIPOSE_RT_SIMD 0
#endif
#if BIPOSE_RT_SIMD
#include <immintrin.h>  // the lanes' square root
#endif
// Structure of arrays: the bimanual product-then-gmr tick factorises W
// components at once in la::Lanes (docs/runtime.md "Storage and kernels").
// On wherever the 16-byte vectors are; -DBIPOSE_NO_SOA turns it off for the
// whole build (it changes the model's and the workspace's layout).
#if BIPOSE_RT_SIMD && !defined(BIPOSE_NO_SOA)
#define BIPOSE_RT_SOA 1
#else
#define BIPOSE_RT_SOA 0
#endif

namespace bipose {
namespace la {
// The vector and scalar variants are different inline functions: an inline
// namespace gives each its own symbols, so objects built either way link
// together without an ODR clash.
#if BIPOSE_RT_SIMD
inline namespace simd {
#else
inline namespace scalar {
#endif

/// log(2 pi), the constant of every Gaussian log-density.
template <class S>
constexpr S kLog2Pi = S(1.8378770664093454835606594728112);

/// Largest n of the dense kernels (congruence_t, gram_rows, forward_rows),
/// which keep one row or column in a stack array: the model file's largest D.
constexpr int kMaxKernelN = 64;

/// Entries of a packed triangle of an n x n matrix.
BIPOSE_ALWAYS_INLINE constexpr int packed_size(int n) noexcept { return n * (n + 1) / 2; }

/// Index of (r, c) in packed lower row-major storage (symmetric: any order).
/// Always inlined: -Os would otherwise call it for run-time indices.
BIPOSE_ALWAYS_INLINE constexpr int pidx(int r, int c) noexcept { return r >= c ? r * (r + 1) / 2 + c : c * (c + 1) / 2 + r; }

/// A symmetric matrix of capacity N x N in the packed convention above.
template <class S, int N>
struct PackedSym {
  static constexpr int kN = N, kSize = packed_size(N);
  S v[static_cast<unsigned>(kSize)];
  S* data() noexcept { return v; }
  const S* data() const noexcept { return v; }
  S operator()(int r, int c) const noexcept { return v[pidx(r, c)]; }
};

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

template <class I>
struct is_static_index : std::false_type {};
template <int V>
struct is_static_index<Int<V>> : std::true_type {};

/// f(i) for i in [0, n): unrolled (Int<i>) when NC > 0, a run-time loop otherwise.
template <int NC, class F>
BIPOSE_ALWAYS_INLINE void for_n(int n, F&& f) noexcept {
  if constexpr (NC > 0) {
    static_for<0, NC>(f);
  } else {
    for (int i = 0; i < n; ++i) f(i);
  }
}

/// f(i) for i in [B, e): e an Int<> (unrolled) or an int (run time).
template <int B = 0, class I, class F>
BIPOSE_ALWAYS_INLINE void for_range(I e, F&& f) noexcept {
  if constexpr (is_static_index<I>::value) {
    static_for<B, I::value>(f);
  } else {
    for (int i = B; i < e; ++i) f(i);
  }
}

/// sum_{p < n} a[p] b[p] with two interleaved partial sums (even and odd p,
/// the last odd-length term on the even one): one fixed association for
/// both size modes, and pairs of adjacent products a compiler can issue as
/// one 2-wide operation.
template <class I, class S>
BIPOSE_ALWAYS_INLINE S dot(const S* a, const S* b, I n) noexcept {
  if constexpr (is_static_index<I>::value) {
    constexpr int N = I::value;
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
  } else {
    if (n <= 0) return S(0);
    if (n == 1) return a[0] * b[0];
    S s0 = a[0] * b[0], s1 = a[1] * b[1];
    for (int h = 1; h < n / 2; ++h) {
      s0 += a[2 * h] * b[2 * h];
      s1 += a[2 * h + 1] * b[2 * h + 1];
    }
    if (n % 2 == 1) s0 += a[n - 1] * b[n - 1];
    return s0 + s1;
  }
}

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

/// Bytes of the vectors that lay components side by side (structure of
/// arrays, docs/runtime.md "Storage and kernels"): 32 when the build enables
/// AVX (-march=x86-64-v3 or native; BIPOSE_X86_64_V3), else SSE2's 16.
#if defined(__AVX__)
constexpr int kLaneBytes = 32;
#else
constexpr int kLaneBytes = 16;
#endif

/// W values of S, one per component (lane w of group g: component g W + w),
/// with the arithmetic of S lane by lane. The factorisation and solves below
/// take it as their S, so W components are factorised at once with the same
/// expressions, in the same order, as one component in scalar code.
template <class S>
struct Lanes {
  static constexpr int W = kLaneBytes / int(sizeof(S));
  typedef S V __attribute__((vector_size(kLaneBytes)));
  V v;
  Lanes() noexcept = default;
  explicit Lanes(S s) noexcept : v(V{} + s) {}  // every lane s
  static Lanes of(V x) noexcept {
    Lanes l;
    l.v = x;
    return l;
  }
  S operator[](int w) const noexcept { return v[w]; }
  void set(int w, S x) noexcept { v[w] = x; }
  Lanes& operator+=(const Lanes& o) noexcept { v += o.v; return *this; }
  Lanes& operator-=(const Lanes& o) noexcept { v -= o.v; return *this; }
  friend Lanes operator+(const Lanes& a, const Lanes& b) noexcept { return of(a.v + b.v); }
  friend Lanes operator-(const Lanes& a, const Lanes& b) noexcept { return of(a.v - b.v); }
  friend Lanes operator*(const Lanes& a, const Lanes& b) noexcept { return of(a.v * b.v); }
  friend Lanes operator/(const Lanes& a, const Lanes& b) noexcept { return of(a.v / b.v); }
  friend Lanes operator*(const Lanes& a, S b) noexcept { return of(a.v * b); }
  friend Lanes operator*(S a, const Lanes& b) noexcept { return of(a * b.v); }
  friend Lanes operator-(const Lanes& a) noexcept { return of(-a.v); }
};

/// Groups of W lanes that hold K components.
template <class S>
BIPOSE_ALWAYS_INLINE constexpr int lane_groups(int K) noexcept {
  return (K + Lanes<S>::W - 1) / Lanes<S>::W;
}

BIPOSE_ALWAYS_INLINE Lanes<double> sqrt_of(const Lanes<double>& x) noexcept {
#if defined(__AVX__)
  return Lanes<double>::of(_mm256_sqrt_pd(x.v));
#else
  return Lanes<double>::of(_mm_sqrt_pd(x.v));
#endif
}
BIPOSE_ALWAYS_INLINE Lanes<float> sqrt_of(const Lanes<float>& x) noexcept {
#if defined(__AVX__)
  return Lanes<float>::of(_mm256_sqrt_ps(x.v));
#else
  return Lanes<float>::of(_mm_sqrt_ps(x.v));
#endif
}
#endif

/// The arithmetic type of S: S itself, or the lanes' element type.
template <class S>
struct scalar_type {
  using type = S;
};
#if BIPOSE_RT_SIMD
template <class S>
struct scalar_type<Lanes<S>> {
  using type = S;
};
#endif
template <class S>
using scalar_of = typename scalar_type<S>::type;

/// Scalar twins of the lane operations, so that the kernels take either.
template <class S, std::enable_if_t<std::is_floating_point<S>::value, int> = 0>
BIPOSE_ALWAYS_INLINE S sqrt_of(S x) noexcept {
#if defined(__GNUC__) && defined(__ARM_FP) && (__ARM_FP & 4)
  // std::sqrt keeps errno's domain-error path under GCC's default
  // -fmath-errno: a call of about 20 instructions per root on Cortex-M, 14
  // roots per factorisation. The pivot test has made x positive and finite
  // (PivotCheck::guard), so the FPU's instruction is the whole answer.
  if constexpr (std::is_same<S, float>::value) {
    S r;
    __asm__("vsqrt.f32 %0, %1" : "=t"(r) : "t"(x));
    return r;
  }
#endif
  return std::sqrt(x);
}

/// The pivot test of cholesky, lo < p < hi for every pivot (false for NaN).
/// In scalar code a bool, and a failed pivot's root is taken of 1 instead;
/// the factor is then meaningless anyway.
template <class S>
struct PivotCheck {
  bool ok = true;
  BIPOSE_ALWAYS_INLINE void add(S p, S lo, S hi) noexcept { ok = ok && p > lo && p < hi; }
  BIPOSE_ALWAYS_INLINE S guard(S p) const noexcept { return ok ? p : S(1); }
  BIPOSE_ALWAYS_INLINE bool all() const noexcept { return ok; }
};
#if BIPOSE_RT_SIMD
/// For lanes a mask, reduced once at the end; a failed lane's root may be
/// NaN, which is harmless: the caller discards the whole factor.
template <class S>
struct PivotCheck<Lanes<S>> {
  using Mask = decltype(typename Lanes<S>::V{} < S(0));
  Mask m = Mask{} == Mask{};  // every lane true
  BIPOSE_ALWAYS_INLINE void add(const Lanes<S>& p, S lo, S hi) noexcept { m &= (p.v > lo) & (p.v < hi); }
  BIPOSE_ALWAYS_INLINE Lanes<S> guard(const Lanes<S>& p) const noexcept { return p; }
  BIPOSE_ALWAYS_INLINE bool all() const noexcept {
    bool ok = true;
    for (int w = 0; w < Lanes<S>::W; ++w) ok = ok && m[w] != 0;
    return ok;
  }
};
#endif

#if BIPOSE_RT_SIMD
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
#endif

/// y[0..n) -= a * x[0..n): n compile-time (Int<>, vectorised on x86-64) or run time.
template <class I, class S>
BIPOSE_ALWAYS_INLINE void axmy(I n, S a, const S* x, S* y) noexcept {
  if constexpr (is_static_index<I>::value && !std::is_floating_point<S>::value) {
    static_for<0, I::value>([&](auto i) BIPOSE_LAMBDA_INLINE { y[i] -= x[i] * a; });  // lanes
  } else if constexpr (is_static_index<I>::value) {
    constexpr int N = I::value;
#if BIPOSE_RT_SIMD
    constexpr int W = Simd<S>::W;
    static_for<0, N / W>([&](auto h) BIPOSE_LAMBDA_INLINE {
      vstore(y + h * W, vload(y + h * W) - vload(x + h * W) * a);
    });
    static_for<N - N % W, N>([&](auto i) BIPOSE_LAMBDA_INLINE { y[i] -= x[i] * a; });
#else
    static_for<0, N>([&](auto i) BIPOSE_LAMBDA_INLINE { y[i] -= x[i] * a; });
#endif
  } else {
    for (int i = 0; i < n; ++i) y[i] -= x[i] * a;
  }
}

/// y[0..n) += a * x[0..n) (run time n; contiguous, for the compiler to vectorise).
template <class S>
inline void axpy(int n, S a, const S* __restrict x, S* __restrict y) noexcept {
  for (int i = 0; i < n; ++i) y[i] += a * x[i];
}

#if BIPOSE_RT_SIMD
/// combine_rows on columns [j, j + NV W + NS) (NV vectors, then NS < W
/// scalars), all accumulated over one pass of the rows.
template <int NV, int NS, class S>
BIPOSE_ALWAYS_INLINE void combine_block(int n, const S* __restrict c, int ldc, const S* __restrict x, int ldx, int j,
                                        S* __restrict out) noexcept {
  using V = typename Simd<S>::V;
  constexpr int W = Simd<S>::W;
  V a[NV > 0 ? unsigned(NV) : 1u] = {};
  S s[NS > 0 ? unsigned(NS) : 1u] = {};
  for (int p = 0; p < n; ++p) {
    const S* xp = x + p * ldx + j;
    const S cp = c[p * ldc];
    static_for<0, NV>([&](auto v) BIPOSE_LAMBDA_INLINE { a[v] += vload(xp + v * W) * cp; });
    static_for<0, NS>([&](auto e) BIPOSE_LAMBDA_INLINE { s[e] += cp * xp[NV * W + e]; });
  }
  static_for<0, NV>([&](auto v) BIPOSE_LAMBDA_INLINE { vstore(out + j + v * W, a[v]); });
  static_for<0, NS>([&](auto e) BIPOSE_LAMBDA_INLINE { out[j + NV * W + e] = s[e]; });
}

/// The remainder of fewer than 4 W columns in one pass: r / W vectors and r % W scalars.
template <int R, class S>
BIPOSE_ALWAYS_INLINE void combine_tail(int r, int n, const S* c, int ldc, const S* x, int ldx, int j,
                                       S* out) noexcept {
  constexpr int W = Simd<S>::W;
  if constexpr (R >= 0) {
    if (r == R) {
      combine_block<R / W, R % W>(n, c, ldc, x, ldx, j, out);
      return;
    }
    combine_tail<R - 1>(r, n, c, ldc, x, ldx, j, out);
  }
}
#endif

#if BIPOSE_RT_SIMD
/// combine_rows on NB columns [j, j + NB) of la::Lanes, accumulated in
/// registers over one pass of the rows (W components at once), starting
/// from the first row's terms (0 + x = x, but for the sign of a zero).
template <int NB, class L>
BIPOSE_ALWAYS_INLINE void combine_lanes_block(int n, const L* __restrict c, int ldc, const L* __restrict x, int ldx,
                                              int j, L* __restrict out) noexcept {
  L a[unsigned(NB)];
  if (n <= 0) {
    static_for<0, NB>([&](auto e) BIPOSE_LAMBDA_INLINE { out[j + e] = L(scalar_of<L>(0)); });
    return;
  }
  static_for<0, NB>([&](auto e) BIPOSE_LAMBDA_INLINE { a[e] = c[0] * x[j + e]; });
  for (int p = 1; p < n; ++p) {
    const L* xp = x + p * ldx + j;
    const L cp = c[p * ldc];
    static_for<0, NB>([&](auto e) BIPOSE_LAMBDA_INLINE { a[e] += cp * xp[e]; });
  }
  static_for<0, NB>([&](auto e) BIPOSE_LAMBDA_INLINE { out[j + e] = a[e]; });
}

/// The remainder of fewer than 8 lane columns in one pass.
template <int R, class L>
BIPOSE_ALWAYS_INLINE void combine_lanes_tail(int r, int n, const L* c, int ldc, const L* x, int ldx, int j,
                                             L* out) noexcept {
  if constexpr (R > 0) {
    if (r == R) {
      combine_lanes_block<R>(n, c, ldc, x, ldx, j, out);
      return;
    }
    combine_lanes_tail<R - 1>(r, n, c, ldc, x, ldx, j, out);
  }
}
#endif

/// out[0..m) = sum_{p < n} c_p x_p[0..m), c_p = c[p ldc], x_p = x + p ldx: a
/// combination of rows, the inner kernel of the dense products below. The
/// columns are held in registers over the whole sum, 4 16-byte vectors at a
/// time, then the rest (vectors and scalars) in one more pass; each row is
/// read once per block of columns. On la::Lanes (W components at once) 8
/// lane columns at a time, then the rest; with MC > 0 (m = MC fixed at
/// compile time) without the dispatch of the rest.
template <int MC = 0, class S>
inline void combine_rows(int n, int m, const S* __restrict c, const S* __restrict x, int ldx, S* __restrict out,
                         int ldc = 1) noexcept {
#if BIPOSE_RT_SIMD
  if constexpr (!std::is_floating_point<S>::value && MC > 0) {
    static_for<0, MC / 8>([&](auto h) BIPOSE_LAMBDA_INLINE { combine_lanes_block<8>(n, c, ldc, x, ldx, 8 * h, out); });
    if constexpr (MC % 8 != 0) combine_lanes_block<MC % 8>(n, c, ldc, x, ldx, MC - MC % 8, out);
  } else if constexpr (!std::is_floating_point<S>::value) {
    int j = 0;
    for (; j + 8 <= m; j += 8) combine_lanes_block<8>(n, c, ldc, x, ldx, j, out);
    if (m - j > 0) combine_lanes_tail<7>(m - j, n, c, ldc, x, ldx, j, out);
  } else {
    constexpr int W = Simd<S>::W;
    int j = 0;
    for (; j + 4 * W <= m; j += 4 * W) combine_block<4, 0>(n, c, ldc, x, ldx, j, out);
    if (m - j > 0) combine_tail<4 * W - 1>(m - j, n, c, ldc, x, ldx, j, out);
  }
#else
  for (int j = 0; j < m; ++j) {
    S a0 = S(0);
    for (int p = 0; p < n; ++p) a0 += c[p * ldc] * x[p * ldx + j];
    out[j] = a0;
  }
#endif
}

/// In-place Cholesky A = L L^T of the symmetric n x n block (SKIP..) of the
/// packed matrix a: on return the block holds L and inv_diag[i] = 1 / L_ii.
/// Right-hand sides x0, x1 (if not null) are forward-substituted (L z = x,
/// in place) in the same sweep, entry i right after row i of L: the same
/// expressions as forward(), so the same bits. False on a non-positive,
/// non-finite or too large pivot (A not SPD in S); the factor is then
/// meaningless.
template <int NC, int SKIP = 0, class S>
inline bool cholesky(S* a, int n, S* inv_diag, S* x0 = nullptr, S* x1 = nullptr) noexcept {
  PivotCheck<S> ok;
  for_n<NC>(n, [&](auto i) BIPOSE_LAMBDA_INLINE {
    S* ai = a + pidx(SKIP + i, SKIP);
    // Unrolled, row i is built in a local copy and stored once: nothing can
    // alias a local, so the compiler keeps it in registers instead of
    // reloading each entry for every dot product (x0, x1 might alias a).
    S row[NC > 0 ? unsigned(NC) : 1u];
    S* ri = NC > 0 ? row : ai;
    if constexpr (NC > 0) static_for<0, decltype(i)::value + 1>([&](auto c) BIPOSE_LAMBDA_INLINE { row[c] = ai[c]; });
    for_range(i, [&](auto j) BIPOSE_LAMBDA_INLINE {
      const S* aj = a + pidx(SKIP + j, SKIP);
      ri[j] = (ri[j] - dot(ri, aj, j)) * inv_diag[j];
    });
    const S p = ri[i] - dot(ri, ri, i);
    ok.add(p, scalar_of<S>(0), scalar_of<S>(kMaxCovariancePivot));
    const S d = sqrt_of(ok.guard(p));
    ri[i] = d;
    const S id = S(1) / d;
    inv_diag[i] = id;
    if constexpr (NC > 0) static_for<0, decltype(i)::value + 1>([&](auto c) BIPOSE_LAMBDA_INLINE { ai[c] = row[c]; });
    if (x0 != nullptr) x0[i] = (x0[i] - dot(ri, x0, i)) * id;
    if (x1 != nullptr) x1[i] = (x1[i] - dot(ri, x1, i)) * id;
  });
  return ok.all();
}

/// Conditions a packed symmetric joint precision of (t, y), t its first
/// variable and y the o others, on t (GMR on the input): factors the y block
/// Lambda_yy = L L^T in place, u = L^-1 Lambda_yt and v = L^-1 eta_y (eta the
/// information vector); schur = Lambda_tt - u.u, the marginal precision of t,
/// and, if uv is not null, *uv = u.v (for the mean of t). Unrolled when
/// NC = o > 0. False when Lambda_yy is not SPD in S or schur <= 0.
template <int NC, class S>
BIPOSE_ALWAYS_INLINE bool condition_on_first(S* M, const S* eta, int o, S* inv_diag, S* u, S* v, S& schur,
                                             S* uv) noexcept {
  for_n<NC>(o, [&](auto i) BIPOSE_LAMBDA_INLINE {
    u[i] = M[pidx(1 + i, 0)];
    v[i] = eta[1 + i];
  });
  const bool ok = cholesky<NC, 1>(M, o, inv_diag, u, v);
  S uu;
  if constexpr (NC > 0) {
    uu = dot(u, u, Int<NC>{});
    if (uv != nullptr) *uv = dot(u, v, Int<NC>{});
  } else {
    uu = dot(u, u, o);
    if (uv != nullptr) *uv = dot(u, v, o);
  }
  schur = M[0] - uu;
  PivotCheck<S> positive;
  positive.add(schur, scalar_of<S>(0), std::numeric_limits<scalar_of<S>>::infinity());
  return ok && positive.all();
}

/// condition_on_first at a known first variable x0, for a caller that needs
/// only the conditional mean of y: factors Lambda_yy = L L^T in place and
/// forms z = L^-1 (eta_y - Lambda_yt x0), so y = L^-T z. One right-hand side
/// instead of two, and no Schur complement (the marginal of t is not
/// needed). False when Lambda_yy is not SPD in S.
template <int NC, class S>
BIPOSE_ALWAYS_INLINE bool condition_at_first(S* M, const S* eta, int o, scalar_of<S> x0, S* inv_diag,
                                             S* z) noexcept {
  for_n<NC>(o, [&](auto i) BIPOSE_LAMBDA_INLINE { z[i] = eta[1 + i] - M[pidx(1 + i, 0)] * x0; });
  return cholesky<NC, 1>(M, o, inv_diag, z);
}

/// log det A = 2 sum log L_ii from the factor in a (block SKIP..).
template <int SKIP = 0, class S>
inline S log_det(const S* a, int n) noexcept {
  S s = S(0);
  for (int i = 0; i < n; ++i) s += std::log(a[pidx(SKIP + i, SKIP + i)]);
  return S(2) * s;
}

/// Forward substitution L z = x in place.
template <int NC, int SKIP = 0, class S>
inline void forward(const S* a, const S* inv_diag, int n, S* x) noexcept {
  for_n<NC>(n, [&](auto i) BIPOSE_LAMBDA_INLINE {
    const S* li = a + pidx(SKIP + i, SKIP);
    x[i] = (x[i] - dot(li, x, i)) * inv_diag[i];
  });
}

/// Back substitution L^T x = z in place, by columns of L^T (= rows of L,
/// contiguous): x_p /= L_pp, then x[0..p) -= L(p, 0..p) x_p.
template <int NC, int SKIP = 0, class S>
inline void backward(const S* a, const S* inv_diag, int n, S* x) noexcept {
  for_n<NC>(n, [&](auto ri) BIPOSE_LAMBDA_INLINE {
    if constexpr (NC > 0) {
      constexpr int p = NC - 1 - ri;
      const S xp = x[p] * inv_diag[p];
      x[p] = xp;
      axmy(Int<p>{}, xp, a + pidx(SKIP + p, SKIP), x);
    } else {
      const int p = n - 1 - ri;
      const S xp = x[p] * inv_diag[p];
      x[p] = xp;
      axmy(p, xp, a + pidx(SKIP + p, SKIP), x);
    }
  });
}

/// Solves L L^T x = b in place (x holds b on entry).
template <int NC, int SKIP = 0, class S>
inline void solve(const S* a, const S* inv_diag, int n, S* x) noexcept {
  forward<NC, SKIP>(a, inv_diag, n, x);
  backward<NC, SKIP>(a, inv_diag, n, x);
}

/// f(i) for i in [b, e): unrolled when both are Int<>, a run-time loop otherwise.
template <class B, class E, class F>
BIPOSE_ALWAYS_INLINE void for_between(B b, E e, F&& f) noexcept {
  if constexpr (is_static_index<B>::value && is_static_index<E>::value) {
    static_for<B::value, E::value>(f);
  } else {
    for (int i = b; i < e; ++i) f(i);
  }
}

/// Z = L^-1 (lower triangular, packed, n x n) from the factor, row by row:
/// Z(i, c) = -(sum_{c <= p < i} L(i, p) Z(p, c)) / L_ii, Z_ii = 1 / L_ii.
template <int NC, int SKIP = 0, class S>
inline void lower_inverse(const S* a, const S* inv_diag, int n, S* Z) noexcept {
  for_n<NC>(n, [&](auto i) BIPOSE_LAMBDA_INLINE {
    const S* li = a + pidx(SKIP + i, SKIP);
    S* zi = Z + pidx(i, 0);
    for_range(i, [&](auto c) BIPOSE_LAMBDA_INLINE {
      S s = S(0);
      for_between(c, i, [&](auto p) BIPOSE_LAMBDA_INLINE { s += li[p] * Z[pidx(p, c)]; });
      zi[c] = -s * inv_diag[i];
    });
    zi[i] = inv_diag[i];
  });
}

/// out = Z^T Z (packed symmetric) for a packed lower-triangular Z: the
/// inverse A^-1 = L^-T L^-1 when Z = L^-1. Row q of Z adds Z(q, r) Z(q, 0..r)
/// to row r of out, r <= q.
template <class S>
inline void lower_gram(const S* Z, int n, S* out) noexcept {
  for (int i = 0; i < packed_size(n); ++i) out[i] = S(0);
  for (int q = 0; q < n; ++q) {
    const S* zq = Z + pidx(q, 0);
    for (int r = 0; r <= q; ++r) axpy(r + 1, zq[r], zq, out + pidx(r, 0));
  }
}

/// y = A x for a packed symmetric n x n A.
template <class S>
inline void sym_mv(const S* a, int n, const S* x, S* y) noexcept {
  for (int r = 0; r < n; ++r) {
    const S* ar = a + pidx(r, 0);
    S s = dot(ar, x, r + 1);
    for (int c = r + 1; c < n; ++c) s += a[pidx(c, r)] * x[c];
    y[r] = s;
  }
}

/// out = U^T V (packed symmetric n x n, lower triangle, n <= kMaxKernelN) for dense n x n U, V
/// whose product is symmetric (U^T V = V^T U); rows p of U (stride ldu) and
/// V (stride ldv): out(r, 0..r) += U(p, r) V(p, 0..r).
template <class S>
inline void gram_rows(const S* U, const S* V, int n, int ldu, int ldv, S* out) noexcept {
  for (int r = 0; r < n; ++r) combine_rows(n, r + 1, U + r, V, ldv, out + pidx(r, 0), ldu);  // column r of U
}

/// out = B^T A B (packed symmetric n x n, n <= kMaxKernelN) for a packed symmetric A and a
/// dense n x n B (row-major, stride ldb), with W = A B (dense, stride n) as
/// scratch: n^3 + n^2 (n + 1) / 2 multiply-adds, every inner loop a
/// contiguous row update.
template <class S>
inline void congruence_t(const S* A, const S* B, int n, int ldb, S* W, S* out) noexcept {
  S row[kMaxKernelN];
  for (int r = 0; r < n; ++r) {
    for (int p = 0; p <= r; ++p) row[p] = A[pidx(r, 0) + p];
    for (int p = r + 1; p < n; ++p) row[p] = A[pidx(p, r)];
    combine_rows(n, n, row, B, ldb, W + r * n);
  }
  gram_rows(B, W, n, ldb, n, out);
}


/// y = Z x for a packed lower-triangular n x n Z (unrolled when NC = n > 0).
template <int NC = 0, class S>
inline void lower_mv(const S* Z, int n, const S* x, S* y) noexcept {
  for_n<NC>(n, [&](auto i) BIPOSE_LAMBDA_INLINE {
    if constexpr (NC > 0) {
      y[i] = dot(Z + pidx(i, 0), x, Int<decltype(i)::value + 1>{});
    } else {
      y[i] = dot(Z + pidx(i, 0), x, i + 1);
    }
  });
}

/// out = B^T A B (packed symmetric n x n) for A = Z^T Z given by its packed
/// lower-triangular factor Z and a dense n x n B (stride ldb), as Y^T Y with
/// Y = Z B (dense, stride n) in the scratch Y: n^2 (n + 1) multiply-adds,
/// against congruence_t's n^3 + n^2 (n + 1) / 2 from A. Row i of Y combines
/// rows 0..i of B, row r of out columns 0..r of Y. NC > 0 fixes n at
/// compile time (every row's column count then too).
template <int NC = 0, class S>
inline void factor_congruence(const S* Z, const S* B, int n, int ldb, S* Y, S* out) noexcept {
  for_n<NC>(n, [&](auto i) BIPOSE_LAMBDA_INLINE { combine_rows<NC>(i + 1, n, Z + pidx(i, 0), B, ldb, Y + i * n); });
  for_n<NC>(n, [&](auto r) BIPOSE_LAMBDA_INLINE {
    if constexpr (NC > 0) {
      combine_rows<decltype(r)::value + 1>(n, r + 1, Y + r, Y, n, out + pidx(r, 0), n);
    } else {
      combine_rows(n, r + 1, Y + r, Y, n, out + pidx(r, 0), n);
    }
  });
}

/// W = L^-1 W in place for a dense n x m W (row-major, stride ldw; m <= kMaxKernelN): forward
/// substitution on every column at once, row by row.
template <int SKIP = 0, class S>
inline void forward_rows(const S* a, const S* inv_diag, int n, S* W, int m, int ldw) noexcept {
  S acc[kMaxKernelN];
  for (int i = 0; i < n; ++i) {
    S* wi = W + i * ldw;
    combine_rows(i, m, a + pidx(SKIP + i, SKIP), W, ldw, acc);  // rows p < i of W, final already
    for (int c = 0; c < m; ++c) wi[c] = (wi[c] - acc[c]) * inv_diag[i];
  }
}

/// Ainv = A^-1 for a dense n x n A (row-major, stride lda; Ainv stride n) by
/// Gauss-Jordan elimination with partial pivoting, in the n x 2n scratch G.
/// False when A is singular to working precision: a pivot at or below
/// n eps max|A| (the rank test of a pivoted LU).
template <class S>
inline bool invert(const S* A, int n, int lda, S* Ainv, S* G) noexcept {
  const int w = 2 * n;
  S amax = S(0);
  bool finite = true;
  for (int r = 0; r < n; ++r)
    for (int c = 0; c < n; ++c) {
      const S v = A[r * lda + c];
      G[r * w + c] = v;
      G[r * w + n + c] = r == c ? S(1) : S(0);
      const S av = std::fabs(v);
      finite = finite && std::isfinite(v);
      amax = av > amax ? av : amax;
    }
  if (!finite || !(amax > S(0))) return false;
  const S tiny = S(n) * std::numeric_limits<S>::epsilon() * amax;
  for (int c = 0; c < n; ++c) {
    int piv = c;
    for (int r = c + 1; r < n; ++r)
      if (std::fabs(G[r * w + c]) > std::fabs(G[piv * w + c])) piv = r;
    if (!(std::fabs(G[piv * w + c]) > tiny)) return false;
    if (piv != c)
      for (int k = 0; k < w; ++k) {
        const S t = G[c * w + k];
        G[c * w + k] = G[piv * w + k];
        G[piv * w + k] = t;
      }
    // The columns before c are read no more (only columns >= c and the
    // right half from here on, each updated on its own): the row operations
    // start at column c, with the same results.
    S* gc = G + c * w;
    const S inv = S(1) / gc[c];
    for (int k = c; k < w; ++k) gc[k] *= inv;
    for (int r = 0; r < n; ++r) {
      if (r == c) continue;
      const S f = G[r * w + c];
      if (f != S(0)) axpy(w - c, -f, gc + c, G + r * w + c);
    }
  }
  for (int r = 0; r < n; ++r)
    for (int c = 0; c < n; ++c) Ainv[r * n + c] = G[r * w + n + c];
  return true;
}

}  // inline namespace
}  // namespace la
}  // namespace bipose
