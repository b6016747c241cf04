// libFuzzer harness: the never-trusting model-file reader (core read_model)
// and the runtime's load + a few ticks (docs/reliability.md).
//
// Each input is tried three ways, so the fuzzer gets past the CRC and the
// size gate instead of spending its budget on them:
//   1. as given;
//   2. with the CRC-32 recomputed (crafted-file semantics: header fields, dims,
//      finite values, SPD, priors);
//   3. resized to the size its header's D, K, P imply, payload_len and CRC fixed.
// For each: read_model at the runtime's capacities (double and float
// arithmetic) and at the host's (64, 64, 8); Reproducer<double/float, 10, 2>
// and the fixed-point fx::ReproducerQ<10, 2> load in both orders (the
// fixed-point one refuses product_then_gmr); a generic Model load + evaluate. Invariants (abort on
// violation, besides ASan/UBSan): a refused file leaves an empty view, an
// accepted one has the size its dims imply and only finite values; every tick
// status is a documented tick status and every output is finite.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <vector>

#include "bipose/core/model_file.hpp"
#include "bipose/runtime/evaluate.hpp"
#include "bipose/runtime/fixed/reproducer_q.hpp"
#include "bipose/runtime/reproducer.hpp"
#include "bipose/testkit/output_checks.hpp"

namespace {

using namespace bipose;

[[noreturn]] void fail(const char* what) {
  std::fprintf(stderr, "fuzz_model_file: invariant violated: %s\n", what);
  std::fflush(stderr);
  std::abort();
}

template <int DMAX, int KMAX, int PMAX, class V>
bool check_reader(const std::uint8_t* data, std::size_t size) {
  ModelView v;
  const Status st = read_model<DMAX, KMAX, PMAX, V>(data, size, v);
  if (!is_reader_status(st)) fail("reader status");
  if (st != Status::ok) {
    if (v.data != nullptr) fail("refused file left a non-empty view");
    return false;
  }
  const ModelInfo& m = v.info;
  if (v.data != data || v.size != size) fail("view bytes");
  if (size != model_file_size(m)) fail("accepted size differs from the size the dims imply");
  if (m.D < 2 || m.D > DMAX || m.K < 1 || m.K > KMAX || m.P < 1 || m.P > PMAX) fail("accepted dims");
  // Touch every value through the accessors (ASan checks the bounds).
  for (int k = 0; k < m.K; ++k)
    if (!std::isfinite(v.prior(k))) fail("accepted a non-finite prior");
  for (int p = 0; p < m.P; ++p)
    for (int k = 0; k < m.K; ++k)
      for (int r = 0; r < m.D; ++r) {
        if (!std::isfinite(v.mu(p, k, r))) fail("accepted a non-finite mean");
        for (int c = 0; c < m.D; ++c)
          if (!std::isfinite(v.sigma(p, k, r, c))) fail("accepted a non-finite covariance");
      }
  char name[kVarNameLen];
  for (int d = 0; d < m.D; ++d) v.name(d, name);
  return true;
}

template <class S>
TickInput<S> nominal_input(S t) {
  TickInput<S> in;
  in.t = t;
  in.left.p = Vec3<S>(S(0.5), S(0.3), S(0.2));
  in.right.p = Vec3<S>(S(0.5), S(-0.3), S(0.2));
  in.object.p = Vec3<S>(S(0.8), S(0), S(-0.5));
  in.left.v = Vec3<S>(S(0.1), S(0), S(0));
  in.right.w = Vec3<S>(S(0), S(0.2), S(0));
  return in;
}

template <class S>
void check_output(const TickOutput<S>& out, Status st) {
  if (st != out.status) fail("returned status differs from out.status");
  if (!is_tick_status(st)) fail("tick status");
  if (!bipose_test::output_finite(out)) fail("non-finite tick output");
}

/// A few ticks of a loaded (or refused) runtime: nominal, q -> -q, a NaN.
template <class S, class R>
void tick_a_few(R& rep) {
  TickOutput<S> out;
  for (int i = 0; i < 4; ++i) {
    TickInput<S> in = nominal_input<S>(S(0.5) * S(i));
    if (i == 2) in.left.q = -in.left.q;
    if (i == 3) in.right.p[0] = std::numeric_limits<S>::quiet_NaN();
    check_output(out, rep.tick(in, out));
  }
}

template <class S>
void check_runtime(const std::uint8_t* data, std::size_t size) {
  static Reproducer<S, 10, 2> rep;
  for (ReproductionOrder order : {ReproductionOrder::product_then_gmr, ReproductionOrder::gmr_then_product}) {
    const Status ls = rep.load(data, size, order);
    if (!is_reader_status(ls) && ls != Status::bad_schema) fail("load status");
    if ((ls == Status::ok) != rep.loaded()) fail("loaded() disagrees with load()");
    tick_a_few<S>(rep);
  }
}

/// The fixed-point runtime: load straight from the bytes (float and double
/// load arithmetic), the same ticks through its float/double boundary.
template <class S>
void check_fixed_runtime(const std::uint8_t* data, std::size_t size) {
  static fx::ReproducerQ<10, 2> rep;
  for (ReproductionOrder order : {ReproductionOrder::product_then_gmr, ReproductionOrder::gmr_then_product}) {
    const Status ls = rep.template load<S>(data, size, order);
    if (!is_reader_status(ls) && ls != Status::bad_schema && ls != Status::unsupported_order)
      fail("fixed-point load status");
    if ((ls == Status::ok) != rep.loaded()) fail("fixed-point loaded() disagrees with load()");
    if (order == ReproductionOrder::product_then_gmr && ls == Status::ok) fail("fixed-point accepted product_then_gmr");
    tick_a_few<S>(rep);
  }
}

void check_generic(const std::uint8_t* data, std::size_t size) {
  constexpr int DM = 16, KM = 8, PM = 4;
  static Model<double, DM, KM, PM> model;
  static GenericWorkspace<double, DM, KM, PM> ws;
  for (ReproductionOrder order : {ReproductionOrder::product_then_gmr, ReproductionOrder::gmr_then_product}) {
    ws.reset();
    const Status ls = model.load(data, size, order);
    if (!is_reader_status(ls)) fail("generic load status");
    if (ls != Status::ok) continue;
    TaskFrame<double, DM> frames[PM];
    for (int j = 0; j < PM; ++j) {
      frames[j].A = MatN<double, DM>::Identity(model.D, model.D);
      frames[j].b = VecN<double, DM>::Zero(model.D);
      frames[j].b[1 % model.D] = 0.1 * j;
    }
    double out[DM];
    const Status es = evaluate(model, ws, frames, 0.25, out);
    if (!outputs_valid(es) && es != Status::numerical_failure && es != Status::bad_argument) fail("evaluate status");
    // A valid file with a huge time mean once made evaluate() return ok with
    // NaN outputs (R7, fixed; docs/reliability.md).
    if (outputs_valid(es))
      for (int i = 0; i < model.D - 1; ++i)
        if (!std::isfinite(out[i])) fail("evaluate returned ok with a non-finite output (R7)");
  }
}

// The runtime loads re-run the reader; they are only tried when the reader
// at the same capacities accepted the file (a refusal there is the reader's
// own, already checked), which keeps the harness at a useful speed.
void check_all(const std::uint8_t* data, std::size_t size) {
  const bool rt_d = check_reader<15, 10, 2, double>(data, size);
  const bool rt_f = check_reader<15, 10, 2, float>(data, size);
  const bool gen = check_reader<16, 8, 4, double>(data, size);
  check_reader<64, 64, 8, double>(data, size);
  if (rt_d) check_runtime<double>(data, size);
  if (rt_f) check_runtime<float>(data, size);
  if (rt_d) check_fixed_runtime<double>(data, size);
  if (rt_f) check_fixed_runtime<float>(data, size);
  if (gen) check_generic(data, size);
}

void fix_crc(std::vector<std::uint8_t>& b) {
  if (b.size() < kModelHeaderSizeV1 + 4u) return;
  const std::size_t body = b.size() - 4u;
  detail::put_u32(b.data() + body, crc32(b.data(), body));
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  // 1. As given (an exact-size copy, so ASan sees any read past the end).
  std::vector<std::uint8_t> raw(data, data + size);
  check_all(raw.empty() ? nullptr : raw.data(), raw.size());
  if (size < kModelHeaderSizeV1 + 4u) return 0;
  // 2. CRC recomputed.
  std::vector<std::uint8_t> fixed(raw);
  fix_crc(fixed);
  check_all(fixed.data(), fixed.size());
  // 3. Sized from the header's dims (bounded: the runtime's capacities with
  //    some margin, so dims_exceed_capacity stays reachable without huge buffers).
  ModelInfo m;
  m.version = detail::get_u16(raw.data() + 8) == 1 ? 1 : kModelFormatVersion;  // the header size
  m.scalar = raw[11] == 1 ? PayloadScalar::f32 : PayloadScalar::f64;
  m.D = detail::get_u16(raw.data() + 12);
  m.K = detail::get_u16(raw.data() + 14);
  m.P = detail::get_u16(raw.data() + 16);
  if (m.D > 70 || m.K > 70 || m.P > 9) return 0;
  const std::size_t want = model_file_size(m);
  if (want > (std::size_t(1) << 22)) return 0;
  std::vector<std::uint8_t> sized(raw);
  sized.resize(want, 0);
  detail::put_u32(sized.data() + 520, static_cast<std::uint32_t>(model_payload_size(m)));
  fix_crc(sized);
  check_all(sized.data(), sized.size());
  return 0;
}
