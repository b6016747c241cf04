// Integer kernels of the fixed-point runtime (docs/fixed-point.md).
// Freestanding: int32 storage, int64 accumulation, no libm, no heap, noexcept,
// bounded loops. Arithmetic right shifts of negative values are floor
// divisions (GCC / C++20 semantics). Q-format notation: Qn = value * 2^n.
#pragma once

#include <climits>
#include <cstdint>

namespace bipose {
namespace fx {

using i32 = std::int32_t;
using i64 = std::int64_t;
using u32 = std::uint32_t;
using u64 = std::uint64_t;

/// Saturating int64 -> int32. Written as "fits its own truncation" so that the
/// common case is one compare of the high word with the low word's sign (two
/// 64-bit compares otherwise, on ARMv7-M).
constexpr i32 sat32(i64 v) noexcept { return i32(v) == v ? i32(v) : (v < 0 ? INT32_MIN : INT32_MAX); }

/// Saturating int64 addition.
constexpr i64 sat_add64(i64 a, i64 b) noexcept {
  if (b > 0 && a > INT64_MAX - b) return INT64_MAX;
  if (b < 0 && a < INT64_MIN - b) return INT64_MIN;
  return a + b;
}

#define BIPOSE_FX_INLINE inline __attribute__((always_inline))

/// v * 2^s for s of either sign (s in [-63, 62]); a left shift saturates.
BIPOSE_FX_INLINE i64 shift64(i64 v, int s) noexcept {
  if (s >= 0) {
    if (s > 62) return v == 0 ? 0 : (v > 0 ? INT64_MAX : INT64_MIN);
    const i64 lim = INT64_MAX >> s;
    if (v > lim) return INT64_MAX;
    if (v < -lim) return INT64_MIN;
    return v * (i64(1) << s);
  }
  if (s < -63) return v < 0 ? -1 : 0;
  return v >> (-s);
}

/// sat32(v >> sh) for 0 < sh < 32 from the two 32-bit words of v (ARMv7-M
/// has no 64-bit shifter: GCC's generic 64-bit shift by a variable is ten
/// instructions): the low word of the result is (lo >> sh) | (hi << (32 - sh)),
/// its high word hi >> sh.
BIPOSE_FX_INLINE i32 sat32_shr(i64 v, int sh) noexcept {
  const u32 lo = u32(u64(v));
  const i32 hi = i32(u32(u64(v) >> 32));
  const i32 r = i32((lo >> sh) | (u32(hi) << (32 - sh)));
  return (hi >> sh) == (r >> 31) ? r : (hi < 0 ? INT32_MIN : INT32_MAX);
}

/// (a * b) >> sh (floor) for a 64-bit a and a 32-bit b, 0 <= sh <= 32, without
/// a 128-bit type: a = ah 2^32 + al, al in [0, 2^32): (ah b) 2^(32-sh) + (al b) >> sh.
/// The caller keeps |a b| 2^-sh below 2^62 (the high part saturates).
BIPOSE_FX_INLINE i64 mul64x32(i64 a, i32 b, int sh) noexcept {
  const i64 ah = a >> 32;
  const i64 al = i64(u64(a) & 0xFFFFFFFFu);
  return shift64(ah * b, 32 - sh) + ((al * b) >> sh);
}

/// sum over p < n of (a[p] * b[p * kStride]) >> 30 (each term floored), for
/// the callers' bounds (L entries <= 2^30, solve vectors < 2^59): no
/// saturation checks. a = ah 2^32 + al, al in [0, 2^32): each term is
/// ah b 4 + (al b) >> 30; the ah b products are summed first (one smlal each,
/// the high word read as an int32) and multiplied by 4 once. The same value
/// as term by term.
template <int kStride>
BIPOSE_FX_INLINE i64 dot64x32_q30(const i64* a, const i32* b, int n) noexcept {
  i64 hi = 0, lo = 0;
  for (int p = 0; p < n; ++p, b += kStride) {
    const u64 ap = u64(a[p]);
    hi += i64(i32(u32(ap >> 32))) * *b;
    lo += i64(u64(u32(ap)) * u64(i64(*b))) >> 30;  // al b mod 2^64 = al b (|al b| < 2^63)
  }
  return hi * 4 + lo;
}

/// Count of leading zeros of a non-zero uint64 (CLZ on ARMv7-M).
BIPOSE_FX_INLINE int clz64(u64 v) noexcept { return __builtin_clzll(v); }

/// floor(sqrt(v)) of a uint64 (bit by bit, 32 iterations).
inline u32 isqrt64(u64 v) noexcept {
  u64 res = 0, bit = u64(1) << 62;
  while (bit > v) bit >>= 2;
  while (bit != 0) {
    if (v >= res + bit) {
      v -= res + bit;
      res = (res >> 1) + bit;
    } else {
      res >>= 1;
    }
    bit >>= 2;
  }
  return u32(res);
}

/// Block-floating reciprocal of a positive Q30 value x: 1/x = mant 2^(k-32) *
/// 2^30 / 2^30 with mant in [2^30, 2^31), so that for any Q30 (int64) q,
/// q / x in Q30 = mul64x32(q, mant, sh), sh = 32 - k in [0, 32].
struct Recip {
  i32 mant = 0;
  int sh = 0;
};
inline Recip recip_q30(i32 x) noexcept {
  Recip r;
  if (x <= 0) return r;
  const u64 inv = (u64(1) << 62) / u64(x);  // = 2^32 / x_real, in [2^30, 2^62]
  const int k = 33 - clz64(inv);            // inv >> k in [2^30, 2^31), k in [0, 32]
  r.mant = i32(inv >> k);
  r.sh = 32 - k;
  return r;
}

/// sqrt and reciprocal sqrt of a Q60 value v >= 2^4 at once (the Cholesky
/// pivot), without division: v normalised by an even shift to x in
/// [2^62, 2^64), its top 32 bits xr = x 2^-64 in [1/4, 1); r = 1/sqrt(xr) by 4
/// Newton steps r <- r (3 - xr r^2) / 2 from a linear start (error < 1e-9
/// relative); sqrt(xr) = xr r. Returns sqrt(v) (the Q30 value of the square
/// root, below 2^32) and 1/sqrt as a Recip (q / sqrt in Q30 = mul64x32(q,
/// mant, sh)), for any v >= 2^4.
inline u32 sqrt_rsqrt_q60(u64 v, Recip& inv) noexcept {
  const int lz = clz64(v) & ~1;
  const u64 x = u64(v << lz) >> 32;                      // Q32 of xr, in [2^30, 2^32)
  i64 r = i64(2401279517u) - i64((x * 1427247693u) >> 32);  // Q30: 2.2363 - 1.3292 xr
  for (int it = 0; it < 4; ++it) {
    const u64 r2 = u64(r * r) >> 30;      // Q30, r^2 <= 4
    const i64 t = i64((x * r2) >> 32);    // Q30 of xr r^2
    r = (r * ((i64(3) << 30) - t)) >> 31;  // Q30
  }
  const u64 s30 = (x * u64(r)) >> 32;  // Q30 of sqrt(xr), in [1/2, 1)
  const int half = lz / 2;             // sqrt(v) = sqrt(xr) 2^(32 - lz/2)
  inv.mant = r >= (i64(1) << 31) ? INT32_MAX : i32(r);
  inv.sh = 32 - half;
  return half >= 2 ? u32(s30 >> (half - 2)) : u32(s30 << (2 - half));
}

/// e^(d) for d <= 0 in Q16 (int64, any magnitude); result in Q30, (0, 2^30];
/// 0 below -22 nats. 2^n 2^f with a degree-6 polynomial (error < 1.3e-7 + rounding).
inline i64 exp_neg_q30(i64 d_q16) noexcept {
  constexpr i64 kCut = -(i64(22) << 16);
  if (d_q16 <= kCut) return 0;
  if (d_q16 >= 0) return i64(1) << 30;
  constexpr i64 kLog2e = 1549082005;  // log2(e) in Q30
  const i64 y = (d_q16 * kLog2e) >> 16;
  const i64 n = (y + (i64(1) << 29)) >> 30;
  const i64 f = y - n * (i64(1) << 30);
  constexpr i64 c[7] = {1073741824, 744261118, 257941248, 59597083, 10327387, 1431680, 165394};
  i64 p = c[6];
  for (int i = 5; i >= 0; --i) p = c[i] + ((p * f) >> 30);
  const i64 s = -n;
  if (s >= 31) return 0;
  if (s == 0) return p;
  return (p + (i64(1) << (s - 1))) >> s;
}

/// Softmax: log weights logw[0..K) in Q16 (int64, any values) -> weights w in
/// Q30 summing to 2^30 within K LSB (max-subtraction: the largest is e^0).
inline void softmax_q30(int K, const i64* logw, i32* w) noexcept {
  i64 mx = logw[0];
  for (int k = 1; k < K; ++k) mx = logw[k] > mx ? logw[k] : mx;
  u64 sum = 0;
  for (int k = 0; k < K; ++k) {
    const i64 e = exp_neg_q30(logw[k] - mx);  // difference <= 0; saturated log weights stay >= -2^62
    w[k] = i32(e);
    sum += u64(e);
  }
  const u64 inv = (u64(1) << 62) / sum;  // sum >= 2^30: inv <= 2^32
  for (int k = 0; k < K; ++k) w[k] = i32((u64(w[k]) * inv + (u64(1) << 31)) >> 32);
}

}  // namespace fx
}  // namespace bipose
