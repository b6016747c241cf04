#include <catch2/catch.hpp>
#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>

#include "bipose/runtime/reproducer.hpp"
#include "bipose/testkit/model_factory.hpp"
#include "property.hpp"
#include "tick_input.hpp"
#include "bipose/testkit/reference.hpp"
#include "bipose/testkit/replay_model.hpp"
#include "bipose/testkit/trace.hpp"

// test_runtime_scalar compiles this file with -DBIPOSE_NO_SIMD: make sure that
// really selects the scalar kernels.
#if defined(BIPOSE_NO_SIMD)
static_assert(BIPOSE_RT_SIMD == 0, "BIPOSE_NO_SIMD must select the scalar kernels");
#endif

using namespace bipose;
using bipose_test::FactoryOptions;

namespace {

using Rep = Reproducer<double, 16, 2>;
using RepF = Reproducer<float, 16, 2>;

Pose<double> random_pose(std::mt19937_64& g, double scale) {
  std::uniform_real_distribution<double> u(-scale, scale);
  Pose<double> p;
  p.p = Vec3<double>(u(g), u(g), u(g));
  p.q = bipose_test::random_quat(g);
  return p;
}

TickInput<double> random_input(std::mt19937_64& g, double t) {
  TickInput<double> in;
  std::uniform_real_distribution<double> u(-0.3, 0.3);
  in.t = t;
  const Pose<double> l = random_pose(g, 0.5), r = random_pose(g, 0.5);
  in.left.p = l.p;
  in.left.q = l.q;
  in.right.p = r.p;
  in.right.q = r.q;
  in.left.v = Vec3<double>(u(g), u(g), u(g));
  in.left.w = Vec3<double>(u(g), u(g), u(g));
  in.right.v = Vec3<double>(u(g), u(g), u(g));
  in.right.w = Vec3<double>(u(g), u(g), u(g));
  in.object = random_pose(g, 0.5);
  return in;
}

template <class S>
bool all_finite(const TickOutput<S>& o) {
  const ArmOutput<S>* a[2] = {&o.left, &o.right};
  for (auto* x : a)
    if (!x->attractor_p.allFinite() || !x->attractor_q.allFinite() || !x->acc_lin.allFinite() ||
        !x->acc_ang.allFinite())
      return false;
  return true;
}

double max_diff(const TickOutput<double>& a, const TickOutput<double>& b) {
  double d = 0;
  const ArmOutput<double>* x[2] = {&a.left, &a.right};
  const ArmOutput<double>* y[2] = {&b.left, &b.right};
  for (int i = 0; i < 2; ++i) {
    d = std::max(d, (x[i]->attractor_p - y[i]->attractor_p).cwiseAbs().maxCoeff());
    d = std::max(d, (x[i]->attractor_q - y[i]->attractor_q).cwiseAbs().maxCoeff());
    d = std::max(d, (x[i]->acc_lin - y[i]->acc_lin).cwiseAbs().maxCoeff());
    d = std::max(d, (x[i]->acc_ang - y[i]->acc_ang).cwiseAbs().maxCoeff());
  }
  return d;
}

const ReproductionOrder kOrders[2] = {ReproductionOrder::product_then_gmr, ReproductionOrder::gmr_then_product};

}  // namespace

TEST_CASE("regress_bimanual equals the straightforward dense reproduction", "[runtime][reference]") {
  auto g = bipose_test::rng(401);
  for (int P : {1, 2})
    for (ReproductionOrder order : kOrders) {
      FactoryOptions o;
      o.P = P;
      const auto bytes = bipose_test::make_model_file(g, o);
      REQUIRE(!bytes.empty());
      auto rep = std::make_unique<Rep>();
      REQUIRE(rep->load(bytes.data(), bytes.size(), order) == Status::ok);
      const bipose_test::DenseReference dense(bytes);
      double worst = 0;
      for (std::uint64_t c = 0; c < bipose_test::prop_count(); ++c) {
        const TickInput<double> in = random_input(g, std::uniform_real_distribution<double>(-1.0, 9.0)(g));
        Pose<double> l{in.left.p, in.left.q}, r{in.right.p, in.right.q};
        double xi[14];
        REQUIRE(outputs_valid(regress_bimanual(rep->model(), rep->workspace(), in.t, l, r, in.object, xi)));
        const Eigen::VectorXd ref = dense.bimanual(order, in.t, l, r, in.object).x;
        for (int i = 0; i < 14; ++i) worst = std::max(worst, std::abs(xi[i] - ref[i]));
      }
      INFO("P " << P << " order " << order_name(order) << " worst " << worst);
      CHECK(worst < 1e-12);
    }
}

TEST_CASE("flipping the sign of any input quaternion changes no output by more than 1e-12", "[runtime][signs]") {
  auto g = bipose_test::rng(402);
  for (ReproductionOrder order : kOrders) {
    const auto bytes = bipose_test::make_model_file(g, FactoryOptions{});
    auto a = std::make_unique<Rep>();
    auto b = std::make_unique<Rep>();
    REQUIRE(a->load(bytes.data(), bytes.size(), order) == Status::ok);
    REQUIRE(b->load(bytes.data(), bytes.size(), order) == Status::ok);
    a->limits().object_jump_pos = 1e9;
    a->limits().object_jump_angle = 10;
    b->limits() = a->limits();
    double worst = 0;
    for (std::uint64_t c = 0; c < bipose_test::prop_count(); ++c) {
      TickInput<double> in = random_input(g, 0.01 * double(c));
      TickOutput<double> oa, ob;
      REQUIRE(outputs_valid(a->tick(in, oa)));
      const int mask = int(c % 7) + 1;  // every non-empty subset of {left, right, object}
      if (mask & 1) in.left.q = -in.left.q;
      if (mask & 2) in.right.q = -in.right.q;
      if (mask & 4) in.object.q = -in.object.q;
      REQUIRE(outputs_valid(b->tick(in, ob)));
      worst = std::max(worst, max_diff(oa, ob));
    }
    INFO("worst " << worst);
    CHECK(worst <= 1e-12);
  }
}

TEST_CASE("object frame cache: a moved object gives the same result as a fresh workspace", "[runtime][cache]") {
  auto g = bipose_test::rng(403);
  const auto bytes = bipose_test::make_model_file(g, FactoryOptions{});
  for (ReproductionOrder order : kOrders) {
    auto a = std::make_unique<Rep>();
    REQUIRE(a->load(bytes.data(), bytes.size(), order) == Status::ok);
    for (int c = 0; c < 50; ++c) {
      const TickInput<double> in = random_input(g, 0.1 * c);
      Pose<double> l{in.left.p, in.left.q}, r{in.right.p, in.right.q};
      // Same object for a few calls, then a new one: cached vs fresh must agree exactly.
      Pose<double> obj = in.object;
      double x1[14], x2[14];
      for (int rep = 0; rep < 3; ++rep) {
        REQUIRE(outputs_valid(regress_bimanual(a->model(), a->workspace(), in.t + rep, l, r, obj, x1)));
        Workspace<double, 16> fresh;
        REQUIRE(outputs_valid(regress_bimanual(a->model(), fresh, in.t + rep, l, r, obj, x2)));
        for (int i = 0; i < 14; ++i) CHECK(x1[i] == x2[i]);
      }
    }
  }
}

TEST_CASE("P = 1 object-only model: GMR-only ticks when the object is static", "[runtime][cache]") {
  auto g = bipose_test::rng(404);
  FactoryOptions o;
  o.P = 1;
  const auto bytes = bipose_test::make_model_file(g, o);
  auto a = std::make_unique<Rep>();
  REQUIRE(a->load(bytes.data(), bytes.size()) == Status::ok);
  TickInput<double> in = random_input(g, 0.0);
  TickOutput<double> out;
  for (int c = 0; c < 100; ++c) {
    in.t = 0.001 * c;
    REQUIRE(a->tick(in, out) == Status::ok);
    CHECK(a->workspace().product.comp.valid);
  }
}

TEST_CASE("tick outputs follow eqs. (5) and (7) with the model's gains", "[runtime][ds]") {
  auto g = bipose_test::rng(405);
  const auto bytes = bipose_test::make_model_file(g, FactoryOptions{});
  auto a = std::make_unique<Rep>();
  REQUIRE(a->load(bytes.data(), bytes.size()) == Status::ok);
  const TickInput<double> in = random_input(g, 1.0);
  TickOutput<double> out;
  REQUIRE(a->tick(in, out) == Status::ok);
  const ArmGains<double> gl = paper_gains_left<double>();
  const Vec3<double> acc = gl.kp.cwiseProduct(out.left.attractor_p - in.left.p) - gl.kv.cwiseProduct(in.left.v);
  CHECK((acc - out.left.acc_lin).norm() < 1e-9);
  const Vec3<double> acc_w =
      gl.ko.cwiseProduct(quat_error(out.left.attractor_q, in.left.q)) - gl.kw.cwiseProduct(in.left.w);
  CHECK((acc_w - out.left.acc_ang).norm() < 1e-9);
  CHECK(std::abs(out.left.attractor_q.norm() - 1) < 1e-12);
  CHECK(std::abs(out.right.attractor_q.norm() - 1) < 1e-12);
}

TEST_CASE("faults: distinct status, held attractor, damping only, no NaN, recovery", "[runtime][faults]") {
  auto g = bipose_test::rng(406);
  const auto bytes = bipose_test::make_model_file(g, FactoryOptions{});
  auto a = std::make_unique<Rep>();
  TickInput<double> in = random_input(g, 1.0);
  TickOutput<double> out;
  // No model: zero accelerations, measured pose as attractor.
  CHECK(a->tick(in, out) == Status::no_model);
  CHECK(out.status == Status::no_model);
  CHECK(all_finite(out));
  CHECK(out.left.acc_lin.isZero());
  REQUIRE(a->load(bytes.data(), bytes.size()) == Status::ok);
  REQUIRE(a->tick(in, out) == Status::ok);
  TickOutput<double> good = out;
  const ArmGains<double> gl = paper_gains_left<double>(), gr = paper_gains_right<double>();

  auto check_safe = [&](const TickInput<double>& bad, Status expect) {
    TickOutput<double> o;
    CHECK(a->tick(bad, o) == expect);
    CHECK(o.status == expect);
    CHECK(all_finite(o));
    CHECK(o.left.attractor_p == good.left.attractor_p);
    CHECK(o.right.attractor_q == good.right.attractor_q);
    Vec3<double> v = bad.left.v;
    for (int i = 0; i < 3; ++i)
      if (!std::isfinite(v[i])) v[i] = 0;
    CHECK((o.left.acc_lin + gl.kv.cwiseProduct(v)).norm() < 1e-12);
    Vec3<double> w = bad.right.w;
    for (int i = 0; i < 3; ++i)
      if (!std::isfinite(w[i])) w[i] = 0;
    CHECK((o.right.acc_ang + gr.kw.cwiseProduct(w)).norm() < 1e-12);
  };
  const double nan = std::numeric_limits<double>::quiet_NaN(), inf = std::numeric_limits<double>::infinity();
  TickInput<double> bad = in;
  bad.t = in.t + 0.001;
  bad.left.v[1] = nan;
  check_safe(bad, Status::non_finite_input);
  bad = in;
  bad.t = in.t + 0.002;
  bad.right.q[2] = inf;
  check_safe(bad, Status::non_finite_input);
  bad = in;
  bad.t = nan;
  check_safe(bad, Status::non_finite_input);
  bad = in;
  bad.t = in.t + 0.003;
  bad.object.q *= 1.1;
  check_safe(bad, Status::non_unit_quaternion);
  bad = in;
  bad.t = in.t - 0.5;
  check_safe(bad, Status::time_backwards);
  // Recovery: valid input again.
  in.t += 0.004;
  REQUIRE(a->tick(in, out) == Status::ok);
  good = out;
  // Object jump: faults until the new pose has been steady for settle ticks.
  bad = in;
  bad.object.p[0] += 0.2;
  const int settle = a->limits().object_settle_ticks;
  for (int i = 0; i < settle; ++i) {
    bad.t += 0.001;
    check_safe(bad, Status::object_frame_jump);
  }
  bad.t += 0.001;
  CHECK(a->tick(bad, out) == Status::ok);
  good = out;
  // Rotational jump.
  TickInput<double> rot = bad;
  rot.t += 0.001;
  rot.object.q = qmul(qexp<double>(Vec3<double>(0.2, 0, 0)), rot.object.q);
  TickOutput<double> o2;
  CHECK(a->tick(rot, o2) == Status::object_frame_jump);
  // Small steady motion of the object is not a jump.
  a->reset();
  TickInput<double> mv = in;
  for (int i = 0; i < 100; ++i) {
    mv.t += 0.001;
    mv.object.p[1] += 1e-3;
    REQUIRE(a->tick(mv, out) == Status::ok);
  }
  // reset(): time may restart.
  a->reset();
  in.t = 0;
  CHECK(a->tick(in, out) == Status::ok);
  good = out;
  // A timestamp far ahead is a time_jump and does not become the time base.
  bad = in;
  bad.t = 1e6;
  check_safe(bad, Status::time_jump);
  in.t += 0.001;
  CHECK(a->tick(in, out) == Status::ok);
  good = out;
  // Absurd but finite positions: never "ok" with a degenerate attractor.
  bad = in;
  bad.t += 0.001;
  bad.left.p = Vec3<double>::Constant(1e200);
  TickOutput<double> o3;
  const Status s3 = a->tick(bad, o3);
  CHECK(all_finite(o3));
  if (s3 == Status::ok) {
    CHECK(std::abs(o3.left.attractor_q.norm() - 1) < 1e-9);
    CHECK(std::abs(o3.right.attractor_q.norm() - 1) < 1e-9);
  }
}

TEST_CASE("a quaternion on the hemisphere boundary gives the same output for q and -q", "[runtime][signs]") {
  auto g = bipose_test::rng(409);
  const auto bytes = bipose_test::make_model_file(g, FactoryOptions{});
  auto a = std::make_unique<Rep>();
  REQUIRE(a->load(bytes.data(), bytes.size()) == Status::ok);
  const Quat<double> ref = a->model().quat_ref[0];
  // A unit quaternion exactly orthogonal to the reference (dot == 0 in floating point).
  const Quat<double> q(-ref[1], ref[0], -ref[3], ref[2]);
  REQUIRE(q.dot(ref) == 0.0);
  TickInput<double> in = random_input(g, 1.0);
  in.left.q = q;
  Pose<double> l{in.left.p, q}, r{in.right.p, in.right.q};
  Pose<double> lm{in.left.p, Quat<double>(-q)};
  double x1[14], x2[14];
  REQUIRE(regress_bimanual(a->model(), a->workspace(), in.t, l, r, in.object, x1) == Status::ok);
  REQUIRE(regress_bimanual(a->model(), a->workspace(), in.t, lm, r, in.object, x2) == Status::ok);
  for (int i = 0; i < 14; ++i) CHECK(x1[i] == x2[i]);
}

TEST_CASE("no NaN in any output under random garbage inputs", "[runtime][faults][property]") {
  auto g = bipose_test::rng(407);
  const auto bytes = bipose_test::make_model_file(g, FactoryOptions{});
  auto a = std::make_unique<Rep>();
  REQUIRE(a->load(bytes.data(), bytes.size()) == Status::ok);
  std::uniform_int_distribution<int> pick(0, 6);
  const double specials[] = {std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::infinity(),
                             -std::numeric_limits<double>::infinity(), 1e300, -1e300, 0.0, 1e-300};
  for (std::uint64_t c = 0; c < 20 * bipose_test::prop_count(); ++c) {
    TickInput<double> in = random_input(g, 0.001 * double(c));
    double* fields[] = {&in.t, &in.left.p[0], &in.left.q[1], &in.left.v[2], &in.right.w[0], &in.object.p[2],
                        &in.object.q[0], &in.right.q[3]};
    if (c % 3 == 0) *fields[c % 8] = specials[pick(g)];
    TickOutput<double> out;
    a->tick(in, out);
    REQUIRE(all_finite(out));
  }
}

TEST_CASE("float agrees with double over a whole closed-loop reproduction", "[runtime][float]") {
  auto g = bipose_test::rng(408);
  for (ReproductionOrder order : kOrders) {
    FactoryOptions o;
    o.scalar = PayloadScalar::f64;
    const auto bytes = bipose_test::make_model_file(g, o);
    auto d = std::make_unique<Rep>();
    auto f = std::make_unique<RepF>();
    REQUIRE(d->load(bytes.data(), bytes.size(), order) == Status::ok);
    REQUIRE(f->load(bytes.data(), bytes.size(), order) == Status::ok);
    // Closed loop on a unit-mass double integrator driven by the DOUBLE runtime;
    // the float runtime sees the same (rounded) measurements each tick.
    TickInput<double> in = random_input(g, 0.0);
    in.left.v.setZero();
    in.left.w.setZero();
    in.right.v.setZero();
    in.right.w.setZero();
    const double dt = 1e-3;
    double worst_p = 0, worst_q = 0, worst_acc = 0;
    for (int n = 0; n <= 8000; ++n) {
      in.t = n * dt;
      TickOutput<double> od;
      TickOutput<float> of;
      const TickInput<float> inf = bipose_test::cast_input<float>(in);
      REQUIRE(outputs_valid(d->tick(in, od)));
      REQUIRE(outputs_valid(f->tick(inf, of)));
      const ArmOutput<double>* ad[2] = {&od.left, &od.right};
      const ArmOutput<float>* af[2] = {&of.left, &of.right};
      for (int a = 0; a < 2; ++a) {
        worst_p = std::max(worst_p, (ad[a]->attractor_p - af[a]->attractor_p.cast<double>()).norm());
        worst_q = std::max(worst_q, quat_angle<double>(ad[a]->attractor_q, af[a]->attractor_q.cast<double>()));
        const double scale = 1.0 + ad[a]->acc_lin.norm();
        worst_acc = std::max(worst_acc, (ad[a]->acc_lin - af[a]->acc_lin.cast<double>()).norm() / scale);
      }
      // Integrate both arms (semi-implicit Euler; orientation by the exponential map).
      ArmMeasurement<double>* arms[2] = {&in.left, &in.right};
      for (int a = 0; a < 2; ++a) {
        arms[a]->v += dt * ad[a]->acc_lin;
        arms[a]->p += dt * arms[a]->v;
        arms[a]->w += dt * ad[a]->acc_ang;
        arms[a]->q = qmul(qexp<double>(0.5 * dt * arms[a]->w), arms[a]->q).normalized();
      }
    }
    INFO("order " << order_name(order) << " worst position " << worst_p << " m, angle " << worst_q << " rad, rel acc "
                  << worst_acc);
    // Stated tolerance (docs/runtime.md): 5e-5 m, 5e-4 rad, 1e-3 relative acceleration.
    CHECK(worst_p < 5e-5);
    CHECK(worst_q < 5e-4);
    CHECK(worst_acc < 1e-3);
  }
}

namespace {
// The weights a tick used (the order's own GMR weights).
template <class S>
const S* tick_weights(Reproducer<S, 16, 2>& r, ReproductionOrder o) {
  return o == ReproductionOrder::product_then_gmr ? r.workspace().product.w : r.workspace().gmr_first.gmr.w;
}

// The trained model over its recorded trace, with the default floor and with
// every component formed: the largest attractor difference (m, quaternion
// components) and the number of (tick, component) weights that were exactly
// 0 with the floor and not without it.
template <class S>
void floor_against_every_component(ReproductionOrder o, double& worst, long& skipped) {
  auto a = std::make_unique<Reproducer<S, 16, 2>>();
  auto b = std::make_unique<Reproducer<S, 16, 2>>();
  b->set_time_weight_floor(S(0));
  REQUIRE(a->load(bipose_replay_model, bipose_replay_model_size, o) == Status::ok);
  REQUIRE(b->load(bipose_replay_model, bipose_replay_model_size, o) == Status::ok);
  REQUIRE(a->model().log_weight_floor == kLogEpsilon<S>);  // the default
  // The default is the floor kTimeWeightFloor names (core/mixture.hpp), in log form.
  CHECK(std::log(kTimeWeightFloor<S>) == Approx(kLogEpsilon<S>).epsilon(1e-6));
  REQUIRE(b->model().forms_every_component());
  worst = 0;
  skipped = 0;
  const int K = a->model().K;
  for (int row = 0; row < bipose_target::kTraceRows; ++row) {
    const TickInput<S> in = bipose_target::trace_input<S>(row);
    TickOutput<S> oa, ob;
    REQUIRE(outputs_valid(a->tick(in, oa)));
    REQUIRE(outputs_valid(b->tick(in, ob)));
    const S* wa = tick_weights(*a, o);
    const S* wb = tick_weights(*b, o);
    S sum = S(0);
    for (int k = 0; k < K; ++k) {
      sum += wa[k];
      if (wa[k] == S(0) && wb[k] != S(0)) ++skipped;
      // A floored weight is one the default would give below epsilon times the largest.
      if (wa[k] == S(0)) CHECK(wb[k] <= std::numeric_limits<S>::epsilon());
    }
    CHECK(std::abs(double(sum) - 1.0) <= 8.0 * double(std::numeric_limits<S>::epsilon()));
    const ArmOutput<S>* x[2] = {&oa.left, &oa.right};
    const ArmOutput<S>* y[2] = {&ob.left, &ob.right};
    for (int i = 0; i < 2; ++i) {
      worst = std::max(worst, double((x[i]->attractor_p - y[i]->attractor_p).cwiseAbs().maxCoeff()));
      worst = std::max(worst, double((x[i]->attractor_q - y[i]->attractor_q).cwiseAbs().maxCoeff()));
    }
  }
}
}  // namespace

TEST_CASE("time weights' floor: a tick skips the components below it, with the outputs of every component formed",
          "[runtime][weights]") {
  for (ReproductionOrder o : kOrders) {
    double worst_d = 0, worst_f = 0;
    long skipped_d = 0, skipped_f = 0;
    floor_against_every_component<double>(o, worst_d, skipped_d);
    floor_against_every_component<float>(o, worst_f, skipped_f);
    INFO("order " << order_name(o) << ": double " << worst_d << " (" << skipped_d << " weights floored), float "
                  << worst_f << " (" << skipped_f << ")");
    // The trace covers 3 s of a model whose components span 8 s: most
    // components weigh less than epsilon at most ticks.
    CHECK(skipped_d > bipose_target::kTraceRows);
    CHECK(skipped_f > bipose_target::kTraceRows);
    CHECK(worst_d <= 1e-13);
    CHECK(worst_f <= 2e-6);
  }
}

TEST_CASE("time weights' floor: the default floors nothing the straightforward normalisation keeps above epsilon",
          "[runtime][weights]") {
  // normalise_log_weights with and without the floor on random log-weights.
  auto g = bipose_test::rng(2026);
  std::uniform_real_distribution<double> u(-80.0, 0.0);
  for (int n = 0; n < 1000; ++n) {
    double lw[16], ref[16];
    const int K = 1 + n % 16;
    for (int k = 0; k < K; ++k) lw[k] = ref[k] = u(g);
    normalise_log_weights(K, lw);
    normalise_log_weights(K, ref, kNoLogWeightFloor<double>);
    double mx = 0, sum = 0, moved = 0;
    for (int k = 0; k < K; ++k) mx = std::max(mx, ref[k]);
    for (int k = 0; k < K; ++k) {
      sum += lw[k];
      if (ref[k] >= mx * 1.000001 * std::numeric_limits<double>::epsilon()) CHECK(lw[k] > 0.0);
      if (ref[k] < mx * 0.999999 * std::numeric_limits<double>::epsilon()) CHECK(lw[k] == 0.0);
      moved = std::max(moved, std::abs(lw[k] - ref[k]));
    }
    CHECK(std::abs(sum - 1.0) <= 1e-15);
    CHECK(moved <= 16 * std::numeric_limits<double>::epsilon());
  }
}

namespace {

/// The same model in format version 1 (no attractor bounds in the header).
std::vector<std::uint8_t> as_version1(std::vector<std::uint8_t> b) {
  b.erase(b.begin() + std::ptrdiff_t(kModelHeaderSizeV1), b.begin() + std::ptrdiff_t(kModelHeaderSize));
  detail::put_u16(b.data() + 8, 1);
  detail::put_u32(b.data() + b.size() - 4, crc32(b.data(), b.size() - 4));
  return b;
}

/// A model file with the given attractor bounds (the factory's, rewritten).
std::vector<std::uint8_t> with_bounds(std::vector<std::uint8_t> b, double speed, double rate) {
  for (int a = 0; a < 2; ++a) {
    detail::put_f64(b.data() + 524 + 8 * a, speed);
    detail::put_f64(b.data() + 540 + 8 * a, rate);
  }
  detail::put_u32(b.data() + b.size() - 4, crc32(b.data(), b.size() - 4));
  return b;
}

using bipose_test::cast_input;

template <class S>
double step_angle(const Quat<S>& a, const Quat<S>& b) {
  return double(quat_angle(Quat<double>(a.template cast<double>()), Quat<double>(b.template cast<double>())));
}

/// A settled reproduction, then the object moved by less than the object
/// jump thresholds: the attractors jump, and the guard cuts each step to
/// exactly speed dt and rate dt, with eqs. (5), (7) from the limited
/// attractor; with a looser bound the reproduction catches up and is ok again.
template <class S, class R>
void forced_jump(R& rep, const std::vector<std::uint8_t>& bytes, double tol) {
  auto g = bipose_test::rng(431);
  REQUIRE(rep.load(bytes.data(), bytes.size(), ReproductionOrder::gmr_then_product) == Status::ok);
  const double speed = 1.0, rate = 1.0, dt = 1e-3;
  CHECK(double(rep.limits().max_attractor_speed[0]) == Approx(speed));
  CHECK(double(rep.limits().max_attractor_rate[1]) == Approx(rate));
  TickInput<double> ind = random_input(g, 1.0);
  TickOutput<S> prev, out;
  REQUIRE(rep.tick(cast_input<S>(ind), prev) == Status::ok);
  ind.object.p += Vec3<double>(0.03, -0.02, 0.01);
  ind.object.q = qmul(ind.object.q, qexp(Vec3<double>(0.04, 0.0, -0.03))).normalized();
  for (int n = 1; n <= 3; ++n) {
    ind.t = 1.0 + n * dt;
    const Status st = rep.tick(cast_input<S>(ind), out);
    REQUIRE(st == Status::attractor_limited);
    CHECK(out.status == Status::attractor_limited);
    const ArmOutput<S>* o[2] = {&out.left, &out.right};
    const ArmOutput<S>* p[2] = {&prev.left, &prev.right};
    const ArmMeasurement<double>* m[2] = {&ind.left, &ind.right};
    for (int a = 0; a < 2; ++a) {
      CHECK(double((o[a]->attractor_p - p[a]->attractor_p).norm()) == Approx(speed * dt).epsilon(tol));
      CHECK(step_angle(o[a]->attractor_q, p[a]->attractor_q) == Approx(rate * dt).epsilon(tol));
      const ArmGains<double> gains = a == 0 ? paper_gains_left<double>() : paper_gains_right<double>();
      const Vec3<double> e5 = position_command(gains, Vec3<double>(o[a]->attractor_p.template cast<double>()), m[a]->p,
                                               m[a]->v);
      CHECK((e5 - o[a]->acc_lin.template cast<double>()).norm() < 1e-3 * std::max(1.0, e5.norm()));
    }
    prev = out;
  }
  // A looser bound: the attractor catches up within a bounded number of ticks.
  for (int a = 0; a < 2; ++a) {
    rep.limits().max_attractor_speed[a] = S(10);
    rep.limits().max_attractor_rate[a] = S(20);
  }
  int limited = 0;
  Status st = Status::attractor_limited;
  for (int n = 4; n < 2000 && st == Status::attractor_limited; ++n, ++limited) {
    ind.t = 1.0 + n * dt;
    st = rep.tick(cast_input<S>(ind), out);
  }
  CHECK(outputs_valid(st));
  CHECK(limited > 1);
}

}  // namespace

TEST_CASE("attractor guard: a version-1 file loads with no guard and the outputs of a guard-free version-2 file",
          "[runtime][guard][model_file]") {
  auto g = bipose_test::rng(430);
  const auto v2 = bipose_test::make_model_file(g, FactoryOptions{});
  const auto v1 = as_version1(v2);
  ModelView view;
  REQUIRE(read_model<15, 16, 2>(v1.data(), v1.size(), view) == Status::ok);
  CHECK(view.info.version == 1);
  CHECK(view.info.max_attractor_speed[0] == 0.0);
  CHECK(view.info.max_attractor_rate[1] == 0.0);
  for (ReproductionOrder order : kOrders) {
    auto a = std::make_unique<Rep>(), b = std::make_unique<Rep>();
    // A guard set before load is replaced by the file's (none).
    a->limits().max_attractor_speed[0] = 1e-9;
    REQUIRE(a->load(v1.data(), v1.size(), order) == Status::ok);
    REQUIRE(b->load(v2.data(), v2.size(), order) == Status::ok);
    CHECK(a->limits().max_attractor_speed[0] == 0.0);
    for (int n = 0; n < 200; ++n) {
      const TickInput<double> in = random_input(g, 0.01 * n);
      TickOutput<double> oa, ob;
      const Status sa = a->tick(in, oa), sb = b->tick(in, ob);
      CHECK(sa == sb);
      CHECK(sa != Status::attractor_limited);
      CHECK(max_diff(oa, ob) == 0.0);
    }
  }
}

TEST_CASE("attractor guard: a forced jump is cut to exactly the bound (double, float)", "[runtime][guard]") {
  auto g = bipose_test::rng(432);
  const auto bytes = with_bounds(bipose_test::make_model_file(g, FactoryOptions{}), 1.0, 1.0);
  auto d = std::make_unique<Rep>();
  forced_jump<double>(*d, bytes, 1e-6);
  auto f = std::make_unique<RepF>();
  forced_jump<float>(*f, bytes, 1e-3);
}
