// Model-file reader: float decoding by bits, the float-validating reader, and
// the corpus (every truncation, every single-bit flip, trailing bytes, each
// header field out of range) -> the right status, no crash (run under ASan/UBSan
// with the debug-asan preset). Every mutated copy lives in its own exactly-sized
// heap block, so a read past the end is caught by ASan.
#include <catch2/catch.hpp>
#include <cstring>
#include <functional>
#include <memory>

#include "bipose/core/model_file.hpp"
#include "bipose/runtime/reproducer.hpp"
#include "bipose/testkit/model_factory.hpp"
#include "property.hpp"

using namespace bipose;

namespace {
constexpr int DM = 15, KM = 4, PM = 2;

Status read_copy(const std::vector<std::uint8_t>& b, std::size_t n) {
  std::unique_ptr<std::uint8_t[]> copy(new std::uint8_t[n == 0 ? 1 : n]);
  if (n) std::memcpy(copy.get(), b.data(), std::min(n, b.size()));
  for (std::size_t i = b.size(); i < n; ++i) copy[i] = 0;
  ModelView v;
  const Status sd = read_model<DM, KM, PM>(copy.get(), n, v);
  const Status sf = read_model<DM, KM, PM, float>(copy.get(), n, v);
  // The runtime's load goes through the same reader.
  auto rep = std::make_unique<Reproducer<double, KM, PM>>();
  const Status sr = rep->load(copy.get(), n);
  CHECK(sd == sf);
  if (sd == Status::ok) CHECK(sr == Status::ok);
  else CHECK(sr == sd);
  return sd;
}

void recrc(std::vector<std::uint8_t>& b) { detail::put_u32(b.data() + b.size() - 4, crc32(b.data(), b.size() - 4)); }

Status expected_after_flip(const std::vector<std::uint8_t>& good, std::size_t off, int bit) {
  std::vector<std::uint8_t> b = good;
  b[off] = static_cast<std::uint8_t>(b[off] ^ (1u << bit));
  if (off < 8) return Status::bad_magic;
  if (off < 10) return Status::unknown_version;
  if (off == 10) return Status::bad_schema;
  if (off == 11) return Status::bad_header_field;
  if (off < 20) {
    const int D = detail::get_u16(b.data() + 12), K = detail::get_u16(b.data() + 14), P = detail::get_u16(b.data() + 16),
              Q = detail::get_u16(b.data() + 18);
    if (D < 2 || K < 1 || P < 1 || P > kMaxFramesInFile || Q > kMaxQuatBlocks) return Status::bad_header_field;
    if (D > DM || K > KM || P > PM) return Status::dims_exceed_capacity;
    if (off >= 18) return Status::crc_mismatch;  // Q does not change the size
    return Status::size_mismatch;
  }
  if (off >= 520 && off < 524) return Status::size_mismatch;
  return Status::crc_mismatch;
}
}  // namespace

TEST_CASE("binary64 bits -> binary32 by integer rounding equals the FPU's conversion", "[model_file][float]") {
  auto g = bipose_test::rng(701);
  std::uniform_int_distribution<std::uint64_t> u;
  std::uniform_int_distribution<int> e(1023 - 160, 1023 + 140);
  auto check = [](double d) {
    const float a = detail::f64_bits_to_f32(detail::f64_bits(d));
    const float b = static_cast<float>(d);
    if (std::isnan(b)) {
      CHECK(std::isnan(a));
    } else {
      INFO(d);
      CHECK(detail::f32_bits(a) == detail::f32_bits(b));
    }
  };
  for (std::uint64_t c = 0; c < 200 * bipose_test::prop_count(); ++c) {
    std::uint64_t bits = u(g);
    if (c % 2) bits = (bits & ~(std::uint64_t(0x7FF) << 52)) | (std::uint64_t(e(g)) << 52);  // near float range
    check(detail::bits_f64(bits));
  }
  const double specials[] = {0.0, -0.0, 1.0, -1.0, 1e-300, 1e300, 3.4028235e38, 3.4028236e38, 1.17549435e-38,
                             1.4e-45, 7e-46, 2.1e-45, std::numeric_limits<double>::infinity(),
                             -std::numeric_limits<double>::infinity(), std::numeric_limits<double>::quiet_NaN(),
                             std::numeric_limits<double>::denorm_min(), 1.0 + 0x1p-24, 1.0 + 0x1p-23 + 0x1p-24,
                             0.1, 1.0 / 3.0};
  for (double d : specials) check(d);
}

TEST_CASE("training summary: the EM cap flag shares the iterations field", "[model_file]") {
  auto g = bipose_test::rng(703);
  bipose_test::FactoryOptions o;
  o.K = 4;
  std::vector<std::uint8_t> b = bipose_test::make_model_file(g, o);
  REQUIRE(!b.empty());
  b[495] = static_cast<std::uint8_t>(b[495] | 0x80u);  // bit 31 of the u32 at 492
  recrc(b);
  ModelView v;
  REQUIRE(read_model<DM, KM, PM>(b.data(), b.size(), v) == Status::ok);
  CHECK(v.info.iterations == 42);
  CHECK(v.info.em_capped);
  // The writer sets the same bit, and refuses a count that would reach it.
  std::vector<std::uint8_t> out(b.size());
  std::size_t n = 0;
  ModelInfo info = v.info;
  std::vector<double> mu(std::size_t(info.P * info.K * info.D)), sigma(std::size_t(info.P * info.K * info.D * info.D));
  std::vector<double> priors(std::size_t(info.K), 1.0 / double(info.K));
  info.iterations = kEmIterationsMask + 1u;
  CHECK(write_model(info, nullptr, priors.data(), mu.data(), sigma.data(), out.data(), out.size(), &n) ==
        Status::bad_header_field);
  info.iterations = 42;
  REQUIRE(write_model(info, nullptr, priors.data(), mu.data(), sigma.data(), out.data(), out.size(), &n) == Status::ok);
  CHECK(detail::get_u32(out.data() + 492) == (42u | kEmCappedBit));
}

TEST_CASE("writer/reader round trip, float reader, training summary", "[model_file]") {
  auto g = bipose_test::rng(702);
  for (auto sc : {PayloadScalar::f64, PayloadScalar::f32}) {
    bipose_test::FactoryOptions o;
    o.K = 4;
    o.scalar = sc;
    const auto b = bipose_test::make_model_file(g, o);
    ModelView vd, vf;
    REQUIRE(read_model<DM, KM, PM>(b.data(), b.size(), vd) == Status::ok);
    REQUIRE(read_model<DM, KM, PM, float>(b.data(), b.size(), vf) == Status::ok);
    CHECK(vd.info.iterations == 42);
    CHECK_FALSE(vd.info.em_capped);
    CHECK(vd.info.loglik == 12.5);
    CHECK(vd.info.bic == -300.0);
    CHECK(vd.info.reg == 1e-4);
    for (int k = 0; k < 4; ++k) {
      CHECK(vf.prior_as<float>(k) == static_cast<float>(vd.prior(k)));
      CHECK(vf.sigma_as<float>(1, k, 3, 5) == static_cast<float>(vd.sigma(1, k, 3, 5)));
    }
    CHECK(vf.gain_as<float>(1, 0, 2) == 250.0f);
    char name[kVarNameLen];
    vd.name(12, name);
    CHECK(std::string(name) == "v12");
  }
}

TEST_CASE("corpus: every truncation and trailing bytes -> size_mismatch", "[model_file][corpus]") {
  auto g = bipose_test::rng(703);
  bipose_test::FactoryOptions o;
  o.K = 3;
  const auto good = bipose_test::make_model_file(g, o);
  REQUIRE(read_copy(good, good.size()) == Status::ok);
  int refused = 0;
  for (std::size_t n = 0; n < good.size(); ++n) {
    const Status s = read_copy(good, n);
    if (n >= 8 || n == 0) CHECK(s == Status::size_mismatch);
    else CHECK(s == Status::size_mismatch);
    refused += s != Status::ok;
  }
  CHECK(refused == int(good.size()));
  for (std::size_t extra = 1; extra <= 16; ++extra) CHECK(read_copy(good, good.size() + extra) == Status::size_mismatch);
  ModelView v;
  CHECK(read_model<DM, KM, PM>(nullptr, 100, v) == Status::bad_argument);
}

TEST_CASE("corpus: every single-bit flip -> the right status", "[model_file][corpus]") {
  auto g = bipose_test::rng(704);
  for (auto sc : {PayloadScalar::f64, PayloadScalar::f32}) {
    bipose_test::FactoryOptions o;
    o.K = 2;
    o.P = sc == PayloadScalar::f64 ? 2 : 1;
    o.scalar = sc;
    const auto good = bipose_test::make_model_file(g, o);
    std::size_t wrong = 0, total = 0;
    for (std::size_t off = 0; off < good.size(); ++off)
      for (int bit = 0; bit < 8; ++bit) {
        std::vector<std::uint8_t> b = good;
        b[off] = static_cast<std::uint8_t>(b[off] ^ (1u << bit));
        const Status s = read_copy(b, b.size());
        const Status e = expected_after_flip(good, off, bit);
        ++total;
        if (s != e) {
          ++wrong;
          if (wrong < 10) FAIL_CHECK("offset " << off << " bit " << bit << ": " << status_name(s) << " expected " << status_name(e));
        }
      }
    INFO(total << " flips");
    CHECK(wrong == 0);
  }
}

TEST_CASE("corpus: each header field out of range (valid CRC) -> the right status", "[model_file][corpus]") {
  auto g = bipose_test::rng(705);
  bipose_test::FactoryOptions o;
  o.K = 3;
  const auto good = bipose_test::make_model_file(g, o);
  const std::size_t pay = kModelHeaderSize + 15 * kVarNameLen;  // first payload scalar (prior 0)
  const std::size_t K = 3, P = 2, D = 15;
  const std::size_t sigma0 = pay + 8 * (K + P * K * D);  // sigma[0][0][0][0]
  struct Case {
    const char* what;
    std::function<void(std::vector<std::uint8_t>&)> mutate;
    Status expect;
    bool fix_crc;
  };
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const std::vector<Case> cases = {
      {"magic", [](auto& b) { b[3] = 'X'; }, Status::bad_magic, true},
      {"version 3", [](auto& b) { detail::put_u16(b.data() + 8, 3); }, Status::unknown_version, true},
      {"version 1 with a version-2 header (sizes disagree)", [](auto& b) { detail::put_u16(b.data() + 8, 1); },
       Status::size_mismatch, true},
      {"attractor speed NaN", [=](auto& b) { detail::put_f64(b.data() + 524, nan); }, Status::non_finite_value, true},
      {"attractor rate inf", [](auto& b) { detail::put_f64(b.data() + 548, std::numeric_limits<double>::infinity()); },
       Status::non_finite_value, true},
      {"attractor speed negative", [](auto& b) { detail::put_f64(b.data() + 532, -0.5); }, Status::bad_header_field, true},
      {"attractor rate 1.0000001e12", [](auto& b) { detail::put_f64(b.data() + 540, 1.0000001e12); },
       Status::bad_header_field, true},
      {"attractor speed -0 (no guard)", [](auto& b) { detail::put_f64(b.data() + 524, -0.0); }, Status::ok, true},
      {"attractor rate 1e12 (the bound)", [](auto& b) { detail::put_f64(b.data() + 540, 1e12); }, Status::ok, true},
      {"version 0", [](auto& b) { detail::put_u16(b.data() + 8, 0); }, Status::unknown_version, true},
      {"schema 3", [](auto& b) { b[10] = 3; }, Status::bad_schema, true},
      {"schema 0", [](auto& b) { b[10] = 0; }, Status::bad_schema, true},
      {"scalar 7", [](auto& b) { b[11] = 7; }, Status::bad_header_field, true},
      {"D 1", [](auto& b) { detail::put_u16(b.data() + 12, 1); }, Status::bad_header_field, true},
      {"D 16 > capacity", [](auto& b) { detail::put_u16(b.data() + 12, 16); }, Status::dims_exceed_capacity, true},
      {"K 0", [](auto& b) { detail::put_u16(b.data() + 14, 0); }, Status::bad_header_field, true},
      {"K 5 > capacity", [](auto& b) { detail::put_u16(b.data() + 14, 5); }, Status::dims_exceed_capacity, true},
      {"P 0", [](auto& b) { detail::put_u16(b.data() + 16, 0); }, Status::bad_header_field, true},
      {"P 9", [](auto& b) { detail::put_u16(b.data() + 16, 9); }, Status::bad_header_field, true},
      {"P 3 > capacity", [](auto& b) { detail::put_u16(b.data() + 16, 3); }, Status::dims_exceed_capacity, true},
      {"Q 9", [](auto& b) { detail::put_u16(b.data() + 18, 9); }, Status::bad_header_field, true},
      {"Q 2 (bimanual needs 3)", [](auto& b) { detail::put_u16(b.data() + 18, 2); }, Status::bad_header_field, true},
      {"frame kind 3", [](auto& b) { b[21] = 3; }, Status::bad_header_field, true},
      {"frame kind generic in bimanual", [](auto& b) { b[20] = 0; }, Status::bad_frame_kinds, true},
      {"frame kinds swapped (object, partner)", [](auto& b) { b[20] = 2; b[21] = 1; }, Status::bad_frame_kinds, true},
      {"frame kinds (partner, partner)", [](auto& b) { b[21] = 1; }, Status::bad_frame_kinds, true},
      {"frame kind beyond P", [](auto& b) { b[25] = 1; }, Status::bad_header_field, true},
      {"quat start beyond D", [](auto& b) { detail::put_u16(b.data() + 28, 12); }, Status::bad_header_field, true},
      {"quat start moved", [](auto& b) { detail::put_u16(b.data() + 30, 10); }, Status::bad_header_field, true},
      {"quat ref not unit", [](auto& b) { detail::put_f64(b.data() + 44, 3.0); }, Status::bad_header_field, true},
      {"quat ref NaN", [=](auto& b) { detail::put_f64(b.data() + 44 + 32 * 2 + 8, nan); }, Status::non_finite_value, true},
      {"gain NaN", [=](auto& b) { detail::put_f64(b.data() + 300 + 8, nan); }, Status::non_finite_value, true},
      {"gain negative", [](auto& b) { detail::put_f64(b.data() + 300 + 96 + 24, -1.0); }, Status::gain_out_of_range, true},
      {"gain zero", [](auto& b) { detail::put_f64(b.data() + 300 + 72, 0.0); }, Status::gain_out_of_range, true},
      {"kp 1e6 (above the physical range)", [](auto& b) { detail::put_f64(b.data() + 300, 1e6); },
       Status::gain_out_of_range, true},
      {"kv 0.05 (below the physical range)", [](auto& b) { detail::put_f64(b.data() + 300 + 96 + 24 + 16, 0.05); },
       Status::gain_out_of_range, true},
      {"name empty", [](auto& b) { b[kModelHeaderSize + 16 * 3] = 0; }, Status::bad_var_name, true},
      {"name with a control character", [](auto& b) { b[kModelHeaderSize + 16 * 2 + 1] = '\n'; }, Status::bad_var_name,
       true},
      {"name with a byte above ASCII", [](auto& b) { b[kModelHeaderSize + 1] = 0xC3; }, Status::bad_var_name, true},
      {"name of 16 bytes (no NUL)", [](auto& b) { for (int c = 0; c < 16; ++c) b[kModelHeaderSize + 16 * 5 + std::size_t(c)] = 'a'; },
       Status::bad_var_name, true},
      {"name with bytes after its NUL", [](auto& b) { b[kModelHeaderSize + 16 * 4 + 12] = 'x'; }, Status::bad_var_name, true},
      {"two names equal", [](auto& b) { for (int c = 0; c < 16; ++c) b[kModelHeaderSize + 16 + std::size_t(c)] = b[kModelHeaderSize + 32 + std::size_t(c)]; },
       Status::bad_var_name, true},
      // Names that would not read back from a CSV header, a JSON string or a C++ comment.
      {"name with a comma (a,b)", [](auto& b) { std::memcpy(&b[kModelHeaderSize + 16 * 6], "a,b", 3); },
       Status::bad_var_name, true},
      {"name with a space", [](auto& b) { std::memcpy(&b[kModelHeaderSize + 16 * 6], "a b", 3); },
       Status::bad_var_name, true},
      {"name with a double quote", [](auto& b) { std::memcpy(&b[kModelHeaderSize + 16 * 6], "a\"b", 3); },
       Status::bad_var_name, true},
      {"name with a backslash", [](auto& b) { std::memcpy(&b[kModelHeaderSize + 16 * 6], "a\\", 2); },
       Status::bad_var_name, true},
      {"name with a semicolon", [](auto& b) { std::memcpy(&b[kModelHeaderSize + 16 * 6], "a;b", 3); },
       Status::bad_var_name, true},
      {"name with a hash", [](auto& b) { std::memcpy(&b[kModelHeaderSize], "#t", 2); }, Status::bad_var_name, true},
      {"name with other punctuation (x[0].y-1)", [](auto& b) {
         for (int c = 0; c < 16; ++c) b[kModelHeaderSize + 16 * 6 + std::size_t(c)] = 0;
         std::memcpy(&b[kModelHeaderSize + 16 * 6], "x[0].y-1", 8);
       }, Status::ok, true},
      {"reg negative", [](auto& b) { detail::put_f64(b.data() + 512, -1e-6); }, Status::reg_out_of_range, true},
      {"reg 1e50", [](auto& b) { detail::put_f64(b.data() + 512, 1e50); }, Status::reg_out_of_range, true},
      {"reg -0 (zero)", [](auto& b) { detail::put_f64(b.data() + 512, -0.0); }, Status::ok, true},
      {"hemisphere reference negated", [](auto& b) {
         for (int c = 0; c < 4; ++c) detail::put_f64(b.data() + 44 + 32 + 8 * c, -detail::get_f64(b.data() + 44 + 32 + 8 * c));
       }, Status::bad_quat_ref, true},
      {"hemisphere reference (-0, 0, 0, -1)", [](auto& b) {
         const double q[4] = {-0.0, 0.0, 0.0, -1.0};
         for (int c = 0; c < 4; ++c) detail::put_f64(b.data() + 44 + 64 + 8 * c, q[c]);
       }, Status::bad_quat_ref, true},
      {"hemisphere reference (-0, 0, 0, 1) is the trainer's sign", [](auto& b) {
         const double q[4] = {-0.0, 0.0, 0.0, 1.0};
         for (int c = 0; c < 4; ++c) detail::put_f64(b.data() + 44 + 64 + 8 * c, q[c]);
       }, Status::ok, true},
      {"unused quaternion block (beyond Q) is not read", [](auto& b) { detail::put_f64(b.data() + 44 + 32 * 5, -1.0); },
       Status::ok, true},
      {"loglik NaN", [=](auto& b) { detail::put_f64(b.data() + 496, nan); }, Status::non_finite_value, true},
      {"BIC -inf", [](auto& b) { detail::put_f64(b.data() + 504, -std::numeric_limits<double>::infinity()); },
       Status::non_finite_value, true},
      {"reg inf", [](auto& b) { detail::put_f64(b.data() + 512, std::numeric_limits<double>::infinity()); },
       Status::non_finite_value, true},
      {"payload length", [](auto& b) { detail::put_u32(b.data() + 520, 1000); }, Status::size_mismatch, true},
      {"CRC", [](auto& b) { b[b.size() - 1] ^= 0x10; }, Status::crc_mismatch, false},
      {"prior NaN", [=](auto& b) { detail::put_f64(b.data() + pay, nan); }, Status::non_finite_value, true},
      {"prior negative", [=](auto& b) { detail::put_f64(b.data() + pay + 8, -0.2); }, Status::priors_not_normalised, true},
      {"priors sum 1.1", [=](auto& b) { detail::put_f64(b.data() + pay, detail::get_f64(b.data() + pay) + 0.1); },
       Status::priors_not_normalised, true},
      {"mu inf", [=](auto& b) { detail::put_f64(b.data() + pay + 8 * (K + 7), std::numeric_limits<double>::infinity()); },
       Status::non_finite_value, true},
      {"sigma NaN", [=](auto& b) { detail::put_f64(b.data() + sigma0 + 8 * 17, nan); }, Status::non_finite_value, true},
      // Means the runtime cannot use: +-kMaxInputMagnitude, the CSV readers' bound.
      {"time mean 7e38", [=](auto& b) { detail::put_f64(b.data() + pay + 8 * K, 7e38); }, Status::mean_out_of_range, true},
      {"output mean -1.0000001e12 (frame 1)", [=](auto& b) { detail::put_f64(b.data() + pay + 8 * (K + K * D + 5), -1.0000001e12); },
       Status::mean_out_of_range, true},
      {"output mean 1e12 (the bound)", [=](auto& b) { detail::put_f64(b.data() + pay + 8 * (K + 3), kMaxInputMagnitude); },
       Status::ok, true},
      {"output mean -1e12 (the bound)", [=](auto& b) { detail::put_f64(b.data() + pay + 8 * (K + 3), -kMaxInputMagnitude); },
       Status::ok, true},
      {"mean NaN is non-finite first", [=](auto& b) { detail::put_f64(b.data() + pay + 8 * (K + 3), nan); },
       Status::non_finite_value, true},
      {"sigma asymmetric", [=](auto& b) { detail::put_f64(b.data() + sigma0 + 8 * 1, 0.5); },
       Status::covariance_not_spd, true},
      {"sigma pivot 3e38 (the runtime's Cholesky refuses it)", [=](auto& b) { detail::put_f64(b.data() + sigma0, 3e38); },
       Status::covariance_not_spd, true},
      {"sigma negative diagonal", [=](auto& b) { detail::put_f64(b.data() + sigma0 + 8 * (16 * 3), -1.0); },
       Status::covariance_not_spd, true},
      {"sigma indefinite", [=](auto& b) {
         // sigma[0][0] = diag(...) with one off-diagonal pair larger than the diagonals.
         const double d = detail::get_f64(b.data() + sigma0 + 8 * 16);
         detail::put_f64(b.data() + sigma0 + 8 * 2, 10 * d + 10);
         detail::put_f64(b.data() + sigma0 + 8 * 30, 10 * d + 10);
       }, Status::covariance_not_spd, true},
  };
  for (const Case& c : cases) {
    std::vector<std::uint8_t> b = good;
    c.mutate(b);
    if (c.fix_crc) recrc(b);
    INFO(c.what);
    CHECK(status_name(read_copy(b, b.size())) == std::string(status_name(c.expect)));
  }
}

TEST_CASE("corpus: means outside +-1e12 in a float32 payload -> mean_out_of_range", "[model_file][corpus]") {
  auto g = bipose_test::rng(706);
  bipose_test::FactoryOptions o;
  o.K = 2;
  o.P = 1;
  o.scalar = PayloadScalar::f32;
  const auto good = bipose_test::make_model_file(g, o);
  REQUIRE(read_copy(good, good.size()) == Status::ok);
  const std::size_t mean0 = kModelHeaderSize + 15 * kVarNameLen + 4 * 2;  // mu[0][0][0], after K = 2 priors
  const float big = 1e12f;  // 999999995904, the largest float32 <= 1e12
  REQUIRE(double(big) <= kMaxInputMagnitude);
  const float above = std::nextafter(big, 2e12f);
  struct Case {
    const char* what;
    std::size_t index;
    float value;
    Status expect;
  };
  const Case cases[] = {
      {"time mean 3e38", 0, 3e38f, Status::mean_out_of_range},
      {"time mean at the bound", 0, big, Status::ok},
      {"output mean just above", 7, above, Status::mean_out_of_range},
      {"output mean just below minus the bound", 16, -above, Status::mean_out_of_range},
      {"output mean minus the bound", 16, -big, Status::ok},
  };
  for (const Case& c : cases) {
    std::vector<std::uint8_t> b = good;
    detail::put_u32(b.data() + mean0 + 4 * c.index, detail::f32_bits(c.value));
    recrc(b);
    INFO(c.what);
    CHECK(status_name(read_copy(b, b.size())) == std::string(status_name(c.expect)));
  }
}
