// Fixed-point bimanual regression, order gmr-then-product
// (docs/fixed-point.md). Same semantics as regress_bimanual of
// runtime/evaluate.hpp with ReproductionOrder::gmr_then_product: hemisphere
// alignment of the measured quaternions to the model references, GMR on t per
// frame (law of total covariance + reg I), rotation by the block-orthogonal A,
// product in covariance form (P = 2: mu = mu0 + S0 (S0 + S1)^-1 (mu1 - mu0);
// P = 1: mu = A m + b), quaternion blocks normalised.
//
// The tick is integer-only (int32 storage, int64 accumulation). The model is
// precomputed once from the file's bytes (BimanualModelQ::load), in float or
// double (load may use soft-float; float links no double arithmetic).
//
// Scaling of every stage (Qn = value * 2^n; "scaled" = multiplied by the
// per-block factor 2^e_b chosen at load, b = left pos, left quat, right pos,
// right quat, and per tick additionally by 2^-s_b):
//   inputs     t: Q16 s (int32);  positions: Q26 m (int32, +-32 m);
//              quaternions: Q30 (int32, unit, [w, x, y, z]).
//   model      mu_t Q16; 1/sigma_t Q24 (<= 128 s^-1); lw0 = log pi - 1/2 log(2 pi S_tt) Q16;
//              mu_y Q26; gain S_yt/S_tt Q(gain_frac) (gain_frac <= 30 chosen at load: max |gain| < 1 in it);
//              conditional covariance C Q30 scaled by 2^(e_a + e_b), the largest
//              diagonal (+ reg) of a block in [2^-5, 2^-3); reg Q44 scaled.
//   log w_k    Q16 int64 = lw0 - z^2/2, z = (t - mu_t)/sigma_t Q16, |z| clamped at 2^14.
//   w_k        Q30 (softmax_q30: max-subtraction, exp, one reciprocal).
//   m_k        Q26 = mu_y + gain dt (int64 product, saturated to int32).
//   m          Q26 = sum w_k m_k (int64).
//   X_j        Q44 scaled, int64 = sum w (C + d d^T) + reg over w >= 2^-20, d = m_k - m in Q20
//              scaled (saturated at +-64 scaled units, ~180-350 standard deviations
//              of the block's largest variance), w d in Q24 (<= 2^30: int32).
//   s_b        per tick, common to both frames: the largest diagonal of X_0, X_1 in
//              block b lands in [2^25, 2^27) of Q30 (block floating point;
//              the product formula is invariant under a common diagonal D).
//   S_j        Q30 int32 = B X_j B^T, B = R / E blocks in Q30 (|B_ij| <= 1):
//              diagonal <= 2^29 (trace bound), M = S0 + S1 <= 2^30.
//   Cholesky   M = L L^T, L Q30 int32, sums in Q60 int64 (bounded by M_ii),
//              pivots in Q60; L_ii and 1/L_ii (block-floating Recip) by
//              sqrt_rsqrt_q60 (Newton, no division); a pivot below 2^-30 (of
//              the normalised M) or above 1 is numerical_failure.
//   delta      (mu1 - mu0) scaled, normalised by a per-tick power of two to
//              [2^29, 2^30) Q30; z = L^-1 delta, y = L^-T z (int64 Q30,
//              mul64x32 products); y shifted by 2^-h to |y| < 2^28 (int32),
//              r = S0 y (32 x 32 products), unscaled back to Q26.
//   output     positions Q26 m, quaternions Q30 (normalised: 1/|q| by sqrt_rsqrt_q60).
#pragma once

#include <cmath>
#include <cstdint>

#include "bipose/core/frames.hpp"
#include "bipose/core/status.hpp"
#include "bipose/runtime/fixed/linalg_q.hpp"
#include "bipose/runtime/fixed/qmath.hpp"
#include "bipose/core/mixture.hpp"
#include "bipose/core/model_file.hpp"
#include "bipose/runtime/model.hpp"

namespace bipose {
namespace fx {

/// Profiling hook: BIPOSE_FX_STAGE(n) marks the start of stage n of the
/// regression (0 GMR, 1 scaling + congruences, 2 Cholesky, 3 solves, 4 quaternion
/// normalisation); empty unless the including file defines it (the target bench).
#ifndef BIPOSE_FX_STAGE
#define BIPOSE_FX_STAGE(n) ((void)0)
#endif

constexpr int kTFrac = 16;  ///< time, Q16 s
constexpr int kPFrac = 26;  ///< positions and GMR means, Q26
constexpr int kQFrac = 30;  ///< quaternions, rotation entries, weights, Q30
constexpr int kO = bimanual::D - 1;  ///< outputs of a bimanual model (xi without t)
constexpr int kOPacked = kO * (kO + 1) / 2;

/// Output block of output i: 0 left pos, 1 left quat, 2 right pos, 3 right
/// quat (the table of core/frames.hpp).
static_assert(bimanual::kOutputBlockCount == 4, "block_of's comparisons");
BIPOSE_FX_INLINE constexpr int block_of(int i) noexcept {
  using bimanual::output_offset;
  return i < output_offset(1) ? 0 : (i < output_offset(2) ? 1 : (i < output_offset(3) ? 2 : 3));
}
// Plain int arrays copied from the table: indexed by a loop variable, the
// table's struct stride costs the M4F tick thousands of instructions.
constexpr int kBlockStart[4] = {bimanual::output_offset(0), bimanual::output_offset(1), bimanual::output_offset(2),
                                bimanual::output_offset(3)};
constexpr int kBlockSize[4] = {bimanual::output_size(0), bimanual::output_size(1), bimanual::output_size(2),
                               bimanual::output_size(3)};
BIPOSE_FX_INLINE constexpr int output_offset(int b) noexcept { return kBlockStart[b]; }
BIPOSE_FX_INLINE constexpr int output_size(int b) noexcept { return kBlockSize[b]; }

/// A pose in fixed point: p Q26 m, q Q30 unit [w, x, y, z].
struct PoseQ {
  i32 p[3] = {0, 0, 0};
  i32 q[4] = {i32(1) << 30, 0, 0, 0};
};

/// Saturating round-to-nearest of v * 2^frac, for load time, in T's own
/// precision (float on an M4F: no double soft-float linked). NaN gives 0:
/// callers check finiteness first where it matters. The tick's float
/// boundary uses the exact, refusing detail::ieee_to_q (fixed/reproducer_q.hpp).
template <class T>
inline i32 q_of(T v, int frac) noexcept {
  const T s = std::ldexp(v, frac);
  if (!(s == s)) return 0;
  if (s >= T(2147483648.0f)) return INT32_MAX;
  if (s <= T(-2147483648.0f)) return INT32_MIN;
  const T r = s < T(0) ? s - T(0.5f) : s + T(0.5f);
  if (r >= T(2147483648.0f)) return INT32_MAX;  // float rounding of s + 0.5
  if (r <= T(-2147483648.0f)) return INT32_MIN;
  return i32(r);
}

/// Fixed-point model of gmr-then-product, precomputed once from a model file (load).
template <int K_MAX, int P_MAX>
struct BimanualModelQ {
  static constexpr std::size_t uK = std::size_t(K_MAX), uP = std::size_t(P_MAX);
  bool loaded = false;
  int K = 0, P = 0;
  FrameKind kind[uP] = {};
  i32 quat_ref[3][4] = {};  ///< Q30: left, right, object references
  i32 mu_t[uP][uK] = {};    ///< Q16
  i32 isd[uP][uK] = {};     ///< 1/sigma_t, Q24
  i32 lw0[uP][uK] = {};     ///< Q16
  i32 mu_y[uP][uK][kO] = {};
  i32 gain[uP][uK][kO] = {};
  int gain_frac = 30;
  i32 cov[uP][uK][kOPacked] = {};  ///< packed upper (row-major), Q30 scaled
  int e[4] = {};                   ///< per-block exponents
  i64 reg44[4] = {};               ///< reg scaled, Q44
  i32 kp[2][3] = {}, kv[2][3] = {}, ko[2][3] = {}, kw[2][3] = {};  ///< gains, Q16
  i32 t_begin = INT32_MIN, t_end = INT32_MAX;  ///< trained time range (Model::input_range), Q16

  /// Validates the file's bytes (read_model in S arithmetic) and precomputes.
  template <class S = float>
  Status load(const std::uint8_t* bytes, std::size_t size,
              ReproductionOrder order = ReproductionOrder::gmr_then_product) noexcept {
    loaded = false;
    ModelView v;
    const Status st = read_model<bimanual::D, K_MAX, P_MAX, S>(bytes, size, v);
    if (st != Status::ok) return st;
    return load<S>(v, order);
  }

  /// Precomputes from a file validated by read_model (ModelView: the bytes
  /// themselves, no float Model in RAM), in S arithmetic (float: no double
  /// soft-float on an M3/M4F). The component terms come from the same
  /// functions as Model::load's (rt::time_marginal, rt::condition_on_time),
  /// one component at a time. Refuses a non-bimanual file (bad_schema) and
  /// product_then_gmr (unsupported_order: docs/fixed-point.md "Orders").
  template <class S = float>
  Status load(const ModelView& v, ReproductionOrder order = ReproductionOrder::gmr_then_product) noexcept {
    loaded = false;
    if (v.info.schema != Schema::bimanual || v.info.D != kO + 1) return Status::bad_schema;
    if (order != ReproductionOrder::gmr_then_product) return Status::unsupported_order;
    if (v.info.K > K_MAX || v.info.P > P_MAX || v.info.P < 1) return Status::dims_exceed_capacity;
    K = v.info.K;
    P = v.info.P;
    for (int j = 0; j < P; ++j) kind[j] = v.info.frame_kind[j];
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 4; ++c) quat_ref[r][c] = q_of(v.template quat_ref_as<S>(r, c), 30);
    for (int a = 0; a < 2; ++a)
      for (int i = 0; i < 3; ++i) {
        kp[a][i] = q_of(v.template gain_as<S>(a, 0, i), 16);
        kv[a][i] = q_of(v.template gain_as<S>(a, 1, i), 16);
        ko[a][i] = q_of(v.template gain_as<S>(a, 2, i), 16);
        kw[a][i] = q_of(v.template gain_as<S>(a, 3, i), 16);
      }
    // Saturating: an unbounded range (absurd model) becomes the whole Q16 line.
    const InputRange<S> range = rt::trained_time_range<S>(v);
    t_begin = q_of(range.begin, kTFrac);
    t_end = q_of(range.end, kTFrac);
    const S reg = v.template reg_as<S>();
    // Pass 1: per-block exponents from the largest conditional variance (+ reg)
    // over frames and components, and the Q format of the regression gains.
    S g[kO], c[kOPacked];
    S cmax[4] = {};
    S gmax = S(0);
    for (int j = 0; j < P; ++j)
      for (int k = 0; k < K; ++k) {
        rt::condition_on_time(v, j, k, g, c);
        for (int i = 0; i < kO; ++i) {
          const S d = c[la::pidx(i, i)] + reg;
          const int b = block_of(i);
          cmax[b] = d > cmax[b] ? d : cmax[b];
          const S ag = std::fabs(g[i]);
          gmax = ag > gmax ? ag : gmax;
        }
      }
    for (int b = 0; b < 4; ++b) {
      if (!(cmax[b] > S(0)) || !(cmax[b] < S(1e30f))) return Status::covariance_not_spd;
      int eb = 0;
      S x = cmax[b];
      for (int it = 0; it < 64 && x >= S(0.125f); ++it) { x *= S(0.25f); --eb; }
      for (int it = 0; it < 64 && x < S(0.03125f); ++it) { x *= S(4); ++eb; }
      e[b] = eb;
      reg44[b] = i64(q_of(reg, 2 * eb + 30)) * 16384;  // Q30 (< 2^27: reg <= cmax) -> Q44; no float -> int64 conversion
    }
    gain_frac = 30;
    while (gain_frac > 0 && std::ldexp(gmax, gain_frac) >= S(1073741824.0f)) --gain_frac;
    // Pass 2: the Q values, one component at a time.
    for (int j = 0; j < P; ++j)
      for (int k = 0; k < K; ++k) {
        S ist = S(0), lw = S(0);
        rt::time_marginal(v, j, k, S(std::log(v.template prior_as<S>(k))), ist, lw);
        rt::condition_on_time(v, j, k, g, c);
        mu_t[j][k] = q_of(v.template mu_as<S>(j, k, 0), 16);
        S isdv = ist > S(0) ? std::sqrt(ist) : S(0);
        if (isdv > S(127)) isdv = S(127);  // sigma_t >= 7.9 ms
        isd[j][k] = q_of(isdv, 24);
        lw0[j][k] = q_of(lw, 16);
        for (int i = 0; i < kO; ++i) {
          mu_y[j][k][i] = q_of(v.template mu_as<S>(j, k, i + 1), 26);
          gain[j][k][i] = q_of(g[i], gain_frac);
        }
        int p = 0;
        for (int r = 0; r < kO; ++r)
          for (int cc = r; cc < kO; ++cc, ++p)
            cov[j][k][p] = q_of(c[la::pidx(cc, r)], 30 + e[block_of(r)] + e[block_of(cc)]);
      }
    loaded = true;
    return Status::ok;
  }

};

/// Caller-owned scratch of the fixed-point tick (no state between ticks).
template <int K_MAX>
struct WorkspaceQ {
  static constexpr std::size_t uK = std::size_t(K_MAX);
  i64 logw[uK];
  i32 w[uK];
  i32 mk[uK][kO];
  i32 mean[2][kO];       ///< per-frame world means, Q26
  i64 X[2][kO * kO];     ///< per-frame GMR covariance, Q44 scaled (upper)
  i32 Xs[kO * kO];       ///< normalised, Q30
  i32 S0[kO * kO];       ///< frame 0, Q30 (upper)
  i32 M[kO * kO];        ///< S0 + S1 (upper) then L (lower, row-major)
  Recip inv_diag[kO];
  i64 v[kO];
};

/// Blocks of A for one frame: for each of the 4 output blocks its matrix
/// (row-major, Q30) and the translation of the position blocks (Q26).
struct FrameQ {
  i32 R[2][9];
  i32 E[2][16];
  i32 p[2][3];
  const i32* blk(int b) const noexcept { return b == 0 ? R[0] : (b == 1 ? E[0] : (b == 2 ? R[1] : E[1])); }
};

inline i32 mulq30(i32 a, i32 b) noexcept { return sat32((i64(a) * b + (i64(1) << 29)) >> 30); }

inline void rotation_q30(const i32* q, i32* R) noexcept {
  const i32 w = q[0], x = q[1], y = q[2], z = q[3];
  auto m2 = [](i32 a, i32 b) noexcept { return (i64(a) * b) >> 29; };  // 2 a b, Q30
  const i64 one = i64(1) << 30;
  R[0] = sat32(one - m2(y, y) - m2(z, z));
  R[1] = sat32(m2(x, y) - m2(w, z));
  R[2] = sat32(m2(x, z) + m2(w, y));
  R[3] = sat32(m2(x, y) + m2(w, z));
  R[4] = sat32(one - m2(x, x) - m2(z, z));
  R[5] = sat32(m2(y, z) - m2(w, x));
  R[6] = sat32(m2(x, z) - m2(w, y));
  R[7] = sat32(m2(y, z) + m2(w, x));
  R[8] = sat32(one - m2(x, x) - m2(y, y));
}

inline i32 neg_sat(i32 v) noexcept { return v == INT32_MIN ? INT32_MAX : -v; }

inline void qmatrix_q30(const i32* q, i32* E) noexcept {
  const i32 w = q[0], x = q[1], y = q[2], z = q[3];
  const i32 e[16] = {w, neg_sat(x), neg_sat(y), neg_sat(z), x, w, neg_sat(z), y,
                     y, z, w, neg_sat(x), z, neg_sat(y), x, w};
  for (int i = 0; i < 16; ++i) E[i] = e[i];
}

/// for_left: pose whose R, E act on the left-arm variables; for_right likewise.
inline void set_frame(FrameQ& f, const PoseQ& for_left, const PoseQ& for_right) noexcept {
  const PoseQ* ps[2] = {&for_left, &for_right};
  for (int a = 0; a < 2; ++a) {
    rotation_q30(ps[a]->q, f.R[a]);
    qmatrix_q30(ps[a]->q, f.E[a]);
    for (int i = 0; i < 3; ++i) f.p[a][i] = ps[a]->p[i];
  }
}

/// q or -q, whichever lies in ref's hemisphere (tie: first non-zero component positive).
inline void align_q(const i32* q, const i32* ref, i32* out) noexcept {
  i64 d = 0;
  for (int c = 0; c < 4; ++c) d += i64(q[c]) * ref[c];
  bool flip = d < 0;
  if (d == 0)
    for (int c = 0; c < 4; ++c)
      if (q[c] != 0) {
        flip = q[c] < 0;
        break;
      }
  for (int c = 0; c < 4; ++c) out[c] = flip ? neg_sat(q[c]) : q[c];
}

/// opposite_hemisphere (core/quaternion.hpp) in fixed point: q . ref < 0 for
/// two quaternion blocks of any one Q format (|entries| < 2^31; each product of
/// the entries shifted by 2 fits 2^58, the sum of four 2^60).
inline bool opposite_hemisphere_q(const i32* q, const i32* ref) noexcept {
  i64 d = 0;
  for (int c = 0; c < 4; ++c) d += i64(q[c] >> 2) * i64(ref[c] >> 2);
  return d < 0;
}

/// The hemisphere rule (docs/runtime.md "Hemispheres"): frame f's world
/// output mean (Q26) is negated on each quaternion block that lies opposite to
/// frame 0's mean0, and with it the block's E, so that the congruence gives
/// the covariance of the negated block.
inline void align_frame_quaternion_blocks_q(FrameQ& f, i32* mean, const i32* mean0) noexcept {
  for (int a = 0; a < 2; ++a) {
    const int s = output_offset(2 * a + 1);
    if (!opposite_hemisphere_q(mean + s, mean0 + s)) continue;
    for (int c = 0; c < 4; ++c) mean[s + c] = neg_sat(mean[s + c]);
    for (int i = 0; i < 16; ++i) f.E[a][i] = neg_sat(f.E[a][i]);
  }
}

/// GMR on t in frame j: means into ws.mk, mixture mean (frame-local, Q26)
/// into mloc, covariance (Q44 scaled, upper triangle of row-major) into ws.X[xi].
template <int K_MAX, int P_MAX>
inline void gmr_frame_q(const BimanualModelQ<K_MAX, P_MAX>& m, WorkspaceQ<K_MAX>& ws, int j, i32 t, i32* mloc,
                        int xi, bool with_cov) noexcept {
  const int K = m.K;
  const int gsh = kPFrac - kTFrac - m.gain_frac;  // gain * dt (Q(gf+16)) -> Q26
  i64 dts[std::size_t(K_MAX)];
  for (int k = 0; k < K; ++k) {
    i64 dt = i64(t) - m.mu_t[j][k];
    dts[k] = dt;
    i64 z = (dt * m.isd[j][k]) >> 24;  // Q16, |dt| < 2^32, isd < 2^31
    const i64 zl = i64(1) << 30;       // 2^14 sigma
    z = z > zl ? zl : (z < -zl ? -zl : z);
    ws.logw[k] = i64(m.lw0[j][k]) - ((z * z) >> 17);
  }
  softmax_q30(K, ws.logw, ws.w);
  i64 acc[kO] = {};
  for (int k = 0; k < K; ++k) {
    if (!formed(ws.w[k])) continue;  // Q30 weights: the rule of the float tick
    const i64 dt = dts[k] > (i64(1) << 31) ? (i64(1) << 31) : (dts[k] < -(i64(1) << 31) ? -(i64(1) << 31) : dts[k]);
    for (int i = 0; i < kO; ++i) {
      const i32 mki = sat32(i64(m.mu_y[j][k][i]) + shift64(i64(m.gain[j][k][i]) * dt, gsh));
      ws.mk[k][i] = mki;
      acc[i] += i64(ws.w[k]) * mki;
    }
  }
  for (int i = 0; i < kO; ++i) mloc[i] = sat32((acc[i] + (i64(1) << 29)) >> 30);
  if (!with_cov) return;
  // X = reg I + sum over the active components of (w C) >> 16 (Q60 -> Q44) and
  // (w d) d^T (Q24 x Q20 = Q44), d = m_k - m scaled (Q20). w d in Q24, not
  // Q20: truncated to Q20 it cost X 2^-20 |d| per component, which the
  // product amplifies by (S0 + S1)^-1 (mu1 - mu0) (0.08 mm on random models
  // whose components lie far apart). Component by component, so that
  // the inner loop walks C and X with pointers (the entry-by-entry order
  // spilled its index arithmetic on the M3).
  i64* X = ws.X[xi];
  for (int r = 0; r < kO; ++r)
    for (int c = r; c < kO; ++c) X[r * kO + c] = r == c ? m.reg44[block_of(r)] : 0;
  for (int k = 0; k < K; ++k) {
    const i32 w = ws.w[k];
    // Components below 2^-20 are left out of the covariance only (the mean
    // keeps them): each changes X by < 2^-20 (C + d d^T). Measured (tests/
    // fixed_point): worst attractor error 0.005 -> 0.007 mm, 5 % fewer instructions.
    if (w < (i32(1) << 10)) continue;
    i32 d[kO], wd[kO];
    for (int i = 0; i < kO; ++i) {
      const i64 di = shift64(i64(ws.mk[k][i]) - mloc[i], m.e[block_of(i)] - 6);  // Q20 scaled
      const i64 lim = i64(1) << 26;
      d[i] = i32(di > lim ? lim : (di < -lim ? -lim : di));
      wd[i] = i32((i64(w) * d[i]) >> 26);  // |w d| <= 2^30 2^26 2^-26
    }
    const i32* cv = m.cov[j][k];
    for (int r = 0; r < kO; ++r) {
      const i32 wdr = wd[r];
      i64* x = X + r * kO + r;
      for (const i32* dc = d + r; dc != d + kO; ++dc) *x++ += ((i64(w) * *cv++) >> 16) + i64(wdr) * *dc;
    }
  }
}

/// out = B v + b (world means, Q26) for frame f; v frame-local Q26.
inline void affine_q(const FrameQ& f, const i32* v, i32* out) noexcept {
  for (int b = 0; b < 4; ++b) {
    const int s = output_offset(b), n = output_size(b);
    const i32* B = f.blk(b);
    for (int r = 0; r < n; ++r) {
      i64 a = 0;
      for (int c = 0; c < n; ++c) a += i64(B[r * n + c]) * v[s + c];
      a = (a + (i64(1) << 29)) >> 30;
      if (b == 0 || b == 2) a += f.p[b / 2][r];
      out[s + r] = sat32(a);
    }
  }
}

/// One block pair (a <= b) of S = B X B^T: S_ab = B_a (X_ab B_b^T), sizes fixed
/// at compile time (fully unrolled: 2 NA NB (NA + NB)/2 multiply-adds). On a
/// diagonal block (kDiag) only its upper triangle is formed: nothing reads the rest.
template <int NA, int NB, bool kDiag = false>
inline void congruence_pair(const i32* Ba, const i32* Bb, const i32* X, int ra, int cb, i32* S) noexcept {
  i32 T[std::size_t(NA * NB)];
  for (int i = 0; i < NA; ++i) {
    const i32* xr = X + (ra + i) * kO + cb;
    for (int c = 0; c < NB; ++c) {
      i64 acc = 0;
#pragma GCC unroll 4
      for (int q = 0; q < NB; ++q) acc += i64(xr[q]) * Bb[c * NB + q];
      T[i * NB + c] = sat32((acc + (i64(1) << 29)) >> 30);
    }
  }
  for (int i = 0; i < NA; ++i) {
    i32* sr = S + (ra + i) * kO + cb;
    for (int c = kDiag ? i : 0; c < NB; ++c) {
      i64 acc = 0;
#pragma GCC unroll 4
      for (int q = 0; q < NA; ++q) acc += i64(Ba[i * NA + q]) * T[q * NB + c];
      sr[c] = sat32((acc + (i64(1) << 29)) >> 30);
    }
  }
}

/// S = B X B^T (upper block triangle, row-major, Q30) from the symmetric Xs
/// (upper triangle; the diagonal blocks are mirrored first).
template <int K_MAX>
inline void congruence_q(const FrameQ& f, WorkspaceQ<K_MAX>& ws, i32* S) noexcept {
  i32* X = ws.Xs;
  for (int b = 0; b < 4; ++b)
    for (int r = 1; r < output_size(b); ++r)
      for (int c = 0; c < r; ++c) X[(output_offset(b) + r) * kO + output_offset(b) + c] = X[(output_offset(b) + c) * kO + output_offset(b) + r];
  const i32 *R0 = f.R[0], *E0 = f.E[0], *R1 = f.R[1], *E1 = f.E[1];
  congruence_pair<3, 3, true>(R0, R0, X, 0, 0, S);
  congruence_pair<3, 4>(R0, E0, X, 0, 3, S);
  congruence_pair<3, 3>(R0, R1, X, 0, 7, S);
  congruence_pair<3, 4>(R0, E1, X, 0, 10, S);
  congruence_pair<4, 4, true>(E0, E0, X, 3, 3, S);
  congruence_pair<4, 3>(E0, R1, X, 3, 7, S);
  congruence_pair<4, 4>(E0, E1, X, 3, 10, S);
  congruence_pair<3, 3, true>(R1, R1, X, 7, 7, S);
  congruence_pair<3, 4>(R1, E1, X, 7, 10, S);
  congruence_pair<4, 4, true>(E1, E1, X, 10, 10, S);
}

inline int bits64(u64 v) noexcept { return v == 0 ? 0 : 64 - clz64(v); }

/// Normalises the two quaternion blocks of x (Q26) into out (Q30); false on a
/// (near-)zero norm.
inline bool normalise_quats_q(const i32* x, i32* out) noexcept {
  for (int i = 0; i < kO; ++i) out[i] = x[i];
  for (int b = 1; b < 4; b += 2) {
    const int s = output_offset(b);
    u64 n2 = 0;
    for (int c = 0; c < 4; ++c) n2 += u64(i64(x[s + c]) * x[s + c]);
    if (n2 < (u64(1) << 24) || n2 >= (u64(1) << 62)) return false;  // |x| < 2^-14 or >= 32
    // 1/|x| without isqrt and division: n2 (Q52) read as Q60 is |x|^2 / 2^8, so
    // the reciprocal of its square root turns the Q26 x into Q30 x / |x|.
    Recip rc;
    (void)sqrt_rsqrt_q60(n2, rc);
    for (int c = 0; c < 4; ++c) out[s + c] = sat32(mul64x32(i64(x[s + c]), rc.mant, rc.sh));
  }
  return true;
}

/// The fixed-point regress_bimanual (gmr-then-product): out[14] = attractor
/// [xL Q26, qL Q30, xR Q26, qR Q30]. Inputs as PoseQ (unit quaternions).
/// t (Q16; fx::q_of saturates any finite time into +-32768 s)
/// outside the trained range [t_begin, t_end] is regressed at the nearest end
/// and returns time_clamped (valid outputs), as the float runtime.
template <int K_MAX, int P_MAX>
inline Status regress_bimanual_q(const BimanualModelQ<K_MAX, P_MAX>& m, WorkspaceQ<K_MAX>& ws, i32 t_in,
                                 const PoseQ& left_in, const PoseQ& right_in, const PoseQ& object_in,
                                 i32* out) noexcept {
  if (!m.loaded) return Status::no_model;
  const bool clamped = t_in < m.t_begin || t_in > m.t_end;
  const i32 t = t_in < m.t_begin ? m.t_begin : (t_in > m.t_end ? m.t_end : t_in);
  const Status done = clamped ? Status::time_clamped : Status::ok;
  PoseQ left = left_in, right = right_in, object = object_in;
  align_q(left_in.q, m.quat_ref[0], left.q);
  align_q(right_in.q, m.quat_ref[1], right.q);
  align_q(object_in.q, m.quat_ref[2], object.q);
  FrameQ fr[2];
  const int P = m.P;
  i32 mloc[kO];
  BIPOSE_FX_STAGE(0);
  for (int j = 0; j < P; ++j) {
    if (m.kind[j] == FrameKind::partner) set_frame(fr[j], right, left);
    else set_frame(fr[j], object, object);
    gmr_frame_q(m, ws, j, t, mloc, j, P == 2);
    affine_q(fr[j], mloc, ws.mean[j]);
    if (j > 0) align_frame_quaternion_blocks_q(fr[j], ws.mean[j], ws.mean[0]);
  }
  if (P == 1) return normalise_quats_q(ws.mean[0], out) ? done : Status::numerical_failure;
  BIPOSE_FX_STAGE(1);
  // Per-block shift common to both frames.
  int sb[4];
  for (int b = 0; b < 4; ++b) {
    i64 mx = 0;
    for (int j = 0; j < 2; ++j)
      for (int i = output_offset(b); i < output_offset(b) + output_size(b); ++i) {
        const i64 v = ws.X[j][i * kO + i];
        mx = v > mx ? v : mx;
      }
    if (mx <= 0) return Status::numerical_failure;
    sb[b] = (bits64(u64(mx)) - 41 + 1) >> 1;  // top bit of mx >> (2 s_b + 14) at 25 or 26
  }
  for (int j = 1; j >= 0; --j) {
    // Q44 -> Q30 by 2^-(s_a + s_b + 14), one shift per block pair (a right
    // shift unless X is tiny: s_a + s_b > -14).
    for (int ba = 0; ba < 4; ++ba)
      for (int bb = ba; bb < 4; ++bb) {
        const int sh = sb[ba] + sb[bb] + 14;
        for (int r = output_offset(ba); r < output_offset(ba) + output_size(ba); ++r)
          for (int c = bb == ba ? r : output_offset(bb); c < output_offset(bb) + output_size(bb); ++c) {
            const i64 x = ws.X[j][r * kO + c];
            ws.Xs[r * kO + c] = sh > 0 && sh < 32 ? sat32_shr(x, sh) : sat32(sh >= 0 ? x >> sh : shift64(x, -sh));
          }
      }
    congruence_q(fr[j], ws, j == 0 ? ws.S0 : ws.M);
  }
  BIPOSE_FX_STAGE(2);
  i32* L = ws.M;  // upper of S1 -> M = S0 + S1 (upper) -> L (lower, row-major; M(j, i) read from upper)
  for (int r = 0; r < kO; ++r)
    for (int c = r; c < kO; ++c) L[r * kO + c] = sat32(i64(L[r * kO + c]) + ws.S0[r * kO + c]);
  if (!cholesky_q<kO>(L, ws.inv_diag)) return Status::numerical_failure;
  BIPOSE_FX_STAGE(3);
  // delta = D (mu1 - mu0), normalised by 2^-g.
  i64* v = ws.v;
  u64 vmax = 0;
  for (int i = 0; i < kO; ++i) {
    const int b = block_of(i);
    v[i] = shift64(i64(ws.mean[1][i]) - ws.mean[0][i], 4 + m.e[b] - sb[b]);
    const u64 a = u64(v[i] < 0 ? -v[i] : v[i]);
    vmax = a > vmax ? a : vmax;
  }
  i32 x[kO];
  for (int i = 0; i < kO; ++i) x[i] = ws.mean[0][i];
  if (vmax != 0) {
    const int g = bits64(vmax) - 30;  // max |v| 2^-g in [2^29, 2^30)
    for (int i = 0; i < kO; ++i) v[i] = shift64(v[i], -g);
    forward_q<kO>(L, ws.inv_diag, v);   // z = L^-1 v
    backward_q<kO>(L, ws.inv_diag, v);  // y = L^-T z
    // y to int32 by a power of two 2^-h (|y 2^-h| < 2^28: 14 products with
    // any int32 S0_ij sum below 2^63), so that S0 y is 32 x 32 multiply-
    // accumulates; the shift costs y bits below 2^-28 of its largest entry only.
    u64 ymax = 0;
    for (int i = 0; i < kO; ++i) {
      const u64 a = u64(v[i] < 0 ? -v[i] : v[i]);
      ymax = a > ymax ? a : ymax;
    }
    const int h = bits64(ymax) > 28 ? bits64(ymax) - 28 : 0;
    i32 y[kO];
    for (int i = 0; i < kO; ++i) y[i] = i32(v[i] >> h);
    for (int r = 0; r < kO; ++r) {  // mu = mu0 + D^-1 2^g S0 y, S0 from its upper triangle
      i64 a = 0;
      const i32* s = ws.S0 + r;
      for (int c = 0; c < r; ++c, s += kO) a += i64(*s) * y[c];
      for (int c = r; c < kO; ++c, ++s) a += i64(*s) * y[c];
      const int b = block_of(r);
      x[r] = sat32(i64(x[r]) + shift64(a, h - 30 + g - (4 + m.e[b] - sb[b])));
    }
  }
  BIPOSE_FX_STAGE(4);
  return normalise_quats_q(x, out) ? done : Status::numerical_failure;
}

}  // namespace fx
}  // namespace bipose
