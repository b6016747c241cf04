// Regression tests of the runtime / control-loop findings of the reliability
// work (docs/reliability.md, "Findings"). Tests of findings not fixed yet are
// tagged [!mayfail]: they run and report in CI and pass once fixed (then drop
// the tag).
#include <catch2/catch.hpp>
#include <cmath>
#include <limits>
#include <memory>

#include "bipose/runtime/evaluate.hpp"

#include "fault_scenarios.hpp"
#include "property.hpp"
#include "reliability_support.hpp"

using namespace bipose;
using namespace bipose_rel;

namespace {

using Rep = Reproducer<double, 10, 2>;

TickInput<double> nominal_input(double t) {
  TickInput<double> in;
  in.t = t;
  in.left.p = Vec3<double>(0.45, 0.15, 0.45);
  in.left.q = Quat<double>(0, 1, 0, 0);
  in.right.p = Vec3<double>(0.45, -0.15, 0.65);
  in.right.q = Quat<double>(0, 1, 0, 0);
  in.object = Pose<double>{Vec3<double>(0.76, 0, 0), Quat<double>(1, 0, 0, 0)};
  return in;
}

std::unique_ptr<Rep> trained(ReproductionOrder order = ReproductionOrder::product_then_gmr) {
  auto rep = std::make_unique<Rep>();
  const auto bytes = read_bytes(rel_data("sweep_k10p2.bpm"));
  REQUIRE(rep->load(bytes.data(), bytes.size(), order) == Status::ok);
  return rep;
}

}  // namespace

// R2 (found by the runtime property test): a finite but absurd measured
// position (|p| ~ 1e154 and above) gives status ok with an all-zero attractor
// quaternion: runtime/include/bipose/runtime/evaluate.hpp,
// normalise_quaternion_blocks, computes |q| = sqrt(sum q_i^2), which overflows
// to inf for components above ~1e154, and divides the block by inf; tick()
// (reproducer.hpp) only checks that the outputs are finite. Expected: a
// non-ok status (numerical_failure, or an input range check) and the safe output.
TEST_CASE("R2: ok ticks always have unit attractor quaternions, even for absurd positions",
          "[reliability][regression]") {
  for (ReproductionOrder order : {ReproductionOrder::product_then_gmr, ReproductionOrder::gmr_then_product})
    for (double mag : {1e100, 1e160, 1e200, 1e250, 1e300}) {
      auto rep = trained(order);
      TickInput<double> in = nominal_input(0.5);
      in.left.p[2] = -mag;
      TickOutput<double> out;
      const Status st = rep->tick(in, out);
      INFO("order " << order_name(order) << " |left p| " << mag << " status " << status_name(st) << " |left attractor q| "
                    << out.left.attractor_q.norm() << " |right attractor q| " << out.right.attractor_q.norm());
      CHECK(output_finite(out));
      if (st == Status::ok) {
        CHECK(std::fabs(out.left.attractor_q.norm() - 1.0) < 1e-9);
        CHECK(std::fabs(out.right.attractor_q.norm() - 1.0) < 1e-9);
      }
    }
}

// R3 (found by the runtime property test): one finite timestamp far ahead (a
// clock glitch, e.g. t = 1e9 s once) becomes the runtime's time base for good
// (reproducer.hpp: ws.last_t is committed before the tick succeeds, and no
// forward bound exists), so every later tick with the true time is refused
// with time_backwards until reset(); through the control loop that latches
// the loop 50 ticks later. Expected: the glitch tick faults, the next valid
// tick recovers.
TEST_CASE("R3: a single forward clock glitch does not lock the runtime in time_backwards",
          "[reliability][regression]") {
  auto rep = trained();
  TickOutput<double> out;
  for (int i = 0; i < 10; ++i) REQUIRE(rep->tick(nominal_input(0.1 + 1e-3 * i), out) == Status::ok);
  rep->tick(nominal_input(1e9), out);  // the glitch: whatever status it gets
  Status after = Status::ok;
  for (int i = 0; i < 100; ++i) after = rep->tick(nominal_input(0.111 + 1e-3 * i), out);
  INFO("status 100 ticks after the glitch: " << status_name(after));
  CHECK(after == Status::ok);
}

// R6 (edge of validity, found while writing the q/-q property): an input
// quaternion exactly orthogonal to the model's hemisphere reference
// (q . ref == 0, i.e. 180 degrees away from it) is not sign-invariant:
// core/include/bipose/core/quaternion.hpp align_hemisphere keeps q when
// q . ref == 0 and keeps -q as well ((-q) . ref == -0, not < 0), so q and -q
// enter the product with opposite quaternion blocks. Expected: a tie-break
// that picks the same representative for q and -q (e.g. the sign of the first
// non-zero component, as train/ does for the references).
TEST_CASE("R6: q/-q invariance holds for quaternions exactly orthogonal to the hemisphere reference",
          "[reliability][regression]") {
  double worst = 0;
  for (ReproductionOrder order : {ReproductionOrder::product_then_gmr, ReproductionOrder::gmr_then_product})
    for (int which = 0; which < 3; ++which) {
      auto a = trained(order), b = trained(order);
      const Quat<double> r = a->model().quat_ref[which];
      // o = (-x, w, -z, y) is orthogonal to r = (w, x, y, z), exactly in floating point.
      const Quat<double> o(-r[1], r[0], -r[3], r[2]);
      REQUIRE(o.dot(r) == 0.0);
      TickInput<double> in = nominal_input(0.5);
      Quat<double>& q = which == 0 ? in.left.q : which == 1 ? in.right.q : in.object.q;
      q = o;
      TickInput<double> flipped = in;
      Quat<double>& qf = which == 0 ? flipped.left.q : which == 1 ? flipped.right.q : flipped.object.q;
      qf = -qf;
      TickOutput<double> oa, ob;
      const Status sa = a->tick(in, oa), sb = b->tick(flipped, ob);
      CHECK(sa == sb);
      if (sa == Status::ok && sb == Status::ok) worst = std::max(worst, scaled_diff(oa, ob));
    }
  INFO("worst scaled output difference between q and -q: " << worst);
  CHECK(worst <= 1e-12);
}

// R4 (found by fault injection): with no model loaded (e.g. a refused model
// swap) the runtime's safe output has zero accelerations (reproducer.hpp,
// safe_output: no gains without a model), so the arms coasted at their current
// velocity until the control loop latched, max_consecutive_faults (50) ticks
// later. Fixed: Reproducer::swap() validates the new file before overwriting
// the running model (a refused swap keeps the previous model running and
// returns the reader's status), and the loop sends its damping-only hold
// command at once whenever the runtime reports no_model.
TEST_CASE("R4: after a refused model swap the loop damps at once", "[reliability][regression]") {
  KinematicPlant plant;
  const Pose<double> obj{Vec3<double>(0.76, 0, 0), Quat<double>(1, 0, 0, 0)};
  Session<KinematicPlant> s(plant, obj, Pose<double>{Vec3<double>(0.45, 0.15, 0.45), Quat<double>(0, 1, 0, 0)},
                            Pose<double>{Vec3<double>(0.45, -0.15, 0.65), Quat<double>(0, 1, 0, 0)},
                            [&](const Pose<double>& l, const Pose<double>& r) {
                              plant.place(l, r);
                              return true;
                            });
  s.run(kFault);
  std::vector<std::uint8_t> bad = s.k10;
  bad[100] ^= 1;
  SECTION("a refused swap keeps the previous model running") {
    // A twin loop that never sees the swap gives the reference commands.
    KinematicPlant plant2;
    Session<KinematicPlant> twin(plant2, obj, Pose<double>{Vec3<double>(0.45, 0.15, 0.45), Quat<double>(0, 1, 0, 0)},
                                 Pose<double>{Vec3<double>(0.45, -0.15, 0.65), Quat<double>(0, 1, 0, 0)},
                                 [&](const Pose<double>& l, const Pose<double>& r) {
                                   plant2.place(l, r);
                                   return true;
                                 });
    twin.run(kFault);
    CHECK(s.rig.rt->swap(bad.data(), bad.size()) == Status::crc_mismatch);
    CHECK(s.rig.rt->swap(bad.data(), 10) == Status::size_mismatch);
    REQUIRE(s.rig.rt->loaded());
    s.run(kFault + 100);
    twin.run(kFault + 100);
    for (int i = kFault; i < kFault + 100; ++i) {
      INFO("tick " << i);
      s.expect_ok(i);
      CHECK(s.rec[size_t(i)].cmd.left.acc_lin == twin.rec[size_t(i)].cmd.left.acc_lin);
      CHECK(s.rec[size_t(i)].cmd.right.attractor_q == twin.rec[size_t(i)].cmd.right.attractor_q);
    }
  }
  SECTION("no model at all: damping-only at the first tick") {
    CHECK(s.rig.rt->load(bad.data(), bad.size()) == Status::crc_mismatch);
    REQUIRE(!s.rig.rt->loaded());
    s.run(kFault + 1);
    const TickRecord& r = s.rec.back();
    INFO("speed " << r.meas[0].v.norm() << " m/s, commanded " << r.cmd.left.acc_lin.transpose());
    REQUIRE(r.meas[0].v.norm() > 1e-3);  // moving: coasting would be visible
    CHECK(r.status == Status::no_model);
    CHECK(r.cmd.left.acc_lin.dot(r.meas[0].v) < 0);  // opposes the motion
    CHECK(r.cmd.right.acc_lin.dot(r.meas[1].v) < 0);
    s.expect_hold(kFault, LoopState::degraded);
  }
}

// R5 (found by fault injection): while the loop is latched (faulted), its hold
// command copied the measured pose into the attractor fields, NaN included
// (control_loop.hpp hold_command zeroed non-finite accelerations, not the
// attractors), so the HAL received NaN attractors. Fixed: a non-finite
// measured p or q keeps the previous command's (finite) attractor.
TEST_CASE("R5: a latched loop writes no NaN anywhere in the command", "[reliability][regression]") {
  KinematicPlant plant;
  const Pose<double> obj{Vec3<double>(0.76, 0, 0), Quat<double>(1, 0, 0, 0)};
  Session<KinematicPlant> s(plant, obj, Pose<double>{Vec3<double>(0.45, 0.15, 0.45), Quat<double>(0, 1, 0, 0)},
                            Pose<double>{Vec3<double>(0.45, -0.15, 0.65), Quat<double>(0, 1, 0, 0)},
                            [&](const Pose<double>& l, const Pose<double>& r) {
                              plant.place(l, r);
                              return true;
                            });
  std::uint64_t nan_att = 0;
  scenario_nan_while_latched(s, nan_att);
  CHECK(nan_att == 0);
  // The latched window really had NaN in measured p and q (the case of R5).
  int nan_pose_reads = 0;
  for (int i = kFault + 60; i < kFault + 70; ++i)
    for (const auto& m : s.rec[size_t(i)].meas) nan_pose_reads += !m.p.allFinite() || !m.q.allFinite();
  CHECK(nan_pose_reads >= 4);
}

// R7 (found by fuzz_model_file after ~35k executions of a 600 s run): a model
// file that passes every reader check (CRC, sizes, finite values, SPD, priors)
// but has a huge finite time mean (mu_t = 8.7e207; data/r7_huge_time_mean.bpm,
// generic D = 2, K = 1, P = 1) makes the generic evaluate() return ok with a NaN
// output (product_then_gmr): (t - mu_t)^2 overflows, every log-weight is -inf,
// and normalise_log_weights (core/include/bipose/core/mixture.hpp)
// computes exp(-inf - -inf) = NaN; neither evaluate() nor regress_bimanual()
// checks its outputs before returning ok (tick() does, for bimanual models).
// Expected: numerical_failure.
TEST_CASE("R7: evaluate() never returns ok with a non-finite output", "[reliability][regression]") {
  const auto bytes = read_bytes(rel_data("r7_huge_time_mean.bpm"));
  REQUIRE(bytes.size() == 616);
  for (ReproductionOrder order : {ReproductionOrder::product_then_gmr, ReproductionOrder::gmr_then_product}) {
    auto m = std::make_unique<Model<double, 16, 8, 4>>();
    auto ws = std::make_unique<GenericWorkspace<double, 16, 8, 4>>();
    // A reader that refuses the file (its mean is out of range) is safe too.
    if (m->load(bytes.data(), bytes.size(), order) != Status::ok) continue;
    TaskFrame<double, 16> fr[4];
    for (auto& f : fr) {
      f.A = MatN<double, 16>::Identity(2, 2);
      f.b = VecN<double, 16>::Zero(2);
    }
    double out[16] = {};
    const Status st = evaluate(*m, *ws, fr, 0.25, out);
    INFO("order " << order_name(order) << " status " << status_name(st) << " out " << out[0]);
    CHECK((st != Status::ok || std::isfinite(out[0])));
  }
}
