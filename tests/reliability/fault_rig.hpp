// Fault-injection rig of the reliability tests: the real control
// loop (port/control_loop.hpp) and runtime, a plant behind a HAL that injects
// faults on schedule, and a per-tick record of what the loop commanded.
//
// Plants: KinematicPlant (the ideal unit-mass system the impedance controller
// realises, eqs. 5 and 7 integrated exactly per tick: fast, deterministic) and,
// in test_fault_injection_sim.cpp, the Simbody plant of sim/.
//
// Faults: dropout (read_arms() fails: the loop reuses the last reading),
// frozen (read_arms() succeeds with the same stale values), NaN readings,
// overrun (the tick's compute exceeds the cycle budget and its command reaches
// the plant one period late), object-frame jump, object missing.
#pragma once

#include <cmath>
#include <cstdint>
#include <fstream>
#include <iterator>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "bipose/port/control_loop.hpp"
#include "bipose/runtime/fixed/reproducer_q.hpp"
#include "bipose/runtime/reproducer.hpp"
#include "bipose/runtime/start_pose.hpp"
#include "kinematic_plant.hpp"

namespace bipose_rel {

using namespace bipose;
using bipose::port::ControlLoop;
using bipose::port::FaultEvent;
using bipose::port::FaultKind;
using bipose::port::LoopState;
using bipose::start_attractors;

inline std::vector<std::uint8_t> read_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::vector<std::uint8_t>((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

inline std::string rel_data(const char* name) { return std::string(BIPOSE_REL_DATA_DIR) + "/" + name; }

using bipose_test::KinematicPlant;  // tests/support/kinematic_plant.hpp

/// Faults to inject in the coming tick (set before ControlLoop::tick()).
struct Inject {
  bool dropout = false;       // read_arms() returns false
  bool frozen = false;        // read_arms() returns the previous values
  bool nan = false;           // one NaN in the readings
  bool overrun = false;       // compute 5 periods long, command one period late
  bool object_missing = false;
  int nan_field = 0;
};

/// A HAL over a plant P (measure / command / time) with fault injection.
template <class P>
class FaultyHal {
 public:
  using Scalar = double;
  FaultyHal(P& plant, const Pose<double>& object) : plant_(plant), object_(object) {}

  double now() noexcept { return plant_.time(); }
  bool read_arms(ArmMeasurement<double>& l, ArmMeasurement<double>& r) noexcept {
    ++reads;
    if (inject.dropout) {
      l.p.setConstant(std::numeric_limits<double>::quiet_NaN());  // a failed read leaves garbage behind
      r.q.setConstant(std::numeric_limits<double>::quiet_NaN());
      return false;
    }
    if (!inject.frozen) {
      last_[0] = plant_.measure(0);
      last_[1] = plant_.measure(1);
    }
    l = last_[0];
    r = last_[1];
    if (inject.nan) {
      const double nan = std::numeric_limits<double>::quiet_NaN();
      switch (inject.nan_field % 6) {
        case 0: l.p[0] = nan; break;
        case 1: r.q[2] = nan; break;
        case 2: l.v[1] = std::numeric_limits<double>::infinity(); break;
        case 3: r.w[0] = -std::numeric_limits<double>::infinity(); break;
        case 4: l.q.setConstant(nan); break;
        default: r.p.setConstant(nan); break;
      }
    }
    returned_[0] = l;
    returned_[1] = r;
    return true;
  }
  bool read_object(Pose<double>& o) noexcept {
    if (inject.object_missing) return false;
    o = object_;
    return true;
  }
  void write_command(const TickOutput<double>& c) noexcept {
    ++writes;
    last_cmd = c;
    const ArmOutput<double>* a[2] = {&c.left, &c.right};
    for (const ArmOutput<double>* x : a) {
      if (!x->acc_lin.allFinite() || !x->acc_ang.allFinite()) ++nan_commands;
      if (!x->attractor_p.allFinite() || !x->attractor_q.allFinite()) ++nan_attractors;
    }
    if (inject.overrun) {
      pending_ = c;  // reaches the plant one period late
      have_pending_ = true;
    } else {
      plant_.command(c);
    }
  }
  void report_fault(const FaultEvent& e) noexcept {
    ++faults[int(e.kind) & 7];
    last_fault = e;
  }
  std::uint32_t cycle_counter() noexcept {
    cycles_ += 100u;
    if (inject.overrun && (calls_++ & 1u)) cycles_ += 5u * cycle_budget();
    return cycles_;
  }
  std::uint32_t cycle_budget() const noexcept { return 1000u; }

  /// Called by the rig after the plant stepped: a late command lands now.
  void after_step() {
    if (have_pending_) plant_.command(pending_);
    have_pending_ = false;
    calls_ = 0;
  }
  void set_object(const Pose<double>& o) { object_ = o; }
  const Pose<double>& object() const { return object_; }
  const ArmMeasurement<double>& returned(int a) const { return returned_[a]; }

  Inject inject;
  TickOutput<double> last_cmd;
  std::uint64_t reads = 0, writes = 0, nan_commands = 0, nan_attractors = 0;
  std::uint64_t faults[8] = {};
  FaultEvent last_fault;

 private:
  P& plant_;
  Pose<double> object_;
  ArmMeasurement<double> last_[2], returned_[2];
  TickOutput<double> pending_;
  bool have_pending_ = false;
  std::uint32_t cycles_ = 0, calls_ = 0;
};

using Runtime = Reproducer<double, 10, 2>;
using FixedRuntime = fx::ReproducerQ<10, 2>;  // the fixed-point runtime behind the same loop and HAL

/// What the scenarios read of a runtime, for the double and the fixed-point one.
template <class R>
struct RuntimeFacts;
template <>
struct RuntimeFacts<Runtime> {
  static constexpr double damping_tol = 1e-9;  // relative, of -Kv v
  static constexpr double rest_tol = 1e-9;     // m, m/s: at rest on the end attractor
  static ArmGains<double> gains(const Runtime& r, int a) { return r.model().gains[a]; }
  static int settle_ticks(Runtime& r) { return r.limits().object_settle_ticks; }
  static double range_end(const Runtime& r) { return r.model().input_range.end; }
  static int K(const Runtime& r) { return r.model().K; }
};
template <>
struct RuntimeFacts<FixedRuntime> {
  // Gains and rates in Q16: |Kv v| errs by about (Kv + |v|) 2^-16.
  static constexpr double damping_tol = 2e-3;
  // At rest the Q26 poses and Q16 rates leave a limit cycle of about 1e-6 m,
  // 1e-5 m/s (measured: attractor 5e-7 m, speed 9.6e-6 m/s, tracking 5.5e-7 m).
  static constexpr double rest_tol = 2e-5;
  static ArmGains<double> gains(const FixedRuntime& r, int a) { return r.gains<double>(a); }
  static int settle_ticks(FixedRuntime& r) { return r.limits().settle_ticks; }
  static double range_end(const FixedRuntime& r) { return std::ldexp(double(r.model().t_end), -fx::kTFrac); }
  static int K(const FixedRuntime& r) { return r.model().K; }
};

/// One loop tick and one plant step; what the loop did in that tick.
struct TickRecord {
  double t = 0;  // the runtime's input time
  LoopState state = LoopState::idle;
  Status status = Status::ok;
  TickOutput<double> cmd;
  ArmMeasurement<double> meas[2];  // what the HAL returned (or the stale copy)
  double track_err = 0;           // max over arms |x - attractor| [m]
  double grip_err = 0;
};

template <class P, class R = Runtime>
struct Rig {
  P& plant;
  FaultyHal<P> hal;
  std::unique_ptr<R> rt;
  ControlLoop<FaultyHal<P>, R> loop;
  explicit Rig(P& p, const Pose<double>& object)
      : plant(p), hal(p, object), rt(std::make_unique<R>()), loop(hal, *rt) {}

  TickRecord step() {
    TickRecord r;
    r.state = loop.tick();
    r.cmd = loop.last_output();
    r.status = r.cmd.status;
    r.t = loop.last_input().t;
    r.meas[0] = loop.last_input().left;
    r.meas[1] = loop.last_input().right;
    plant.step();
    hal.after_step();
    const ArmMeasurement<double> l = plant.measure(0), rr = plant.measure(1);
    r.track_err = std::max((l.p - r.cmd.left.attractor_p).norm(), (rr.p - r.cmd.right.attractor_p).norm());
    r.grip_err = plant.grip_error();
    hal.inject = Inject{};
    return r;
  }
};

/// Damping only: acc = -kv v, -kw w (v, w as the loop used them, non-finite -> 0).
inline bool damping_only(const ArmOutput<double>& o, const ArmMeasurement<double>& m, const Vec3<double>& kv,
                         const Vec3<double>& kw, double tol = 1e-9) {
  auto fz = [](const Vec3<double>& v) {
    Vec3<double> r;
    for (int i = 0; i < 3; ++i) r[i] = std::isfinite(v[i]) ? v[i] : 0.0;
    return r;
  };
  const Vec3<double> al = -(kv.array() * fz(m.v).array()).matrix(), aw = -(kw.array() * fz(m.w).array()).matrix();
  return (o.acc_lin - al).norm() <= tol * (1 + al.norm()) && (o.acc_ang - aw).norm() <= tol * (1 + aw.norm());
}

}  // namespace bipose_rel
