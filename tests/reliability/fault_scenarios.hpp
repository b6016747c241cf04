// Fault-injection scenarios through the control loop, shared by the
// kinematic-plant tests (test_fault_injection.cpp) and the Simbody ones
// (test_fault_injection_sim.cpp). Each scenario: the trained sweep model,
// warm-up, the fault at tick kFault, then recovery. Checked in every scenario:
//  - no command with a NaN/Inf acceleration is ever written (every tick);
//  - the tick of the fault already writes the safe command (within one tick):
//    state degraded/faulted, damping only (the runtime's -Kv v, -Kw w with the
//    last valid attractor held, or the loop's hold command -30 v, -30 w);
//  - the loop is back to running with status ok as soon as the inputs allow
//    (next tick; object jump: after the runtime's settle ticks; latched: after
//    ControlLoop::reset()).
#pragma once

#include <catch2/catch.hpp>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <vector>

#include "fault_rig.hpp"

namespace bipose_rel {

constexpr int kFault = 300;  // first faulty tick (0.3 s)

template <class P, class R = Runtime>
struct Session {
  using Facts = RuntimeFacts<R>;
  Rig<P, R> rig;
  std::vector<std::uint8_t> k10 = read_bytes(rel_data("sweep_k10p2.bpm"));
  std::vector<std::uint8_t> k6 = read_bytes(rel_data("sweep_k6p2.bpm"));
  std::vector<TickRecord> rec;

  /// place(l, r) puts the plant's end-effectors at the start attractors.
  Session(P& plant, const Pose<double>& object, const Pose<double>& l_guess, const Pose<double>& r_guess,
          const std::function<bool(const Pose<double>&, const Pose<double>&)>& place)
      : rig(plant, object) {
    REQUIRE(!k10.empty());
    REQUIRE(rig.rt->load(k10.data(), k10.size()) == Status::ok);
    Pose<double> l = l_guess, r = r_guess;
    REQUIRE(status_name(start_attractors(*rig.rt, object, l, r)) == std::string("ok"));
    REQUIRE(place(l, r));
    rig.loop.start();
  }
  ArmGains<double> gains(int a) const { return Facts::gains(*rig.rt, a); }
  int settle_ticks() { return Facts::settle_ticks(*rig.rt); }
  double range_end() const { return Facts::range_end(*rig.rt); }
  int model_K() const { return Facts::K(*rig.rt); }
  /// Runs ticks [rec.size(), until), calling before(i) ahead of each tick.
  void run(int until, const std::function<void(int)>& before = {}) {
    while (static_cast<int>(rec.size()) < until) {
      if (before) before(static_cast<int>(rec.size()));
      rec.push_back(rig.step());
    }
  }
  /// The runtime's safe output at tick i: held attractor of tick `held`, damping with the model's gains.
  void expect_runtime_safe(int i, int held, Status st) {
    INFO("tick " << i << " status " << status_name(rec[size_t(i)].status));
    CHECK(rec[size_t(i)].state == LoopState::degraded);
    CHECK(rec[size_t(i)].status == st);
    const TickRecord& r = rec[size_t(i)];
    CHECK(r.cmd.left.attractor_p == rec[size_t(held)].cmd.left.attractor_p);
    CHECK(r.cmd.right.attractor_q == rec[size_t(held)].cmd.right.attractor_q);
    CHECK(damping_only(r.cmd.left, r.meas[0], gains(0).kv, gains(0).kw, Facts::damping_tol));
    CHECK(damping_only(r.cmd.right, r.meas[1], gains(1).kv, gains(1).kw, Facts::damping_tol));
  }
  /// The loop's hold command at tick i (attractor = measured pose, -30 v, -30 w).
  void expect_hold(int i, LoopState state) {
    INFO("tick " << i);
    const TickRecord& r = rec[size_t(i)];
    CHECK(r.state == state);
    // -30 v, -30 w; a vector with a non-finite reading is replaced by 0 as a whole.
    const ArmOutput<double>* o[2] = {&r.cmd.left, &r.cmd.right};
    for (int a = 0; a < 2; ++a) {
      const ArmMeasurement<double>& m = r.meas[a];
      const Vec3<double> al = m.v.allFinite() ? Vec3<double>(-30.0 * m.v) : Vec3<double>::Zero();
      const Vec3<double> aw = m.w.allFinite() ? Vec3<double>(-30.0 * m.w) : Vec3<double>::Zero();
      CHECK((o[a]->acc_lin - al).norm() <= 1e-9 * (1 + al.norm()));
      CHECK((o[a]->acc_ang - aw).norm() <= 1e-9 * (1 + aw.norm()));
      if (m.p.allFinite()) CHECK(o[a]->attractor_p == m.p);
    }
  }
  void expect_ok(int i) {
    INFO("tick " << i << " status " << status_name(rec[size_t(i)].status));
    CHECK(rec[size_t(i)].state == LoopState::running);
    CHECK(rec[size_t(i)].status == Status::ok);
  }
  void expect_never_nan() {
    CHECK(rig.hal.nan_commands == 0);
    CHECK(rig.hal.writes == rec.size());
  }
  double max_track(int from, int to) const {
    double m = 0;
    for (int i = from; i < to; ++i) m = std::max(m, rec[size_t(i)].track_err);
    return m;
  }
};

template <class Sess>
void scenario_dropout(Sess& s) {
  s.run(kFault);
  s.run(kFault + 20, [&](int) { s.rig.hal.inject.dropout = true; });
  s.run(kFault + 100);
  for (int i = kFault; i < kFault + 20; ++i) s.expect_hold(i, LoopState::degraded);
  // Stale readings: the hold command uses the last good measurement.
  CHECK(s.rec[kFault + 5].meas[0].p == s.rec[kFault - 1].meas[0].p);
  s.expect_ok(kFault + 20);
  CHECK(s.rig.loop.stats().sensor_faults == 20);
  s.expect_never_nan();
}

template <class Sess>
void scenario_long_dropout_latches(Sess& s) {
  const std::uint32_t latch = 50;  // LoopConfig default
  s.run(kFault);
  s.run(kFault + 80, [&](int) { s.rig.hal.inject.dropout = true; });
  s.run(kFault + 100);
  for (int i = kFault; i < kFault + int(latch) - 1; ++i) s.expect_hold(i, LoopState::degraded);
  for (int i = kFault + int(latch) - 1; i < kFault + 100; ++i) s.expect_hold(i, LoopState::faulted);
  CHECK(s.rig.hal.faults[int(FaultKind::latched)] == 1);
  s.rig.loop.reset();
  s.run(kFault + 101);
  s.expect_ok(kFault + 100);
  s.expect_never_nan();
}

template <class Sess>
void scenario_nan(Sess& s) {
  s.run(kFault);
  s.run(kFault + 1, [&](int) {
    s.rig.hal.inject.nan = true;
    s.rig.hal.inject.nan_field = 0;
  });
  s.run(kFault + 100);
  s.run(kFault + 101, [&](int) {
    s.rig.hal.inject.nan = true;
    s.rig.hal.inject.nan_field = 1;
  });
  s.run(kFault + 200);
  s.run(kFault + 206, [&](int i) {
    s.rig.hal.inject.nan = true;
    s.rig.hal.inject.nan_field = i;
  });
  s.run(kFault + 300);
  s.expect_runtime_safe(kFault, kFault - 1, Status::non_finite_input);
  s.expect_ok(kFault + 1);
  s.expect_runtime_safe(kFault + 100, kFault + 99, Status::non_finite_input);
  s.expect_ok(kFault + 101);
  for (int i = kFault + 200; i < kFault + 206; ++i) s.expect_runtime_safe(i, kFault + 199, Status::non_finite_input);
  s.expect_ok(kFault + 206);
  s.expect_never_nan();
}

template <class Sess>
void scenario_overrun(Sess& s) {
  s.run(kFault);
  s.run(kFault + 1, [&](int) { s.rig.hal.inject.overrun = true; });
  s.run(kFault + 50);
  s.run(kFault + 53, [&](int) { s.rig.hal.inject.overrun = true; });
  s.run(kFault + 200);
  CHECK(s.rig.loop.stats().overruns == 4);
  CHECK(s.rig.hal.faults[int(FaultKind::overrun)] == 4);
  // An overrun is counted and reported; the command is still the valid one.
  for (int i : {kFault, kFault + 50, kFault + 51, kFault + 52}) s.expect_ok(i);
  CHECK(s.max_track(kFault, kFault + 200) < 0.05);
  // The model is driving: the attractors move along the sweep.
  const double moved = (s.rec[kFault + 199].cmd.left.attractor_p - s.rec[0].cmd.left.attractor_p).norm();
  INFO("left attractor moved " << moved << " m, max tracking error " << s.max_track(0, kFault + 200) << " m");
  CHECK(moved > 0.01);
  s.expect_never_nan();
}

template <class Sess>
void scenario_object_jump(Sess& s, double dx) {
  s.run(kFault);
  Pose<double> o = s.rig.hal.object();
  o.p += Vec3<double>(dx, 0.5 * dx, 0.0);
  o.q = qmul(qexp<double>(Vec3<double>(0, 0, 0.5 * 0.15)), o.q);
  s.rig.hal.set_object(o);
  const int settle = s.settle_ticks();
  s.run(kFault + 1000);
  for (int i = kFault; i < kFault + settle; ++i) s.expect_runtime_safe(i, kFault - 1, Status::object_frame_jump);
  s.expect_ok(kFault + settle);
  for (int i = kFault + settle; i < kFault + 1000; ++i)
    if (s.rec[size_t(i)].status != Status::ok) FAIL("tick " << i << " " << status_name(s.rec[size_t(i)].status));
  s.expect_never_nan();
}

template <class Sess>
void scenario_object_missing(Sess& s) {
  s.run(kFault);
  s.run(kFault + 30, [&](int) { s.rig.hal.inject.object_missing = true; });
  s.run(kFault + 60);
  for (int i = kFault; i < kFault + 60; ++i) s.expect_ok(i);  // the last object frame is reused
  CHECK(s.rig.loop.stats().object_faults == 30);
  s.expect_never_nan();
}

/// Model swaps at run time. A valid swap: the next tick runs the new model. A
/// refused swap (corrupt file): the previous model keeps running. No model at
/// all (a refused load()): the loop's damping-only hold command at once
/// (finding R4: the arms used to coast until the latch).
template <class Sess>
void scenario_model_swap(Sess& s) {
  s.run(kFault);
  // A valid model swapped in between two ticks: the next tick runs it.
  REQUIRE(s.rig.rt->swap(s.k6.data(), s.k6.size()) == Status::ok);
  REQUIRE(s.model_K() == 6);
  s.run(kFault + 200);
  for (int i = kFault; i < kFault + 200; ++i) s.expect_ok(i);
  // A corrupt model (one flipped bit) swapped in: refused with the reader's
  // status, the K = 6 model and its reproduction keep running.
  std::vector<std::uint8_t> bad = s.k10;
  bad[bad.size() / 2] ^= 0x10;
  CHECK(s.rig.rt->swap(bad.data(), bad.size()) == Status::crc_mismatch);
  CHECK(s.rig.rt->loaded());
  CHECK(s.model_K() == 6);
  s.run(kFault + 300);
  for (int i = kFault + 200; i < kFault + 300; ++i) s.expect_ok(i);
  // The attractor keeps moving on the K = 6 model (not restarted, not frozen).
  CHECK((s.rec[kFault + 299].cmd.left.attractor_p - s.rec[kFault + 200].cmd.left.attractor_p).norm() > 1e-3);
  // load() of the corrupt file (a new reproduction) leaves no model: damping at once.
  CHECK(s.rig.rt->load(bad.data(), bad.size()) == Status::crc_mismatch);
  CHECK(!s.rig.rt->loaded());
  s.run(kFault + 400);
  const int b = kFault + 300;
  for (int i = b; i < b + 49; ++i) {
    CHECK(s.rec[size_t(i)].status == Status::no_model);
    s.expect_hold(i, LoopState::degraded);
  }
  for (int i = b + 49; i < b + 100; ++i) s.expect_hold(i, LoopState::faulted);
  // The valid model back, the latch cleared: running again at the next tick.
  REQUIRE(s.rig.rt->swap(s.k10.data(), s.k10.size()) == Status::ok);
  s.rig.loop.reset();
  s.run(kFault + 500);
  for (int i = kFault + 400; i < kFault + 500; ++i) s.expect_ok(i);
  s.expect_never_nan();
}

/// NaN readings while the loop is latched (faulted): the hold command's
/// attractor fields keep the last finite pose (finding R5: they carried the NaN).
template <class Sess>
void scenario_nan_while_latched(Sess& s, std::uint64_t& nan_attractors) {
  s.run(kFault);
  s.run(kFault + 60, [&](int) { s.rig.hal.inject.dropout = true; });
  REQUIRE(s.rig.loop.state() == LoopState::faulted);
  s.run(kFault + 70, [&](int i) {
    s.rig.hal.inject.nan = true;
    s.rig.hal.inject.nan_field = i;
  });
  for (int i = kFault + 60; i < kFault + 70; ++i) s.expect_hold(i, LoopState::faulted);
  nan_attractors = s.rig.hal.nan_attractors;
  s.rig.loop.reset();
  s.run(kFault + 80);
  s.expect_ok(kFault + 79);
  s.expect_never_nan();
}

template <class Sess>
void scenario_frozen(Sess& s, double& max_err_after) {
  s.run(kFault);
  s.run(kFault + 20, [&](int) { s.rig.hal.inject.frozen = true; });
  s.run(kFault + 500);
  // Not detectable by the loop (read_arms() succeeds): ok ticks on stale data.
  for (int i = kFault; i < kFault + 20; ++i) s.expect_ok(i);
  max_err_after = s.max_track(kFault + 300, kFault + 500);
  CHECK(max_err_after < 0.05);
  s.expect_never_nan();
}

/// The task takes longer than the demonstration: past the model's trained
/// time range the runtime regresses at the range's end (time_clamped, not a
/// fault): the loop keeps running with nothing held or latched, the attractors
/// stop at the demonstrated end pose and the arms come to rest on them.
/// Measured on the last `settle_s` seconds: attractor motion, arm speed and
/// tracking error must stay below `tol` (m, m/s).
template <class Sess>
void scenario_past_the_demonstration(Sess& s, double duration, double settle_s, double tol) {
  const double end = s.range_end();
  s.run(int(std::lround(duration * 1000.0)));
  REQUIRE(s.rec.back().t > end + settle_s);
  std::uint32_t clamped = 0, not_running = 0, wrong_status = 0;
  double att_move = 0, speed = 0, track = 0;
  const TickRecord& last = s.rec.back();
  for (const TickRecord& r : s.rec) {
    const bool past = r.t > end;
    clamped += past;
    not_running += r.state != LoopState::running;
    wrong_status += r.status != (past ? Status::time_clamped : Status::ok);
    if (r.t > last.t - settle_s) {
      att_move = std::max({att_move, (r.cmd.left.attractor_p - last.cmd.left.attractor_p).norm(),
                           (r.cmd.right.attractor_p - last.cmd.right.attractor_p).norm()});
      speed = std::max({speed, r.meas[0].v.norm(), r.meas[1].v.norm()});
      track = std::max(track, r.track_err);
    }
  }
  INFO("range end " << end << " s, ticks past it " << clamped << ", last " << settle_s << " s: attractor motion "
                    << att_move << " m, arm speed " << speed << " m/s, tracking " << track << " m");
  std::printf("past the demonstration (%.1f s, range end %.4f s): %u ticks time_clamped; last %.1f s: attractor "
              "motion %.3g m, arm speed %.3g m/s, tracking error %.3g m\n",
              duration, end, clamped, settle_s, att_move, speed, track);
  CHECK(clamped > 0);
  CHECK(not_running == 0);
  CHECK(wrong_status == 0);
  CHECK(s.rig.loop.stats().time_clamped == clamped);
  CHECK(s.rig.loop.stats().runtime_faults == 0);
  CHECK(s.rig.hal.faults[int(FaultKind::runtime_status)] == 0);
  CHECK(att_move < tol);
  CHECK(speed < tol);
  CHECK(track < tol);
  s.expect_never_nan();
}

}  // namespace bipose_rel
