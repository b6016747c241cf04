// The fixed-point runtime's contract (runtime/include/bipose/runtime/fixed/
// reproducer_q.hpp) against the double runtime's (runtime/reproducer.hpp):
// the same input sequence, faults included, through both; the statuses must
// be equal on every tick and the outputs (attractors, commands, safe outputs)
// agree within the fixed point's documented accuracy (docs/fixed-point.md).
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "bipose/runtime/fixed/reproducer_q.hpp"
#include "bipose/runtime/reproducer.hpp"
#include "bipose/testkit/alloc_counter.hpp"
#include "bipose/testkit/output_checks.hpp"
#include "bipose/testkit/replay_model.hpp"
#include "bipose/testkit/trace.hpp"

using namespace bipose;

namespace {
constexpr int KM = 16, PM = 2;
using DRep = Reproducer<double, KM, PM>;
using QRep = fx::ReproducerQ<KM, PM>;

// Accuracy of the fixed tick against double (docs/fixed-point.md: worst 0.018 mm,
// 0.0053 degree, 2.1e-2 m/s^2 with perturbed tracking), with margin.
constexpr double kPosTol = 1e-4;   // m
constexpr double kQuatTol = 1e-4;  // quaternion components (~0.01 degree)
constexpr double kAccTol = 0.05;   // m/s^2, rad/s^2

struct Diff {
  double p = 0, q = 0, acc = 0;
  int ticks = 0, status_mismatch = 0, faults = 0;
};

void compare(const TickOutput<double>& d, const TickOutput<double>& f, Diff& df) {
  const ArmOutput<double>* a[2] = {&d.left, &d.right};
  const ArmOutput<double>* b[2] = {&f.left, &f.right};
  for (int i = 0; i < 2; ++i) {
    df.p = std::fmax(df.p, (a[i]->attractor_p - b[i]->attractor_p).cwiseAbs().maxCoeff());
    df.q = std::fmax(df.q, (a[i]->attractor_q - b[i]->attractor_q).cwiseAbs().maxCoeff());
    df.acc = std::fmax(df.acc, (a[i]->acc_lin - b[i]->acc_lin).cwiseAbs().maxCoeff());
    df.acc = std::fmax(df.acc, (a[i]->acc_ang - b[i]->acc_ang).cwiseAbs().maxCoeff());
  }
}

using bipose_test::output_finite;

// The faults of the fault-injection scenarios, applied to a trace row.
enum class Fault { none, nan_p, inf_v, nan_q, non_unit, time_back, time_jump, object_jump };

TickInput<double> faulty(TickInput<double> in, Fault f, double t_offset) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  in.t += t_offset;
  switch (f) {
    case Fault::none: break;
    case Fault::nan_p: in.left.p[1] = nan; break;
    case Fault::inf_v: in.right.v[2] = std::numeric_limits<double>::infinity(); break;
    case Fault::nan_q: in.right.q.setConstant(nan); break;
    case Fault::non_unit: in.left.q *= 1.01; break;
    case Fault::time_back: in.t -= 0.05; break;
    case Fault::time_jump: in.t += 2.0; break;
    case Fault::object_jump: break;  // applied by the caller for a stretch of ticks
  }
  return in;
}

}  // namespace

TEST_CASE("fixed-point runtime: the double runtime's statuses and outputs on the trace, faults included",
          "[fixed_point][runtime][faults]") {
  auto d = std::make_unique<DRep>();
  auto q = std::make_unique<QRep>();
  REQUIRE(d->load(bipose_replay_model, bipose_replay_model_size, ReproductionOrder::gmr_then_product) == Status::ok);
  REQUIRE(q->load(bipose_replay_model, bipose_replay_model_size) == Status::ok);
  const Fault sched[] = {Fault::nan_p, Fault::inf_v,     Fault::nan_q,      Fault::non_unit,
                         Fault::time_back, Fault::time_jump, Fault::object_jump};
  Diff df;
  std::vector<int> seen(64, 0);
  const int n = bipose_target::kTraceRows;
  for (int i = 0; i < n; ++i) {
    // A fault every 20 ticks from tick 20 (one tick each; the object jump
    // lasts 15 ticks: the settle time runs out and the new frame is accepted).
    Fault f = Fault::none;
    if (i >= 20 && i % 20 == 0) f = sched[(i / 20 - 1) % 7];
    TickInput<double> in = faulty(bipose_target::trace_input<double>(i), f, 0.0);
    const bool jumped = (i / 20 - 1) % 7 == 6 && i % 20 < 15 && i >= 20;
    if (jumped) in.object.p[0] += 0.1;
    TickOutput<double> od, oq;
    const Status sd = d->tick(in, od);
    const Status sq = q->tick(in, oq);
    ++df.ticks;
    if (sd != sq) {
      ++df.status_mismatch;
      INFO("tick " << i << ": double " << status_name(sd) << ", fixed " << status_name(sq));
      CHECK(sd == sq);
    }
    if (!outputs_valid(sd)) ++df.faults;
    seen[std::size_t(sq)] = 1;
    CHECK(output_finite(oq));
    compare(od, oq, df);
  }
  std::printf("fixed_point reproducer vs double over the trace with faults: %d ticks, %d faulty, %d status "
              "mismatches, worst |dp| %.2e m, |dq| %.2e, |dacc| %.2e\n",
              df.ticks, df.faults, df.status_mismatch, df.p, df.q, df.acc);
  CHECK(df.status_mismatch == 0);
  CHECK(df.p < kPosTol);
  CHECK(df.q < kQuatTol);
  CHECK(df.acc < kAccTol);
  // Every fault class was reached.
  const Status classes[] = {Status::ok, Status::non_finite_input, Status::non_unit_quaternion, Status::time_backwards,
                            Status::time_jump, Status::object_frame_jump};
  for (Status s : classes) {
    INFO(status_name(s));
    CHECK(seen[std::size_t(s)] == 1);
  }
}

TEST_CASE("fixed-point runtime: no model, refused files and swaps", "[fixed_point][runtime][faults]") {
  auto q = std::make_unique<QRep>();
  TickInput<double> in = bipose_target::trace_input<double>(0);
  in.left.v = Vec3<double>(0.1, 0.2, 0.3);
  TickOutput<double> o;
  CHECK(q->tick(in, o) == Status::no_model);
  CHECK(o.left.acc_lin.isZero());  // no gains: the loop's hold command damps
  CHECK(q->load(bipose_replay_model, bipose_replay_model_size, ReproductionOrder::product_then_gmr) ==
        Status::unsupported_order);
  CHECK(!q->loaded());
  std::vector<std::uint8_t> bad(bipose_replay_model, bipose_replay_model + bipose_replay_model_size);
  bad[bad.size() / 2] ^= 0x40;
  CHECK(q->load(bad.data(), bad.size()) == Status::crc_mismatch);
  CHECK(!q->loaded());
  REQUIRE(q->load(bipose_replay_model, bipose_replay_model_size) == Status::ok);
  REQUIRE(outputs_valid(q->tick(in, o)));
  const TickOutput<double> before = o;
  // A refused swap leaves the reproduction running (same time base, held attractor).
  CHECK(q->swap(bad.data(), bad.size()) == Status::crc_mismatch);
  CHECK(q->swap(bipose_replay_model, bipose_replay_model_size, ReproductionOrder::product_then_gmr) ==
        Status::unsupported_order);
  CHECK(q->loaded());
  TickInput<double> back = in;
  back.t -= 0.01;
  CHECK(q->tick(back, o) == Status::time_backwards);  // the time base survived the refused swaps
  CHECK(o.left.attractor_p == before.left.attractor_p);
  // An accepted swap starts a new reproduction.
  CHECK(q->swap(bipose_replay_model, bipose_replay_model_size) == Status::ok);
  CHECK(outputs_valid(q->tick(back, o)));
}

TEST_CASE("fixed-point runtime: values outside the Q ranges are non_finite_input with a safe output",
          "[fixed_point][runtime][faults]") {
  auto q = std::make_unique<QRep>();
  REQUIRE(q->load(bipose_replay_model, bipose_replay_model_size) == Status::ok);
  TickInput<double> in = bipose_target::trace_input<double>(0);
  TickOutput<double> o;
  REQUIRE(outputs_valid(q->tick(in, o)));
  const TickOutput<double> ok = o;
  const double big[] = {40.0, -1e9, 1e300};
  for (double b : big) {
    TickInput<double> x = bipose_target::trace_input<double>(1);
    x.right.p[2] = b;
    CHECK(q->tick(x, o) == Status::non_finite_input);
    CHECK(o.right.attractor_p == ok.right.attractor_p);  // held
    x = bipose_target::trace_input<double>(1);
    x.left.v[0] = b * 1e3;  // |v| >= 32768 m/s
    CHECK(q->tick(x, o) == Status::non_finite_input);
    CHECK(output_finite(o));
    CHECK(std::fabs(o.left.acc_lin[0]) < 1e3);  // the unrepresentable rate damps as 0, not saturated
  }
}

TEST_CASE("fixed-point runtime: random garbage inputs give finite, unsaturated outputs and tick statuses",
          "[fixed_point][runtime][faults][property]") {
  auto q = std::make_unique<QRep>();
  REQUIRE(q->load(bipose_replay_model, bipose_replay_model_size) == Status::ok);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-1, 1);
  std::uniform_int_distribution<int> pick(0, 9);
  const double specials[] = {std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::infinity(), 1e30,
                             -1e30, 0.0, 31.99, 32.0};
  int valid = 0;
  for (int n = 0; n < 20000; ++n) {
    TickInput<double> in = bipose_target::trace_input<double>(n % bipose_target::kTraceRows);
    double* fields[] = {&in.t, &in.left.p[0], &in.left.q[1], &in.left.v[2], &in.right.w[0], &in.right.q[0],
                        &in.object.p[1], &in.object.q[3]};
    const int k = pick(rng);
    if (k < 8) *fields[k] = pick(rng) < 5 ? specials[std::size_t(pick(rng)) % 7] : *fields[k] + 10 * u(rng);
    if (pick(rng) == 0) q->reset();
    TickOutput<double> o;
    const Status st = q->tick(in, o);
    INFO("input " << n << " status " << status_name(st));
    REQUIRE(is_tick_status(st));
    REQUIRE(output_finite(o));
    const ArmOutput<double>* a[2] = {&o.left, &o.right};
    for (const ArmOutput<double>* x : a) {
      CHECK(x->acc_lin.cwiseAbs().maxCoeff() < 32767.0);
      CHECK(x->acc_ang.cwiseAbs().maxCoeff() < 32767.0);
      if (outputs_valid(st)) CHECK(std::fabs(x->attractor_q.norm() - 1) < 1e-6);
    }
    valid += outputs_valid(st) ? 1 : 0;
  }
  CHECK(valid > 1000);
}

TEST_CASE("fixed-point runtime: q and -q inputs give bit-identical outputs", "[fixed_point][runtime][signs]") {
  auto a = std::make_unique<QRep>();
  auto b = std::make_unique<QRep>();
  REQUIRE(a->load(bipose_replay_model, bipose_replay_model_size) == Status::ok);
  REQUIRE(b->load(bipose_replay_model, bipose_replay_model_size) == Status::ok);
  for (int i = 0; i < bipose_target::kTraceRows; ++i) {
    const TickInput<double> in = bipose_target::trace_input<double>(i);
    TickInput<double> neg = in;
    if (i % 2) neg.left.q = -neg.left.q;
    if (i % 3) neg.right.q = -neg.right.q;
    if (i % 5) neg.object.q = -neg.object.q;
    TickOutput<double> oa, ob;
    REQUIRE(outputs_valid(a->tick(in, oa)));
    REQUIRE(outputs_valid(b->tick(neg, ob)));
    INFO("tick " << i);
    CHECK(oa.left.attractor_p == ob.left.attractor_p);
    CHECK(oa.right.attractor_q == ob.right.attractor_q);
    CHECK(oa.left.acc_ang == ob.left.acc_ang);
    CHECK(oa.right.acc_lin == ob.right.acc_lin);
  }
}

TEST_CASE("fixed-point runtime: a rigid motion of the whole scene moves attractors and commands with it",
          "[fixed_point][runtime][equivariance]") {
  // Both arms, their rates and the object moved by one rigid motion g = (R, d):
  // the task frames move with the scene, so the attractors must move by g and
  // the commanded accelerations turn by R. The frame-local arithmetic is the
  // same on both sides, so only the rounding of the inputs and of A differs:
  // measured 3.4e-8 m, 3.2e-8, 8.6e-4 m/s^2 (the Q16 rates and commands).
  auto a = std::make_unique<QRep>();
  auto b = std::make_unique<QRep>();
  REQUIRE(a->load(bipose_replay_model, bipose_replay_model_size) == Status::ok);
  REQUIRE(b->load(bipose_replay_model, bipose_replay_model_size) == Status::ok);
  const Quat<double> gq = qmul(Quat<double>(std::cos(0.35), 0, 0, std::sin(0.35)),
                               Quat<double>(std::cos(0.1), std::sin(0.1), 0, 0)).normalized();
  const Mat3<double> R = quat_to_rotation(gq);
  const Vec3<double> d(-0.4, 0.25, 0.1);
  auto move_arm = [&](ArmMeasurement<double>& m) {
    m.p = R * m.p + d;
    m.q = qmul(gq, m.q);
    m.v = R * m.v;
    m.w = R * m.w;
  };
  double dp = 0, dq = 0, dacc = 0;
  for (int i = 0; i < bipose_target::kTraceRows; ++i) {
    const TickInput<double> in = bipose_target::trace_input<double>(i);
    TickInput<double> moved = in;
    move_arm(moved.left);
    move_arm(moved.right);
    moved.object.p = R * in.object.p + d;
    moved.object.q = qmul(gq, in.object.q);
    TickOutput<double> oa, ob;
    REQUIRE(outputs_valid(a->tick(in, oa)));
    REQUIRE(outputs_valid(b->tick(moved, ob)));
    const ArmOutput<double>* x[2] = {&oa.left, &oa.right};
    const ArmOutput<double>* y[2] = {&ob.left, &ob.right};
    for (int k = 0; k < 2; ++k) {
      dp = std::fmax(dp, (R * x[k]->attractor_p + d - y[k]->attractor_p).norm());
      const Quat<double> qx = qmul(gq, x[k]->attractor_q);
      dq = std::fmax(dq, std::fmin((qx - y[k]->attractor_q).norm(), (qx + y[k]->attractor_q).norm()));
      dacc = std::fmax(dacc, (R * x[k]->acc_lin - y[k]->acc_lin).norm());
      dacc = std::fmax(dacc, (R * x[k]->acc_ang - y[k]->acc_ang).norm());
    }
  }
  std::printf("fixed_point reproducer under a rigid motion of the scene: worst |g att - att(g scene)| %.2e m, "
              "quaternion %.2e, commands %.2e\n", dp, dq, dacc);
  CHECK(dp < 1e-6);
  CHECK(dq < 1e-6);
  CHECK(dacc < 1e-2);
}

TEST_CASE("fixed-point runtime: load and ticks allocate nothing", "[fixed_point][runtime][alloc]") {
  auto q = std::make_unique<QRep>();
  bipose_test::AllocationScope scope;
  REQUIRE(q->load(bipose_replay_model, bipose_replay_model_size) == Status::ok);
  for (int i = 0; i < bipose_target::kTraceRows; ++i) {
    TickOutput<double> o;
    REQUIRE(outputs_valid(q->tick(bipose_target::trace_input<double>(i), o)));
  }
  CHECK(scope.count() == 0);
}

TEST_CASE("fixed-point runtime: the attractor guard cuts a jump to the bound, as the double runtime does",
          "[fixed_point][runtime][guard]") {
  auto d = std::make_unique<DRep>();
  auto q = std::make_unique<QRep>();
  REQUIRE(d->load(bipose_replay_model, bipose_replay_model_size, ReproductionOrder::gmr_then_product) == Status::ok);
  REQUIRE(q->load(bipose_replay_model, bipose_replay_model_size) == Status::ok);
  FaultLimits<double> lim;
  for (int a = 0; a < 2; ++a) {
    lim.max_attractor_speed[a] = 0.5;
    lim.max_attractor_rate[a] = 1.0;
  }
  d->limits() = lim;
  q->set_limits(lim);
  TickOutput<double> pd, pq;
  int limited = 0;
  double prev_t = 0;
  for (int i = 0; i < 80; ++i) {
    TickInput<double> in = bipose_target::trace_input<double>(i);
    if (i >= 40) {  // the object moved by less than the object-jump thresholds
      in.object.p += Vec3<double>(0.03, -0.02, 0.0);
      in.object.q = qmul(in.object.q, qexp(Vec3<double>(0.0, 0.0, 0.045))).normalized();
    }
    TickOutput<double> od, oq;
    const Status sd = d->tick(in, od), sq = q->tick(in, oq);
    INFO("tick " << i);
    REQUIRE(sd == sq);
    if (sq == Status::attractor_limited) {
      ++limited;
      const double dt = in.t - prev_t;
      const ArmOutput<double>* o[2] = {&oq.left, &oq.right};
      const ArmOutput<double>* p[2] = {&pq.left, &pq.right};
      // t is Q16 in the fixed tick: dt within 2^-15 s of the double dt.
      const double tq = 1.0 / 32768;
      bool at_bound = false;  // the limited quantity is at its bound
      for (int a = 0; a < 2; ++a) {
        const double dp = (o[a]->attractor_p - p[a]->attractor_p).norm();
        const double da = quat_angle(o[a]->attractor_q, p[a]->attractor_q);
        CHECK(dp <= 0.5 * (dt + tq) + 1e-6);
        CHECK(da <= 1.0 * (dt + tq) + 1e-5);
        at_bound = at_bound || dp >= 0.5 * (dt - tq) - 1e-6 || da >= 1.0 * (dt - tq) - 1e-5;
      }
      CHECK(at_bound);
      Diff df;
      compare(od, oq, df);
      CHECK(df.p < kPosTol);
      CHECK(df.q < kQuatTol);
      CHECK(df.acc < kAccTol);
    }
    if (outputs_valid(sq) || sq == Status::attractor_limited) {
      prev_t = in.t;
      pd = od;
      pq = oq;
    }
  }
  CHECK(limited > 0);
}
