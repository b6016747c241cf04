// The firmware-like control loop: read HAL -> runtime tick -> write HAL,
// overrun counter, fault states, no heap.
#include <catch2/catch.hpp>
#include <limits>

#include "bipose/testkit/alloc_counter.hpp"
#include "bipose/port/control_loop.hpp"

using namespace bipose;
using namespace bipose::port;

namespace {

struct FakeHal {
  using Scalar = float;
  float t = 10.0f;  // arbitrary clock origin
  bool arms_ok = true, object_ok = true;
  std::uint32_t cycles = 0, cost = 100, budget = 1000;
  int writes = 0, faults = 0;
  FaultEvent last_fault;
  TickOutput<float> last;
  ArmMeasurement<float> l, r;

  float now() noexcept { return t; }
  bool read_arms(ArmMeasurement<float>& a, ArmMeasurement<float>& b) noexcept {
    a = l;
    b = r;
    return arms_ok;
  }
  bool read_object(Pose<float>& o) noexcept {
    o = Pose<float>{};
    return object_ok;
  }
  void write_command(const TickOutput<float>& c) noexcept {
    last = c;
    ++writes;
  }
  void report_fault(const FaultEvent& e) noexcept {
    last_fault = e;
    ++faults;
  }
  std::uint32_t cycle_counter() noexcept {
    const std::uint32_t c = cycles;
    cycles += cost;  // called at the start and the end of a tick: the tick costs `cost`
    return c;
  }
  std::uint32_t cycle_budget() const noexcept { return budget; }
};

struct FakeRuntime {
  Status next = Status::ok;
  float last_t = -1;
  int calls = 0;
  Status tick(const TickInput<float>& in, TickOutput<float>& out) noexcept {
    ++calls;
    last_t = in.t;
    out.left.acc_lin = Vec3<float>(1, 2, 3);
    out.status = next;
    return next;
  }
};

struct NotAHal {
  using Scalar = float;
  float now() { return 0; }  // not noexcept, and the rest missing
};

}  // namespace

static_assert(is_hal<FakeHal>::value, "FakeHal is a HAL");
static_assert(!is_hal<NotAHal>::value, "NotAHal is not");

TEST_CASE("control loop: read -> tick -> write, time since start", "[port]") {
  FakeHal hal;
  FakeRuntime rt;
  ControlLoop<FakeHal, FakeRuntime> loop(hal, rt);
  CHECK(loop.tick() == LoopState::idle);  // not started: does nothing
  CHECK(hal.writes == 0);
  loop.start();
  hal.t = 10.25f;
  CHECK(loop.tick() == LoopState::running);
  CHECK(rt.calls == 1);
  CHECK(rt.last_t == Approx(0.25f));
  CHECK(hal.writes == 1);
  CHECK(hal.last.left.acc_lin[1] == 2.0f);
  CHECK(loop.stats().ticks == 1);
  CHECK(loop.stats().overruns == 0);
}

TEST_CASE("control loop: overruns are counted and reported", "[port]") {
  FakeHal hal;
  FakeRuntime rt;
  ControlLoop<FakeHal, FakeRuntime> loop(hal, rt);
  loop.start();
  hal.cost = 1500;  // above the budget of 1000
  loop.tick();
  hal.cycles = 0xFFFFFF00u;  // counter wrap in the middle of a tick
  hal.cost = 400;
  loop.tick();
  CHECK(loop.stats().overruns == 1);
  CHECK(loop.stats().max_cycles == 1500);
  CHECK(hal.last_fault.kind == FaultKind::overrun);
  CHECK(loop.state() == LoopState::running);  // overruns do not change the state
}

TEST_CASE("control loop: runtime faults degrade, then latch, reset recovers", "[port]") {
  FakeHal hal;
  FakeRuntime rt;
  LoopConfig<float> cfg;
  cfg.max_consecutive_faults = 3;
  ControlLoop<FakeHal, FakeRuntime> loop(hal, rt, cfg);
  loop.start();
  rt.next = Status::non_unit_quaternion;
  CHECK(loop.tick() == LoopState::degraded);
  CHECK(hal.last_fault.kind == FaultKind::runtime_status);
  CHECK(hal.last_fault.status == Status::non_unit_quaternion);
  rt.next = Status::ok;
  CHECK(loop.tick() == LoopState::running);  // recovers by itself
  rt.next = Status::numerical_failure;
  loop.tick();
  loop.tick();
  CHECK(loop.tick() == LoopState::faulted);
  CHECK(hal.last_fault.kind == FaultKind::latched);
  // Latched: the runtime is no longer called, the hold command (damping only) goes out.
  rt.next = Status::ok;
  const int calls = rt.calls;
  hal.l.v = Vec3<float>(0.1f, 0, 0);
  hal.l.p = Vec3<float>(1, 2, 3);
  CHECK(loop.tick() == LoopState::faulted);
  CHECK(rt.calls == calls);
  CHECK(hal.last.left.acc_lin[0] == Approx(-cfg.hold_kv * 0.1f));
  CHECK(hal.last.left.attractor_p[2] == 3.0f);
  loop.reset();
  CHECK(loop.tick() == LoopState::running);
  CHECK(loop.stats().runtime_faults == 4);
}

TEST_CASE("control loop: a runtime without a model gets the damping hold command at once", "[port]") {
  // R4: the runtime's no_model output has zero accelerations (no gains); the
  // arms must not coast until the latch.
  FakeHal hal;
  FakeRuntime rt;
  ControlLoop<FakeHal, FakeRuntime> loop(hal, rt);
  loop.start();
  rt.next = Status::no_model;
  hal.l.v = Vec3<float>(0.2f, 0, 0);
  hal.r.w = Vec3<float>(0, 0, -0.5f);
  CHECK(loop.tick() == LoopState::degraded);
  CHECK(hal.last.status == Status::no_model);
  CHECK(hal.last.left.acc_lin[0] == Approx(-30.0f * 0.2f));
  CHECK(hal.last.right.acc_ang[2] == Approx(30.0f * 0.5f));
  CHECK(hal.last_fault.kind == FaultKind::runtime_status);
  CHECK(hal.last_fault.status == Status::no_model);
  rt.next = Status::ok;
  CHECK(loop.tick() == LoopState::running);
  CHECK(hal.last.left.acc_lin[0] == 1.0f);  // the runtime's command again
}

TEST_CASE("control loop: the latched hold command never carries a NaN attractor", "[port]") {
  // R5: a NaN reading while latched keeps the previous (finite) attractor.
  FakeHal hal;
  FakeRuntime rt;
  LoopConfig<float> cfg;
  cfg.max_consecutive_faults = 2;
  ControlLoop<FakeHal, FakeRuntime> loop(hal, rt, cfg);
  loop.start();
  hal.arms_ok = false;
  loop.tick();
  hal.l.p = Vec3<float>(1, 2, 3);
  hal.r.q = Quat<float>(0, 1, 0, 0);
  hal.arms_ok = true;
  rt.next = Status::numerical_failure;
  CHECK(loop.tick() == LoopState::faulted);
  CHECK(loop.tick() == LoopState::faulted);
  CHECK(hal.last.left.attractor_p[1] == 2.0f);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  hal.l.p[1] = nan;
  hal.r.q = Quat<float>(nan, nan, nan, nan);
  hal.l.v = Vec3<float>(nan, 0, 0);
  CHECK(loop.tick() == LoopState::faulted);
  CHECK(hal.last.left.attractor_p.allFinite());
  CHECK(hal.last.left.attractor_p[1] == 2.0f);
  CHECK(hal.last.right.attractor_q.allFinite());
  CHECK(hal.last.right.attractor_q[1] == 1.0f);
  CHECK(hal.last.left.acc_lin.allFinite());
}

TEST_CASE("control loop: a failed sensor read holds with damping", "[port]") {
  FakeHal hal;
  FakeRuntime rt;
  ControlLoop<FakeHal, FakeRuntime> loop(hal, rt);
  loop.start();
  loop.tick();
  hal.arms_ok = false;
  CHECK(loop.tick() == LoopState::degraded);
  CHECK(loop.stats().sensor_faults == 1);
  CHECK(rt.calls == 1);
  CHECK(hal.last_fault.kind == FaultKind::sensor_read);
  hal.arms_ok = true;
  hal.object_ok = false;  // an object seen before is reused
  CHECK(loop.tick() == LoopState::running);
  CHECK(loop.stats().object_faults == 1);
}

TEST_CASE("control loop: no heap in the tick", "[port]") {
  FakeHal hal;
  FakeRuntime rt;
  ControlLoop<FakeHal, FakeRuntime> loop(hal, rt);
  loop.start();
  bipose_test::AllocationScope scope;
  for (int i = 0; i < 1000; ++i) {
    rt.next = i % 7 == 0 ? Status::object_frame_jump : Status::ok;
    loop.tick();
  }
  CHECK(scope.count() == 0);
}
