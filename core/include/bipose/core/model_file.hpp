// The bipose model file: writer and never-trusting reader (spec: docs/model-format.md).
//
// Little-endian, fixed-size header, payload, CRC-32 (IEEE 802.3, reflected,
// poly 0xEDB88320) of every byte before it. All multi-byte values are
// assembled byte by byte (memcpy-free, endian-independent): nothing is ever
// aliased onto the buffer, and no read goes past `size`.
//
//   off  size  field
//     0     8  magic "BIPOSEMF"
//     8     2  format version (kModelFormatVersion)
//    10     1  schema: 1 bimanual (D = 15, frames partner/object), 2 generic
//    11     1  payload scalar: 1 float32, 2 float64
//    12     2  D  (variables; index 0 is the GMR input, time)
//    14     2  K  (components)
//    16     2  P  (frames)
//    18     2  Q  (hemisphere references, <= kMaxQuatBlocks; bimanual: 3 =
//                 left block at 4, right block at 11, object frame (start 0))
//    20     8  frame kind per frame (kMaxFramesInFile entries; 0 generic, 1 partner, 2 object)
//    28    16  first index in xi of each quaternion block (u16 x 8; 0 = not in xi)
//    44   256  hemisphere reference of each quaternion block (f64 x 4 x 8, [w,x,y,z])
//   300   192  gains, f64: left {kp, kv, ko, kw} x 3, then right
//   492     4  training iterations (u32, bits 0..30) and bit 31 set when EM
//                 stopped at its iteration cap with the tolerance unmet
//   496     8  training average log-likelihood (f64)
//   504     8  BIC (f64)
//   512     8  regularisation used in training (f64; GMR output covariance)
//   520     4  payload length in bytes (u32)
//   524    16  largest attractor speed, m/s, left and right (f64 x 2; 0 = no guard)
//   540    16  largest attractor angular rate, rad/s, left and right (f64 x 2; 0 = no guard)
//   556        payload: D names (16 bytes each, NUL padded), priors[K],
//              mu[P][K][D], sigma[P][K][D][D] (frame-local, row-major), scalars
//   556+L   4  CRC-32
//
// Version 1 had no attractor bounds: its payload starts at 524. It is still
// read, with both bounds 0 (no guard), so its outputs are those of before.
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>

#include "bipose/core/attractor.hpp"
#include "bipose/core/frames.hpp"
#include "bipose/core/limits.hpp"
#include "bipose/core/linalg.hpp"
#include "bipose/core/status.hpp"

namespace bipose {

constexpr std::uint16_t kModelFormatVersion = 2;
/// The oldest version read_model accepts (its header has no attractor bounds).
constexpr std::uint16_t kModelFormatVersionMin = 1;
constexpr int kMaxQuatBlocks = 8;
constexpr int kMaxFramesInFile = 8;
constexpr int kVarNameLen = 16;
/// Header size of the version the writer writes; version 1's was kModelHeaderSizeV1.
constexpr std::size_t kModelHeaderSize = 556;
constexpr std::size_t kModelHeaderSizeV1 = 524;
constexpr std::size_t model_header_size(std::uint16_t version) noexcept {
  return version == 1 ? kModelHeaderSizeV1 : kModelHeaderSize;
}
constexpr double kPriorSumTolerance = 1e-6;
/// The regularisation a model may carry: a variance added to every covariance
/// in training and to the GMR output covariance, 0 <= reg <= kMaxReg (train
/// --reg is checked against the same bound). Beyond it the regularisation,
/// not the data, is the model.
constexpr double kMaxReg = 1e6;
/// The training-iterations field (offset 492): the count in the low 31 bits,
/// and kEmCappedBit when EM stopped at --max-iter while --tol was not met.
/// Files written before the flag existed never set it (--max-iter <= 10^6).
constexpr std::uint32_t kEmIterationsMask = 0x7FFFFFFFu;
constexpr std::uint32_t kEmCappedBit = 0x80000000u;

/// A variable name: 1..kVarNameMax bytes, each one var_name_char accepts,
/// stored NUL padded in kVarNameLen bytes; the D names of a model are
/// distinct. The writer refuses (bad_var_name) rather than cut a longer name,
/// so two names can never collide by truncation, and every name prints as-is
/// and reads back as itself from what the tools write: a CSV header (no ',',
/// no '"' quoting, no space the readers trim, no ';' or leading '#' the CSV
/// reader refuses), a JSON string (no '"' or backslash), a `//` comment of
/// generated C++ (no backslash continuing it) and the space-separated list of
/// `inspect`.
constexpr int kVarNameMax = kVarNameLen - 1;
/// Printable ASCII without space (0x21..0x7E) but for the bytes of
/// kVarNameForbidden (also what the tools' messages list).
constexpr char kVarNameForbidden[] = "\",#;\\";
constexpr bool var_name_char(char c) noexcept {
  if (c <= 0x20 || c > 0x7E) return false;
  for (const char* f = kVarNameForbidden; *f != '\0'; ++f)
    if (c == *f) return false;
  return true;
}

enum class Schema : std::uint8_t { bimanual = 1, generic = 2 };
enum class PayloadScalar : std::uint8_t { f32 = 1, f64 = 2 };
enum class FrameKind : std::uint8_t { generic = 0, partner = 1, object = 2 };

/// Everything in the header. Gains are per arm (0 left, 1 right), [kp, kv, ko, kw][axis].
struct ModelInfo {
  Schema schema = Schema::generic;
  PayloadScalar scalar = PayloadScalar::f64;
  std::uint16_t D = 0, K = 0, P = 0, Q = 0;
  FrameKind frame_kind[kMaxFramesInFile] = {};
  std::uint16_t quat_start[kMaxQuatBlocks] = {};
  double quat_ref[kMaxQuatBlocks][4] = {};
  double gains[2][4][3] = {};
  std::uint32_t iterations = 0;  // <= kEmIterationsMask
  bool em_capped = false;         // EM stopped at its iteration cap, tolerance unmet
  double loglik = 0.0;
  double bic = 0.0;
  double reg = 0.0;
  std::uint32_t payload_len = 0;
  /// The version read (the writer always writes kModelFormatVersion); it sets the header size.
  std::uint16_t version = kModelFormatVersion;
  /// The runtime's attractor guard (docs/runtime.md "Attractor guard"): the
  /// largest speed [m/s] and angular rate [rad/s] of each arm's attractor
  /// (0 left, 1 right); 0 = no guard (and every version-1 file). Finite,
  /// 0 <= value <= kMaxInputMagnitude.
  double max_attractor_speed[2] = {0.0, 0.0};
  double max_attractor_rate[2] = {0.0, 0.0};
};

/// The bimanual schema's header fields, the one place they are set: D = 15,
/// the arms' quaternion blocks (bimanual::kLeftQuat, kRightQuat) and the
/// object stream's reference (quat_start 0), the frame kinds ({partner, object}
/// for P = 2, {object} for P = 1) and the gains. refs: the left, right and
/// object hemisphere references. The scalar and the training fields are the
/// caller's.
inline void set_bimanual_header(ModelInfo& m, int P, const Quat<double> (&refs)[3],
                                const ArmGains<double> (&gains)[2]) noexcept {
  m.schema = Schema::bimanual;
  m.D = static_cast<std::uint16_t>(bimanual::D);
  m.P = static_cast<std::uint16_t>(P);
  m.Q = 3;
  m.quat_start[0] = bimanual::kLeftQuat;
  m.quat_start[1] = bimanual::kRightQuat;
  m.quat_start[2] = 0;
  for (int q = 0; q < 3; ++q)
    for (int c = 0; c < 4; ++c) m.quat_ref[q][c] = refs[q][c];
  m.frame_kind[0] = P == 2 ? FrameKind::partner : FrameKind::object;
  if (P == 2) m.frame_kind[1] = FrameKind::object;
  for (int a = 0; a < 2; ++a)
    for (int i = 0; i < 3; ++i) {
      m.gains[a][0][i] = gains[a].kp[i];
      m.gains[a][1][i] = gains[a].kv[i];
      m.gains[a][2][i] = gains[a].ko[i];
      m.gains[a][3][i] = gains[a].kw[i];
    }
}

namespace detail {

inline std::uint32_t crc32_update(std::uint32_t crc, const std::uint8_t* p, std::size_t n) noexcept {
  crc = ~crc;
  for (std::size_t i = 0; i < n; ++i) {
    crc ^= p[i];
    for (int b = 0; b < 8; ++b) crc = (crc >> 1) ^ (0xEDB88320u & (0u - (crc & 1u)));
  }
  return ~crc;
}

inline void put_u8(std::uint8_t* p, std::uint8_t v) noexcept { p[0] = v; }
inline void put_u16(std::uint8_t* p, std::uint16_t v) noexcept {
  p[0] = static_cast<std::uint8_t>(v & 0xFFu);
  p[1] = static_cast<std::uint8_t>(v >> 8);
}
inline void put_u32(std::uint8_t* p, std::uint32_t v) noexcept {
  for (int i = 0; i < 4; ++i) p[i] = static_cast<std::uint8_t>((v >> (8 * i)) & 0xFFu);
}
inline void put_u64(std::uint8_t* p, std::uint64_t v) noexcept {
  for (int i = 0; i < 8; ++i) p[i] = static_cast<std::uint8_t>((v >> (8 * i)) & 0xFFu);
}
inline std::uint16_t get_u16(const std::uint8_t* p) noexcept {
  return static_cast<std::uint16_t>(p[0] | (p[1] << 8));
}
inline std::uint32_t get_u32(const std::uint8_t* p) noexcept {
  std::uint32_t v = 0;
  for (int i = 0; i < 4; ++i) v |= static_cast<std::uint32_t>(p[i]) << (8 * i);
  return v;
}
inline std::uint64_t get_u64(const std::uint8_t* p) noexcept {
  std::uint64_t v = 0;
  for (int i = 0; i < 8; ++i) v |= static_cast<std::uint64_t>(p[i]) << (8 * i);
  return v;
}
// Bit casts through a union-free byte copy (no aliasing, constexpr-free): one
// template for every width, and the four casts the reader and writer use.
template <class To, class From>
inline To bit_copy(const From& from) noexcept {
  static_assert(sizeof(To) == sizeof(From), "a bit cast keeps the width");
  To to;
  __builtin_memcpy(&to, &from, sizeof to);
  return to;
}
inline std::uint64_t f64_bits(double d) noexcept { return bit_copy<std::uint64_t>(d); }
inline double bits_f64(std::uint64_t u) noexcept { return bit_copy<double>(u); }
inline std::uint32_t f32_bits(float f) noexcept { return bit_copy<std::uint32_t>(f); }
inline float bits_f32(std::uint32_t u) noexcept { return bit_copy<float>(u); }
inline void put_f64(std::uint8_t* p, double v) noexcept { put_u64(p, f64_bits(v)); }
inline double get_f64(const std::uint8_t* p) noexcept { return bits_f64(get_u64(p)); }

// Finite test on the bits of an IEEE binary64 (no double arithmetic).
inline bool f64_bits_finite(std::uint64_t u) noexcept { return ((u >> 52) & 0x7FFu) != 0x7FFu; }
inline bool f32_bits_finite(std::uint32_t u) noexcept { return ((u >> 23) & 0xFFu) != 0xFFu; }

// IEEE binary64 bits -> nearest binary32 (round to nearest, ties to even), by
// integer arithmetic only, so the float reader needs no double soft-float on a
// single-precision FPU (Cortex-M4F). Double subnormals flush to signed zero.
inline float f64_bits_to_f32(std::uint64_t u) noexcept {
  const std::uint32_t sign = static_cast<std::uint32_t>(u >> 63) << 31;
  const int exp = static_cast<int>((u >> 52) & 0x7FFu);
  const std::uint64_t man = u & ((std::uint64_t(1) << 52) - 1u);
  if (exp == 0x7FF) return bits_f32(sign | 0x7F800000u | (man != 0 ? 0x400000u : 0u));
  if (exp == 0) return bits_f32(sign);
  const std::uint64_t m = man | (std::uint64_t(1) << 52);
  const int e = exp - 1023 + 127;
  if (e >= 0xFF) return bits_f32(sign | 0x7F800000u);
  int shift = 29;
  std::uint32_t base = 0;
  if (e > 0) {
    base = static_cast<std::uint32_t>(e) << 23;
  } else {
    shift = 29 + 1 - e;
    if (shift > 53) return bits_f32(sign);
  }
  std::uint32_t bits = base + static_cast<std::uint32_t>((m >> shift) & (e > 0 ? 0x7FFFFFu : 0xFFFFFFu));
  const std::uint64_t rem = m & ((std::uint64_t(1) << shift) - 1u);
  const std::uint64_t half = std::uint64_t(1) << (shift - 1);
  if (rem > half || (rem == half && (bits & 1u) != 0)) ++bits;  // carries into the exponent correctly
  return bits_f32(sign | bits);
}

/// Decodes stored binary64 bits as V (double: exact; float: rounded by bits).
template <class V>
inline V decode_f64(std::uint64_t u) noexcept;
template <>
inline double decode_f64<double>(std::uint64_t u) noexcept {
  return bits_f64(u);
}
template <>
inline float decode_f64<float>(std::uint64_t u) noexcept {
  return f64_bits_to_f32(u);
}

inline std::size_t scalar_size(PayloadScalar s) noexcept { return s == PayloadScalar::f32 ? 4u : 8u; }

inline std::size_t payload_scalars(const ModelInfo& m) noexcept {
  const std::size_t D = m.D, K = m.K, P = m.P;
  return K + P * K * D + P * K * D * D;
}

}  // namespace detail

/// Payload byte length implied by the dimensions.
inline std::size_t model_payload_size(const ModelInfo& m) noexcept {
  return std::size_t(m.D) * kVarNameLen + detail::payload_scalars(m) * detail::scalar_size(m.scalar);
}

/// Total file size implied by the dimensions.
inline std::size_t model_file_size(const ModelInfo& m) noexcept {
  return model_header_size(m.version) + model_payload_size(m) + 4u;
}

/// An attractor bound the file may hold: a number in [0, kMaxInputMagnitude]
/// (0: no guard). NaN fails both comparisons.
constexpr bool attractor_bound_ok(double v) noexcept { return v >= 0.0 && v <= kMaxInputMagnitude; }

/// Public CRC-32 (IEEE) of a byte range.
inline std::uint32_t crc32(const std::uint8_t* p, std::size_t n) noexcept { return detail::crc32_update(0u, p, n); }

/// Writes a model: names[D] (may be null: "v0", "v1", ...; a name that breaks
/// the rule above is refused with bad_var_name, uniqueness is the reader's), priors[K],
/// mu[(p*K + k)*D + d], sigma[((p*K + k)*D + r)*D + c]. `info.payload_len` is
/// ignored (computed), and so is `info.version`: the file is version
/// kModelFormatVersion. Returns buffer_too_small if cap < model_file_size(info)
/// (of the current version).
inline Status write_model(const ModelInfo& in, const char* const* names, const double* priors, const double* mu,
                          const double* sigma, std::uint8_t* out, std::size_t cap,
                          std::size_t* written) noexcept {
  using namespace detail;
  ModelInfo info = in;
  info.version = kModelFormatVersion;
  if (info.D == 0 || info.K == 0 || info.P == 0 || info.P > kMaxFramesInFile || info.Q > kMaxQuatBlocks ||
      info.iterations > kEmIterationsMask)
    return Status::bad_header_field;
  for (int a = 0; a < 2; ++a)
    if (!attractor_bound_ok(info.max_attractor_speed[a]) || !attractor_bound_ok(info.max_attractor_rate[a]))
      return Status::bad_header_field;
  const std::size_t total = model_file_size(info);
  if (cap < total) return Status::buffer_too_small;
  for (std::size_t i = 0; i < total; ++i) out[i] = 0;
  const char magic[8] = {'B', 'I', 'P', 'O', 'S', 'E', 'M', 'F'};
  for (int i = 0; i < 8; ++i) out[i] = static_cast<std::uint8_t>(magic[i]);
  put_u16(out + 8, kModelFormatVersion);
  put_u8(out + 10, static_cast<std::uint8_t>(info.schema));
  put_u8(out + 11, static_cast<std::uint8_t>(info.scalar));
  put_u16(out + 12, info.D);
  put_u16(out + 14, info.K);
  put_u16(out + 16, info.P);
  put_u16(out + 18, info.Q);
  for (int j = 0; j < kMaxFramesInFile; ++j) put_u8(out + 20 + j, static_cast<std::uint8_t>(info.frame_kind[j]));
  for (int q = 0; q < kMaxQuatBlocks; ++q) {
    put_u16(out + 28 + 2 * q, info.quat_start[q]);
    for (int c = 0; c < 4; ++c) put_f64(out + 44 + 32 * q + 8 * c, info.quat_ref[q][c]);
  }
  for (int a = 0; a < 2; ++a)
    for (int g = 0; g < 4; ++g)
      for (int i = 0; i < 3; ++i) put_f64(out + 300 + 96 * a + 24 * g + 8 * i, info.gains[a][g][i]);
  put_u32(out + 492, info.iterations | (info.em_capped ? kEmCappedBit : 0u));
  put_f64(out + 496, info.loglik);
  put_f64(out + 504, info.bic);
  put_f64(out + 512, info.reg);
  put_u32(out + 520, static_cast<std::uint32_t>(model_payload_size(info)));
  for (int a = 0; a < 2; ++a) {
    put_f64(out + 524 + 8 * a, info.max_attractor_speed[a]);
    put_f64(out + 540 + 8 * a, info.max_attractor_rate[a]);
  }
  std::uint8_t* p = out + kModelHeaderSize;
  for (int d = 0; d < info.D; ++d, p += kVarNameLen) {
    if (names && names[d]) {
      int c = 0;
      for (; c < kVarNameLen && names[d][c] != '\0'; ++c) {
        if (c == kVarNameMax || !var_name_char(names[d][c])) return Status::bad_var_name;
        p[c] = static_cast<std::uint8_t>(names[d][c]);
      }
      if (c == 0) return Status::bad_var_name;
    } else {
      p[0] = 'v';
      int v = d, n = 1;
      char digits[6];
      int nd = 0;
      do {
        digits[nd++] = static_cast<char>('0' + v % 10);
        v /= 10;
      } while (v > 0 && nd < 5);
      while (nd > 0) p[n++] = static_cast<std::uint8_t>(digits[--nd]);
    }
  }
  const std::size_t ss = scalar_size(info.scalar);
  auto put_scalar = [&](double v) {
    if (info.scalar == PayloadScalar::f32)
      put_u32(p, f32_bits(static_cast<float>(v)));
    else
      put_f64(p, v);
    p += ss;
  };
  const std::size_t D = info.D, K = info.K, P = info.P;
  for (std::size_t k = 0; k < K; ++k) put_scalar(priors[k]);
  for (std::size_t i = 0; i < P * K * D; ++i) put_scalar(mu[i]);
  for (std::size_t i = 0; i < P * K * D * D; ++i) put_scalar(sigma[i]);
  const std::size_t body = total - 4u;
  put_u32(out + body, crc32(out, body));
  if (written) *written = total;
  return Status::ok;
}

/// A validated, read-only view of a model file's bytes. Values are decoded on
/// access (byte assembly, no aliasing); the bytes must outlive the view.
/// `*_as<V>` decode straight into V (float decoding uses integer rounding only).
struct ModelView {
  const std::uint8_t* data = nullptr;
  std::size_t size = 0;
  ModelInfo info;

  double prior(int k) const noexcept { return prior_as<double>(k); }
  double mu(int p, int k, int d) const noexcept { return mu_as<double>(p, k, d); }
  double sigma(int p, int k, int r, int c) const noexcept { return sigma_as<double>(p, k, r, c); }

  template <class V>
  V prior_as(int k) const noexcept {
    return scalar_at<V>(std::size_t(k));
  }
  template <class V>
  V mu_as(int p, int k, int d) const noexcept {
    const std::size_t D = info.D, K = info.K;
    return scalar_at<V>(K + (std::size_t(p) * K + std::size_t(k)) * D + std::size_t(d));
  }
  template <class V>
  V sigma_as(int p, int k, int r, int c) const noexcept {
    const std::size_t D = info.D, K = info.K, P = info.P;
    return scalar_at<V>(K + P * K * D + ((std::size_t(p) * K + std::size_t(k)) * D + std::size_t(r)) * D +
                        std::size_t(c));
  }
  /// Header binary64 fields decoded as V (gains[arm][g][axis], quat_ref[q][c], reg).
  template <class V>
  V gain_as(int arm, int g, int axis) const noexcept {
    return detail::decode_f64<V>(detail::get_u64(data + 300 + 96 * arm + 24 * g + 8 * axis));
  }
  template <class V>
  V quat_ref_as(int q, int c) const noexcept {
    return detail::decode_f64<V>(detail::get_u64(data + 44 + 32 * q + 8 * c));
  }
  template <class V>
  V reg_as() const noexcept {
    return detail::decode_f64<V>(detail::get_u64(data + 512));
  }
  /// The attractor bounds decoded as V: speed [m/s] (rate false) or angular
  /// rate [rad/s] (rate true) of arm 0 (left) or 1; 0 (no guard) in version 1.
  template <class V>
  V attractor_bound_as(int arm, bool rate) const noexcept {
    if (info.version < 2) return V(0);
    return detail::decode_f64<V>(detail::get_u64(data + 524 + (rate ? 16 : 0) + 8 * arm));
  }
  /// Variable name d (NUL-terminated copy into out[kVarNameLen]).
  void name(int d, char* out) const noexcept {
    const std::uint8_t* p = data + model_header_size(info.version) + std::size_t(d) * kVarNameLen;
    for (int c = 0; c < kVarNameLen - 1; ++c) out[c] = static_cast<char>(p[c]);
    out[kVarNameLen - 1] = '\0';
  }
  /// True when payload scalar i is finite (bit test, no arithmetic).
  bool scalar_finite(std::size_t i) const noexcept {
    const std::size_t off = scalar_offset(i);
    if (info.scalar == PayloadScalar::f32) return detail::f32_bits_finite(detail::get_u32(data + off));
    return detail::f64_bits_finite(detail::get_u64(data + off));
  }
  /// True when payload scalar i is within +-kMaxInputMagnitude, bit test: IEEE
  /// magnitudes order as their bits (NaN above infinity), so no arithmetic.
  /// float(1e12) rounds down, so both payloads test |x| <= 1e12 exactly.
  bool scalar_within_input_range(std::size_t i) const noexcept {
    const std::size_t off = scalar_offset(i);
    if (info.scalar == PayloadScalar::f32)
      return (detail::get_u32(data + off) & 0x7FFFFFFFu) <= detail::f32_bits(static_cast<float>(kMaxInputMagnitude));
    return (detail::get_u64(data + off) & 0x7FFFFFFFFFFFFFFFu) <= detail::f64_bits(kMaxInputMagnitude);
  }

 private:
  std::size_t scalar_offset(std::size_t i) const noexcept {
    return model_header_size(info.version) + std::size_t(info.D) * kVarNameLen + i * detail::scalar_size(info.scalar);
  }
  template <class V>
  V scalar_at(std::size_t i) const noexcept {
    const std::size_t off = scalar_offset(i);
    if (info.scalar == PayloadScalar::f32) return static_cast<V>(detail::bits_f32(detail::get_u32(data + off)));
    return detail::decode_f64<V>(detail::get_u64(data + off));
  }
};

namespace detail {
template <class V>
struct ReadTolerances;
template <>
struct ReadTolerances<double> {
  static constexpr double unit = 1e-6, sym = 1e-9, tiny = 1e-300;
};
template <>
struct ReadTolerances<float> {
  static constexpr float unit = 1e-5f, sym = 1e-6f, tiny = 1e-37f;
};
}  // namespace detail

/// Parses and validates a model file against compile-time capacities. Every
/// check named in docs/model-format.md has its own status. On failure `view`
/// is left with data == nullptr.
///
/// V is the arithmetic of the value checks (SPD, prior sum, unit references):
/// double by default; float for a float runtime, which then links no double
/// arithmetic at all (finiteness is tested on the bits, binary64 values are
/// rounded to binary32 by integer code). A covariance that is SPD in double but
/// not in float is refused by the float reader (covariance_not_spd): the float
/// runtime could not use it.
template <int DMAX, int KMAX, int PMAX, class V = double>
inline Status read_model(const std::uint8_t* data, std::size_t size, ModelView& view) noexcept {
  using namespace detail;
  using Tol = ReadTolerances<V>;
  view = ModelView{};
  if (data == nullptr) return Status::bad_argument;
  if (size < 8) return Status::size_mismatch;
  const char magic[8] = {'B', 'I', 'P', 'O', 'S', 'E', 'M', 'F'};
  for (int i = 0; i < 8; ++i)
    if (data[i] != static_cast<std::uint8_t>(magic[i])) return Status::bad_magic;
  if (size < kModelHeaderSizeV1 + 4u) return Status::size_mismatch;
  const std::uint16_t version = get_u16(data + 8);
  if (version < kModelFormatVersionMin || version > kModelFormatVersion) return Status::unknown_version;
  ModelInfo m;
  m.version = version;
  const std::size_t header = model_header_size(version);
  if (size < header + 4u) return Status::size_mismatch;
  const std::uint8_t schema = data[10], scalar = data[11];
  if (schema != 1 && schema != 2) return Status::bad_schema;
  if (scalar != 1 && scalar != 2) return Status::bad_header_field;
  m.schema = static_cast<Schema>(schema);
  m.scalar = static_cast<PayloadScalar>(scalar);
  m.D = get_u16(data + 12);
  m.K = get_u16(data + 14);
  m.P = get_u16(data + 16);
  m.Q = get_u16(data + 18);
  if (m.D < 2 || m.K < 1 || m.P < 1 || m.P > kMaxFramesInFile || m.Q > kMaxQuatBlocks) return Status::bad_header_field;
  if (m.D > DMAX || m.K > KMAX || m.P > PMAX) return Status::dims_exceed_capacity;
  m.payload_len = get_u32(data + 520);
  if (m.payload_len != model_payload_size(m)) return Status::size_mismatch;
  if (size != model_file_size(m)) return Status::size_mismatch;
  if (get_u32(data + size - 4u) != crc32(data, size - 4u)) return Status::crc_mismatch;
  ModelView v;
  v.data = data;
  v.size = size;
  // Header semantics (only reached when the CRC holds, i.e. a writer bug or a crafted file).
  for (int j = 0; j < kMaxFramesInFile; ++j) {
    const std::uint8_t fk = data[20 + j];
    if (fk > 2 || (j >= m.P && fk != 0)) return Status::bad_header_field;
    m.frame_kind[j] = static_cast<FrameKind>(fk);
  }
  for (int q = 0; q < kMaxQuatBlocks; ++q) {
    m.quat_start[q] = get_u16(data + 28 + 2 * q);
    V n2 = V(0);
    int lead_sign = 0;  // sign bit of the first component that is not +-0
    for (int c = 0; c < 4; ++c) {
      const std::uint64_t bits = get_u64(data + 44 + 32 * q + 8 * c);
      if (!f64_bits_finite(bits)) return Status::non_finite_value;
      m.quat_ref[q][c] = bits_f64(bits);
      const V x = decode_f64<V>(bits);
      n2 += x * x;
      if (lead_sign == 0 && (bits << 1) != 0) lead_sign = (bits >> 63) != 0 ? -1 : 1;
    }
    if (q >= m.Q) continue;  // unused (finite, like every binary64 field)
    // quat_start 0 marks a reference that is not a block of xi (the bimanual
    // object frame's); any other start is past the input (index 0) and leaves
    // room for 4 entries.
    const V dev = n2 - V(1);
    if (m.quat_start[q] + 4 > m.D || dev > Tol::unit || dev < -Tol::unit) return Status::bad_header_field;
    // Blocks of xi do not overlap.
    for (int e = 0; e < q; ++e)
      if (m.quat_start[q] != 0 && m.quat_start[e] != 0 && m.quat_start[q] < m.quat_start[e] + 4 &&
          m.quat_start[e] < m.quat_start[q] + 4)
        return Status::bad_header_field;
    // The sign the trainer writes (the first non-zero component positive):
    // q and -q are one rotation but opposite hemispheres, and the runtime
    // aligns every measured quaternion to this one; a negated reference puts
    // the measurements in the hemisphere the model was not trained in.
    if (lead_sign < 0) return Status::bad_quat_ref;
  }
  // The frames the schema defines, in its order: bimanual {partner, object}
  // (P = 2) or {object} (P = 1); generic frames are the caller's.
  if (m.schema == Schema::bimanual) {
    if (m.D != bimanual::D || m.Q != 3 || m.quat_start[0] != bimanual::kLeftQuat ||
        m.quat_start[1] != bimanual::kRightQuat || m.quat_start[2] != 0)
      return Status::bad_header_field;
    if (m.P > 2) return Status::bad_header_field;
    const bool kinds_ok = m.P == 2 ? m.frame_kind[0] == FrameKind::partner && m.frame_kind[1] == FrameKind::object
                                   : m.frame_kind[0] == FrameKind::object;
    if (!kinds_ok) return Status::bad_frame_kinds;
  } else {
    for (int j = 0; j < m.P; ++j)
      if (m.frame_kind[j] != FrameKind::generic) return Status::bad_frame_kinds;
  }
  for (int a = 0; a < 2; ++a)
    for (int g = 0; g < 4; ++g)
      for (int i = 0; i < 3; ++i) {
        const std::uint64_t bits = get_u64(data + 300 + 96 * a + 24 * g + 8 * i);
        if (!f64_bits_finite(bits)) return Status::non_finite_value;
        m.gains[a][g][i] = bits_f64(bits);
        if (m.schema == Schema::bimanual && !GainRange<V>::contains(g, decode_f64<V>(bits)))
          return Status::gain_out_of_range;
      }
  // Training summary: informational, but a number (finite) like every other.
  m.iterations = get_u32(data + 492) & kEmIterationsMask;
  m.em_capped = (get_u32(data + 492) & kEmCappedBit) != 0;
  for (int f = 0; f < 2; ++f)
    if (!f64_bits_finite(get_u64(data + 496 + 8 * f))) return Status::non_finite_value;
  m.loglik = bits_f64(get_u64(data + 496));
  m.bic = bits_f64(get_u64(data + 504));
  {
    const std::uint64_t bits = get_u64(data + 512);
    m.reg = bits_f64(bits);
    if (!f64_bits_finite(bits)) return Status::non_finite_value;
    const V r = decode_f64<V>(bits);
    if (!(r >= V(0) && r <= V(kMaxReg))) return Status::reg_out_of_range;
  }
  // Attractor bounds (version 2 on; version 1: 0, no guard). Compared on the
  // bits, as the input range: no arithmetic in V.
  if (version >= 2)
    for (int a = 0; a < 2; ++a)
      for (int f = 0; f < 2; ++f) {
        const std::uint64_t bits = get_u64(data + 524 + 16 * f + 8 * a);
        if (!f64_bits_finite(bits)) return Status::non_finite_value;
        if ((bits >> 63) != 0 && (bits << 1) != 0) return Status::bad_header_field;  // negative (-0 is 0)
        if ((bits & 0x7FFFFFFFFFFFFFFFu) > f64_bits(kMaxInputMagnitude)) return Status::bad_header_field;
        (f == 0 ? m.max_attractor_speed : m.max_attractor_rate)[a] = (bits << 1) == 0 ? 0.0 : bits_f64(bits);
      }
  v.info = m;
  // Names: the rule of kVarNameMax, NUL padding, distinct.
  for (int d = 0; d < m.D; ++d) {
    const std::uint8_t* nd = data + header + std::size_t(d) * kVarNameLen;
    if (nd[0] == 0) return Status::bad_var_name;
    bool ended = false;
    for (int c = 0; c < kVarNameLen; ++c) {
      if (nd[c] == 0) ended = true;
      else if (ended || c == kVarNameMax || !var_name_char(static_cast<char>(nd[c]))) return Status::bad_var_name;
    }
    for (int e = 0; e < d; ++e) {
      const std::uint8_t* ne = data + header + std::size_t(e) * kVarNameLen;
      bool same = true;
      for (int c = 0; c < kVarNameLen && same; ++c) same = nd[c] == ne[c];
      if (same) return Status::bad_var_name;
    }
  }
  // Values: finite, priors positive and summing to 1, covariances symmetric SPD.
  const std::size_t nscal = payload_scalars(m);
  for (std::size_t i = 0; i < nscal; ++i)
    if (!v.scalar_finite(i)) return Status::non_finite_value;
  // Means (time and outputs, every frame) in the range of the inputs: a
  // mean of 7e38 passed as a number and put attractors at -2.5e36 m.
  // Covariances are bounded by the pivot bound below, priors by their sum.
  {
    const std::size_t K = m.K, first = K, end = K + std::size_t(m.P) * K * std::size_t(m.D);
    for (std::size_t i = first; i < end; ++i)
      if (!v.scalar_within_input_range(i)) return Status::mean_out_of_range;
  }
  V psum = V(0);
  for (int k = 0; k < m.K; ++k) {
    const V pk = v.template prior_as<V>(k);
    if (!(pk > V(0))) return Status::priors_not_normalised;
    psum += pk;
  }
  const V ptol = m.scalar == PayloadScalar::f32 ? V(1e-5) : V(kPriorSumTolerance);
  if (!(psum - V(1) <= ptol && V(1) - psum <= ptol)) return Status::priors_not_normalised;
  // Each covariance must be symmetric and factor (la::cholesky, in V).
  V fac[std::size_t(la::packed_size(DMAX))], inv_diag[std::size_t(DMAX)];
  for (int p = 0; p < m.P; ++p)
    for (int k = 0; k < m.K; ++k) {
      for (int r = 0; r < m.D; ++r)
        for (int c = 0; c <= r; ++c) {
          const V a = v.template sigma_as<V>(p, k, r, c), b = v.template sigma_as<V>(p, k, c, r);
          const V diff = a > b ? a - b : b - a;
          const V mag = (a < V(0) ? -a : a) + (b < V(0) ? -b : b);
          if (diff > Tol::sym * mag + Tol::tiny) return Status::covariance_not_spd;
          fac[la::pidx(r, c)] = a;
        }
      if (!la::cholesky<0>(fac, m.D, inv_diag)) return Status::covariance_not_spd;
    }
  view = v;
  return Status::ok;
}

}  // namespace bipose
