// Firmware image: a trained model embedded as a const array (bipose export
// --cpp), a recorded input trace replayed through port/'s ControlLoop with
// the float runtime; prints the attractors of every 10th tick. Built for the
// target (semihosting output, SysTick cycles under QEMU -icount) and for the
// host (stdio), so scripts/target_gates.py can compare the two outputs and
// read the instruction count, stack high-water mark and RAM footprint.
// The runtime is chosen at compile time: BIPOSE_REPLAY_FIXED puts the
// fixed-point runtime (fixed/reproducer_q.hpp) behind the same loop and HAL
// (gmr-then-product only); BIPOSE_REPLAY_DOUBLE builds the host twin in double.
#include <cstddef>
#include <cstdint>
#include <limits>

#include "bipose/port/control_loop.hpp"
#ifdef BIPOSE_REPLAY_FIXED
#include "bipose/runtime/fixed/reproducer_q.hpp"
#else
#include "bipose/runtime/reproducer.hpp"
#endif
#include "bipose/testkit/replay_model.hpp"
#include "replay_hal.hpp"
#include "replay_io.hpp"

using namespace bipose;
using bipose_target::S;

namespace {
constexpr int kKMax = 16;
constexpr int kPMax = 2;
struct Run {
  ReproductionOrder order;
  const char* tag;
  bool every_component;  // the time weights' floor at 0: the bound of a tick at any t
};
#ifdef BIPOSE_REPLAY_FIXED
using Runtime = fx::ReproducerQ<kKMax, kPMax>;
using Runtime10 = fx::ReproducerQ<10, kPMax>;
constexpr Run kRuns[] = {{ReproductionOrder::gmr_then_product, "fixed-gmr-then-product", false}};
#else
using Runtime = Reproducer<S, kKMax, kPMax>;
using Runtime10 = Reproducer<S, 10, kPMax>;
constexpr Run kRuns[] = {
    {ReproductionOrder::product_then_gmr, order_name(ReproductionOrder::product_then_gmr), false},
    {ReproductionOrder::gmr_then_product, order_name(ReproductionOrder::gmr_then_product), false},
    {ReproductionOrder::product_then_gmr, "product-then-gmr-every-component", true},
    {ReproductionOrder::gmr_then_product, "gmr-then-product-every-component", true}};
#endif
// Static storage: the firmware's whole state, no heap.
Runtime g_runtime;
bipose_target::ReplayHal g_hal(25000u);  // 1 ms at the MPS2's 25 MHz
}  // namespace

namespace {
// One replay of the whole trace in the given order; prints the attractors of
// every 10th tick and the order's metrics. Returns 0 on success.
int replay(const Run& run) {
  const ReproductionOrder order = run.order;
  const char* const tag = run.tag;
#ifndef BIPOSE_REPLAY_FIXED
  g_runtime.set_time_weight_floor(run.every_component ? S(0) : kTimeWeightFloor<S>);
#endif
  const Status st = g_runtime.load(bipose_target::kModel, bipose_target::kModelSize, order);
  if (st != Status::ok) {
    bipose_target::put_str("load failed: ");
    bipose_target::put_str(status_name(st));
    bipose_target::put_str("\n");
    return 1;
  }
  // The recorded model is format 1 (no attractor guard); the gated tick is
  // the one a trained format-2 model runs, with the guard on: bounds far
  // above this trace's motion, so every tick checks and none is limited.
  for (int a = 0; a < 2; ++a) {
#ifdef BIPOSE_REPLAY_FIXED
    constexpr fx::i32 kGuard = fx::detail::guard_q16(1000.0);
    g_runtime.limits().att_speed[a] = g_runtime.limits().att_rate[a] = kGuard;
#else
    g_runtime.limits().max_attractor_speed[a] = g_runtime.limits().max_attractor_rate[a] = S(1000);
#endif
  }
  port::ControlLoop<bipose_target::ReplayHal, Runtime> loop(g_hal, g_runtime);
  g_hal.seek(0);
  loop.start();
  std::uint64_t cycles = 0;
  std::uint32_t worst = 0;
  for (int i = 0; i < bipose_target::kTraceRows; ++i) {
    g_hal.seek(i);
    const std::uint32_t c0 = bipose_target::cycles_now();
    const port::LoopState ls = loop.tick();
    const std::uint32_t used = bipose_target::cycles_now() - c0;
    cycles += used;
    worst = used > worst ? used : worst;
    if (ls != port::LoopState::running) {
      bipose_target::put_str("tick not running: ");
      bipose_target::put_str(port::loop_state_name(ls));
      bipose_target::put_str(" ");
      bipose_target::put_str(status_name(loop.stats().last_status));
      bipose_target::put_str("\n");
      return 2;
    }
    if (i % 10 == 0) {
      const TickOutput<S>& o = g_hal.last();
      bipose_target::put_str("att ");
      bipose_target::put_str(tag);
      bipose_target::put_str(" ");
      bipose_target::put_int(i);
      const ArmOutput<S>* arms[2] = {&o.left, &o.right};
      for (const ArmOutput<S>* a : arms) {
        for (int k = 0; k < 3; ++k) bipose_target::put_num(static_cast<float>(a->attractor_p[k]));
        for (int k = 0; k < 4; ++k) bipose_target::put_num(static_cast<float>(a->attractor_q[k]));
      }
      bipose_target::put_str("\n");
    }
  }
  bipose_target::report_metrics(tag, bipose_target::kTraceRows, cycles, worst);
  return 0;
}
}  // namespace

int main() {
  bipose_target::io_init();
  int rc = 0;
  for (const Run& r : kRuns)
    if (rc == 0) rc = replay(r);
  bipose_target::report_sizes(sizeof(Runtime), sizeof(Runtime10));
  return rc;
}
