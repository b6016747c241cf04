// Past the trained time range (docs/runtime.md "Past the trained time range"):
// the range derived from the time marginal, the runtime in double, float and
// fixed point and the host reproduction hold the attractor at the range's end
// for t far past it (60 s, 1e6 s on 8 s demonstrations) or before it (t < 0),
// report time_clamped (not a fault), stay finite and allocate nothing. The
// double runtime's clamped attractors are compared with the dense reference
// (testkit's DenseReference, which computes the range densely on its own); the
// host reproduction (a product the tools use, not the reference) with both.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <iterator>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "bipose/testkit/alloc_counter.hpp"
#include "bipose/runtime/fixed/tick_q.hpp"
#include "bipose/runtime/reproducer.hpp"
#include "bipose/train/model_io.hpp"
#include "bipose/train/reproduce.hpp"
#include "bipose/testkit/model_factory.hpp"
#include "bipose/testkit/reference.hpp"
#include "property.hpp"
#include "reliability_support.hpp"
#include "bipose/testkit/trace.hpp"
#include "bipose/testkit/replay_model.hpp"

using namespace bipose;

namespace {
constexpr int KM = 16, PM = 2;
using QModel = fx::BimanualModelQ<KM, PM>;

// The two trained models (8 s sweep demonstrations at 100 Hz, `bipose demos` +
// `bipose train`): the target image's and the reliability tests'.
std::vector<std::vector<std::uint8_t>> trained_models() {
  std::vector<std::vector<std::uint8_t>> m;
  m.emplace_back(bipose_replay_model, bipose_replay_model + bipose_replay_model_size);
  std::ifstream f(std::string(BIPOSE_SOURCE_DIR) + "/tests/reliability/data/sweep_k10p2.bpm", std::ios::binary);
  m.emplace_back(std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>());
  return m;
}

// Measured poses and rates of the last row of the recorded trace, at time t.
template <class S>
TickInput<S> last_row_at(S t) {
  TickInput<S> in = bipose_target::trace_input<S>(bipose_target::kTraceRows - 1);
  in.t = t;
  in.left.q.normalize();
  in.right.q.normalize();
  in.object.q.normalize();
  return in;
}

template <class S>
double attractor_diff(const TickOutput<S>& a, const TickOutput<S>& b) {
  double d = 0;
  const ArmOutput<S>* x[2] = {&a.left, &a.right};
  const ArmOutput<S>* y[2] = {&b.left, &b.right};
  for (int i = 0; i < 2; ++i) {
    d = std::fmax(d, double((x[i]->attractor_p - y[i]->attractor_p).template lpNorm<Eigen::Infinity>()));
    d = std::fmax(d, double((x[i]->attractor_q - y[i]->attractor_q).template lpNorm<Eigen::Infinity>()));
  }
  return d;
}

template <class S>
void check_runtime(const std::vector<std::uint8_t>& bytes, ReproductionOrder order, double tol) {
  auto rep = std::make_unique<Reproducer<S, KM, PM>>();
  REQUIRE(rep->load(bytes.data(), bytes.size(), order) == Status::ok);
  const InputRange<S> r = rep->model().input_range;
  TickOutput<S> at_end, at_begin, out;
  REQUIRE(rep->tick(last_row_at<S>(r.end), at_end) == Status::ok);  // the end itself is inside
  rep->reset();
  REQUIRE(rep->tick(last_row_at<S>(r.begin), at_begin) == Status::ok);
  const S far[] = {S(60), S(1e6), S(1e30), std::numeric_limits<S>::max(), S(-1), S(-1e6),
                   std::numeric_limits<S>::lowest()};
  for (const S t : far) {
    INFO("order " << order_name(order) << " t " << double(t) << " range [" << double(r.begin) << ", " << double(r.end) << "]");
    rep->reset();
    bipose_test::AllocationScope scope;
    const Status st = rep->tick(last_row_at<S>(t), out);
    CHECK(scope.count() == 0);
    CHECK(st == Status::time_clamped);
    CHECK(out.status == Status::time_clamped);
    CHECK(bipose_rel::output_finite(out));
    CHECK(attractor_diff(out, t > S(0) ? at_end : at_begin) <= tol);
  }
  // A reproduction that runs on: ok up to the end, then time_clamped with the
  // attractor held; the time base still follows the measured t.
  rep->reset();
  double drift = 0;
  int ok = 0, clamped = 0;
  {
    bipose_test::AllocationScope scope;
    for (int n = 0; n <= 5300; ++n) {  // 7 s .. 60 s, 10 ms steps
      const S t = S(7) + S(0.01) * S(n);
      const Status st = rep->tick(last_row_at<S>(t), out);
      REQUIRE(outputs_valid(st));
      CHECK((st == Status::time_clamped) == (t > r.end));
      ok += st == Status::ok;
      clamped += st == Status::time_clamped;
      if (st == Status::time_clamped) drift = std::fmax(drift, attractor_diff(out, at_end));
    }
    CHECK(scope.count() == 0);
  }
  INFO("order " << order_name(order) << " ok " << ok << " clamped " << clamped << " drift " << drift);
  CHECK(ok > 0);
  CHECK(clamped > 5000);
  CHECK(drift <= tol);
  // Faults are unchanged past the range.
  CHECK(rep->tick(last_row_at<S>(S(59)), out) == Status::time_backwards);
  CHECK(rep->tick(last_row_at<S>(S(61)), out) == Status::time_jump);
  CHECK(rep->tick(last_row_at<S>(std::numeric_limits<S>::infinity()), out) == Status::non_finite_input);
  CHECK(rep->tick(last_row_at<S>(S(60.01)), out) == Status::time_clamped);
}
}  // namespace

TEST_CASE("trained time range: the time marginal's mean -+ sqrt(3) sigma, exact for uniform time",
          "[runtime][time_range]") {
  // One component with the moments of t uniform on [0, 8]: the range is [0, 8].
  const double T = 8.0;
  const InputRange<double> one = trained_input_range<double>(
      1, [](int) { return 1.0; }, [&](int) { return T / 2; }, [&](int) { return T * T / 12; });
  CHECK(std::fabs(one.begin) < 1e-12);
  CHECK(std::fabs(one.end - T) < 1e-12);
  // K equal bins of a uniform [0, T]: the same range (the mixture keeps the moments).
  const int K = 10;
  const double w = T / K;
  const InputRange<double> bins = trained_input_range<double>(
      K, [&](int) { return 1.0 / K; }, [&](int k) { return (k + 0.5) * w; }, [&](int) { return w * w / 12; });
  CHECK(std::fabs(bins.begin) < 1e-12);
  CHECK(std::fabs(bins.end - T) < 1e-12);
  // An overflowing variance gives the whole line (nothing clamped).
  const InputRange<double> huge = trained_input_range<double>(
      2, [](int) { return 0.5; }, [](int k) { return k == 0 ? -1e200 : 1e200; }, [](int) { return 1.0; });
  CHECK(std::isinf(huge.begin));
  CHECK(std::isinf(huge.end));
  bool c = true;
  CHECK(clamp_input(1e300, huge, c) == 1e300);
  CHECK(!c);
  // The trained models: 8 s demonstrations at 100 Hz give [-dt/2, T + dt/2] to within reg.
  for (const auto& bytes : trained_models()) {
    REQUIRE(!bytes.empty());
    auto md = std::make_unique<Model<double, 15, KM, PM>>();
    auto mf = std::make_unique<Model<float, 15, KM, PM>>();
    REQUIRE(md->load(bytes.data(), bytes.size()) == Status::ok);
    REQUIRE(mf->load(bytes.data(), bytes.size()) == Status::ok);
    const InputRange<double> r = md->input_range;
    INFO("range [" << r.begin << ", " << r.end << "]");
    CHECK(std::fabs(r.begin - -0.005) < 2e-3);
    CHECK(std::fabs(r.end - 8.005) < 2e-3);
    CHECK(std::fabs(double(mf->input_range.begin) - r.begin) < 1e-5);
    CHECK(std::fabs(double(mf->input_range.end) - r.end) < 1e-5);
    // The host's rule is the same computation on the same numbers.
    const bipose::train::TPGMM g = bipose::train::parse_model("model", bytes).gmm;
    const InputRange<double> h = bipose::train::trained_range(g);
    CHECK(h.begin == r.begin);
    CHECK(h.end == r.end);
  }
}

TEST_CASE("time past the trained range: double and float runtime hold the end attractor, time_clamped, no heap",
          "[runtime][time_range]") {
  for (const auto& bytes : trained_models()) {
    REQUIRE(!bytes.empty());
    for (ReproductionOrder order : {ReproductionOrder::product_then_gmr, ReproductionOrder::gmr_then_product}) {
      // Same arithmetic at the same clamped t: equal to rounding.
      check_runtime<double>(bytes, order, 1e-12);
      check_runtime<float>(bytes, order, 1e-6);
    }
  }
}

TEST_CASE("time past the trained range: the fixed-point tick holds the end attractor, time_clamped, no heap",
          "[runtime][time_range][fixed_point]") {
  double worst_fixed = 0;
  for (const auto& bytes : trained_models()) {
    REQUIRE(!bytes.empty());
    auto md = std::make_unique<Model<double, 15, KM, PM>>();
    auto mf = std::make_unique<Model<float, 15, KM, PM>>();
    REQUIRE(md->load(bytes.data(), bytes.size(), ReproductionOrder::gmr_then_product) == Status::ok);
    REQUIRE(mf->load(bytes.data(), bytes.size(), ReproductionOrder::gmr_then_product) == Status::ok);
    auto qws = std::make_unique<fx::WorkspaceQ<KM>>();
    for (int from_float = 0; from_float < 2; ++from_float) {
      auto qm = std::make_unique<QModel>();
      REQUIRE((from_float ? qm->load<float>(bytes.data(), bytes.size()) : qm->load<double>(bytes.data(), bytes.size())) ==
              Status::ok);
      // Q16 rounding of the double range.
      CHECK(std::fabs(std::ldexp(double(qm->t_end), -fx::kTFrac) - md->input_range.end) < 1e-4);
      CHECK(std::fabs(std::ldexp(double(qm->t_begin), -fx::kTFrac) - md->input_range.begin) < 1e-4);
      const TickInput<double> in = last_row_at<double>(0.0);
      fx::ArmStateQ arm[2];
      const ArmMeasurement<double>* meas[2] = {&in.left, &in.right};
      for (int a = 0; a < 2; ++a) {
        for (int i = 0; i < 3; ++i) arm[a].pose.p[i] = fx::q_of(meas[a]->p[i], fx::kPFrac);
        for (int i = 0; i < 4; ++i) arm[a].pose.q[i] = fx::q_of(meas[a]->q[i], fx::kQFrac);
        for (int i = 0; i < 3; ++i) arm[a].v[i] = fx::q_of(meas[a]->v[i], 16);
        for (int i = 0; i < 3; ++i) arm[a].w[i] = fx::q_of(meas[a]->w[i], 16);
      }
      fx::PoseQ obj;
      for (int i = 0; i < 3; ++i) obj.p[i] = fx::q_of(in.object.p[i], fx::kPFrac);
      for (int i = 0; i < 4; ++i) obj.q[i] = fx::q_of(in.object.q[i], fx::kQFrac);
      fx::ArmCommandQ end_cmd[2], begin_cmd[2], cmd[2];
      REQUIRE(fx::tick_q(*qm, *qws, qm->t_end, arm[0], arm[1], obj, end_cmd) == Status::ok);
      REQUIRE(fx::tick_q(*qm, *qws, qm->t_begin, arm[0], arm[1], obj, begin_cmd) == Status::ok);
      // Against the dense reference at the range's end: the fixed-point accuracy.
      const Eigen::VectorXd xd =
          bipose_test::DenseReference(bytes)
              .bimanual(ReproductionOrder::gmr_then_product, md->input_range.end, Pose<double>{in.left.p, in.left.q},
                        Pose<double>{in.right.p, in.right.q}, in.object)
              .x;
      for (int a = 0; a < 2; ++a)
        for (int i = 0; i < 3; ++i) {
          const double e = std::fabs(std::ldexp(double(end_cmd[a].attractor.p[i]), -fx::kPFrac) - xd[7 * a + i]);
          worst_fixed = std::fmax(worst_fixed, e);
          CHECK(e < 1e-4);
        }
      // The caller's seconds -> Q16 conversion saturates (q_of), so 1e6 s
      // cannot overflow the int32 input.
      CHECK(fx::q_of(1e6, fx::kTFrac) == INT32_MAX);
      CHECK(fx::q_of(-1e6, fx::kTFrac) == INT32_MIN);
      const std::int32_t far[] = {fx::q_of(60.0, fx::kTFrac), fx::q_of(1e6, fx::kTFrac),
                                  fx::q_of(-1.0, fx::kTFrac), INT32_MIN, qm->t_end + 1};
      for (const std::int32_t t : far) {
        INFO("t (Q16) " << t << " from float " << from_float);
        bipose_test::AllocationScope scope;
        const Status st = fx::tick_q(*qm, *qws, t, arm[0], arm[1], obj, cmd);
        CHECK(scope.count() == 0);
        CHECK(st == Status::time_clamped);
        const fx::ArmCommandQ* ref = t > 0 ? end_cmd : begin_cmd;
        for (int a = 0; a < 2; ++a) {
          for (int i = 0; i < 3; ++i) CHECK(cmd[a].attractor.p[i] == ref[a].attractor.p[i]);
          for (int i = 0; i < 4; ++i) CHECK(cmd[a].attractor.q[i] == ref[a].attractor.q[i]);
          for (int i = 0; i < 3; ++i) CHECK(cmd[a].acc_lin[i] == ref[a].acc_lin[i]);
          for (int i = 0; i < 3; ++i) CHECK(cmd[a].acc_ang[i] == ref[a].acc_ang[i]);
        }
      }
    }
  }
  std::printf("time range: fixed-point end attractor vs reference worst %.3g m\n", worst_fixed);
}

TEST_CASE("time past the trained range: the double runtime clamps as the dense reference does, and so does the host",
          "[runtime][time_range][host]") {
  double worst_ref = 0, worst_host = 0;
  for (const auto& bytes : trained_models()) {
    REQUIRE(!bytes.empty());
    const bipose_test::DenseReference ref(bytes);
    const bipose::train::HostModel hm = bipose::train::parse_model("model", bytes);
    const InputRange<double> r = bipose::train::trained_range(hm.gmm);
    const TickInput<double> in = last_row_at<double>(0.0);
    const Pose<double> l{in.left.p, in.left.q}, rr{in.right.p, in.right.q};
    for (ReproductionOrder o : {ReproductionOrder::product_then_gmr, ReproductionOrder::gmr_then_product}) {
      const auto end = bipose::train::reproduce_bimanual(hm.gmm, hm.info, r.end, l, rr, in.object, o);
      CHECK(!end.input_clamped);
      auto md = std::make_unique<Model<double, 15, KM, PM>>();
      REQUIRE(md->load(bytes.data(), bytes.size(), o) == Status::ok);
      auto ws = std::make_unique<Workspace<double, KM>>();
      // The reference's own range has the runtime's ends (to rounding).
      const InputRange<double> rt = md->input_range;
      CHECK(!ref.bimanual(o, rt.end - 1e-9, l, rr, in.object).clamped);
      CHECK(!ref.bimanual(o, rt.begin + 1e-9, l, rr, in.object).clamped);
      CHECK(ref.bimanual(o, rt.end + 1e-9, l, rr, in.object).clamped);
      CHECK(ref.bimanual(o, rt.begin - 1e-9, l, rr, in.object).clamped);
      for (double t : {60.0, 1e6, -1.0, std::numeric_limits<double>::max(), std::numeric_limits<double>::lowest()}) {
        INFO("order " << order_name(o) << " t " << t);
        double x[14];
        CHECK(regress_bimanual(*md, *ws, t, l, rr, in.object, x) == Status::time_clamped);
        const bipose_test::Reference dense = ref.bimanual(o, t, l, rr, in.object);
        CHECK(dense.clamped);
        for (int i = 0; i < 14; ++i) worst_ref = std::fmax(worst_ref, std::fabs(x[i] - dense.x[i]));
        // The host path: clamps, holds the end exactly, agrees with the runtime.
        const auto rep = bipose::train::reproduce_bimanual(hm.gmm, hm.info, t, l, rr, in.object, o);
        CHECK(rep.input_clamped);
        const auto& held = t > 0 ? end : bipose::train::reproduce_bimanual(hm.gmm, hm.info, r.begin, l, rr, in.object, o);
        CHECK((rep.mu - held.mu).lpNorm<Eigen::Infinity>() == 0.0);
        for (int i = 0; i < 14; ++i) worst_host = std::fmax(worst_host, std::fabs(x[i] - rep.mu[i]));
      }
    }
  }
  std::printf("time range, clamped: double runtime vs reference worst %.3g, vs host %.3g\n", worst_ref, worst_host);
  CHECK(worst_ref < 1e-12);
  CHECK(worst_host < 1e-12);
}

TEST_CASE("time past the trained range: generic models clamp the input through frame 0's input row",
          "[runtime][time_range][generic]") {
  auto g = bipose_test::rng(4711);
  constexpr int DM = 6;
  bipose_test::FactoryOptions o;
  o.K = 4;
  o.P = 2;
  const auto bytes = bipose_test::make_model_file(g, o, false, 4);
  REQUIRE(!bytes.empty());
  const bipose::train::HostModel hm = bipose::train::parse_model("generic", bytes);
  double worst_ref = 0;
  for (ReproductionOrder order : {ReproductionOrder::product_then_gmr, ReproductionOrder::gmr_then_product}) {
    auto m = std::make_unique<Model<double, DM, 4, 2>>();
    auto ws = std::make_unique<GenericWorkspace<double, DM, 4, 2>>();
    REQUIRE(m->load(bytes.data(), bytes.size(), order) == Status::ok);
    TaskFrame<double, DM> f[2];
    std::vector<bipose::train::TaskFrame> hf;
    for (int j = 0; j < 2; ++j) {
      f[j].A = MatN<double, DM>::Identity(4, 4);
      f[j].b = VecN<double, DM>::Zero(4);
      f[j].b[1] = 0.2 * j;
      hf.push_back(bipose::train::TaskFrame{f[j].A, f[j].b});
    }
    // Frame 0 scales and shifts the input: the world range is 2 [b, e] + 1.
    f[0].A(0, 0) = 2.0;
    f[0].b[0] = 1.0;
    f[1].A(0, 0) = 2.0;
    f[1].b[0] = 1.0;
    hf[0] = bipose::train::TaskFrame{f[0].A, f[0].b};
    hf[1] = bipose::train::TaskFrame{f[1].A, f[1].b};
    const bipose_test::DenseReference ref(bytes);
    const std::vector<Eigen::MatrixXd> RA{hf[0].A, hf[1].A};
    const std::vector<Eigen::VectorXd> Rb{hf[0].b, hf[1].b};
    const double end = 2.0 * m->input_range.end + 1.0;
    double at_end[DM], out[DM];
    REQUIRE(evaluate(*m, *ws, f, end, at_end) == Status::ok);
    for (double t : {end + 1.0, 1e6, 1e300}) {
      INFO("order " << order_name(order) << " t " << t);
      bipose_test::AllocationScope scope;
      CHECK(evaluate(*m, *ws, f, t, out) == Status::time_clamped);
      CHECK(scope.count() == 0);
      for (int i = 0; i < 3; ++i) CHECK(std::fabs(out[i] - at_end[i]) < 1e-12);
      const bipose_test::Reference dense = ref.eval(order, RA, Rb, t);
      CHECK(dense.clamped);
      for (int i = 0; i < 3; ++i) worst_ref = std::fmax(worst_ref, std::fabs(dense.x[i] - out[i]));
      const auto h = bipose::train::reproduce(hm.gmm, t, hf, order);
      CHECK(h.input_clamped);
      for (int i = 0; i < 3; ++i) CHECK(std::fabs(h.mu[i] - out[i]) < 1e-9);
    }
    CHECK(evaluate(*m, *ws, f, 0.5 * (end + 2.0 * m->input_range.begin + 1.0), out) == Status::ok);
    if (order == ReproductionOrder::product_then_gmr) {
      // A coupled input has no world range of its own: not clamped.
      f[0].A(1, 0) = 0.3;
      CHECK(evaluate(*m, *ws, f, end + 1.0, out) == Status::ok);
      hf[0] = bipose::train::TaskFrame{f[0].A, f[0].b};
      CHECK(!bipose::train::reproduce(hm.gmm, end + 1.0, hf, ReproductionOrder::product_then_gmr).input_clamped);
      CHECK(!ref.eval(order, {hf[0].A, hf[1].A}, Rb, end + 1.0).clamped);
    }
  }
  std::printf("time range, generic, clamped: runtime vs reference worst %.3g\n", worst_ref);
  CHECK(worst_ref < 1e-12);
}
