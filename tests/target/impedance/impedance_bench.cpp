// Target image of the variable-impedance tick (runtime/impedance.hpp,
// docs/runtime.md "Variable impedance"): the trained K = 10, P = 2 model
// (const array) and the recorded 300-tick trace through ImpedanceReproducer,
// with the model's fixed gains, with variable gains (the default ImpedanceConfig:
// the staged policy) and with the every-tick policy, product-then-gmr. Instructions per tick of each under
// QEMU -icount (SysTick, calibrated, timer reads included). Exit 1 if a tick's
// outputs are not valid or not finite, or variable gains fell back.
// Metrics: impedance-fixed-gains.*, impedance-variable-gains.*, impedance-every-tick.*, and the
// first two again with every component formed (the time weights' floor at 0, the bound at any
// t): *-every-component.*.
#include <cstddef>
#include <cstdint>
#include <limits>

#include "bipose/runtime/impedance.hpp"
#include "replay_hal.hpp"
#include "bipose/testkit/replay_model.hpp"
#include "replay_io.hpp"
#include "bipose/testkit/trace.hpp"

using namespace bipose;

namespace {
using Runtime = ImpedanceReproducer<float, 16, 2>;
Runtime g_runtime;  // static storage, as in firmware

// One pass over the trace; 0 on success.
int run(bool variable, bool staged, const char* tag, bool every_component = false) {
  g_runtime.reproducer().set_time_weight_floor(every_component ? 0.0f : kTimeWeightFloor<float>);
  if (g_runtime.load(bipose_target::kModel, bipose_target::kModelSize, ReproductionOrder::product_then_gmr) !=
      Status::ok)
    return 1;
  ImpedanceConfig<float> cfg;
  cfg.staged = staged;
  if (g_runtime.configure(cfg) != Status::ok) return 1;
  g_runtime.set_variable(variable);
  std::uint64_t cycles = 0;
  std::uint32_t worst = 0;
  for (int i = 0; i < bipose_target::kTraceRows; ++i) {
    const TickInput<float> in = bipose_target::trace_input<float>(i);
    TickOutput<float> out;
    const std::uint32_t c0 = bipose_target::cycles_now();
    const Status st = g_runtime.tick(in, out);
    const std::uint32_t used = bipose_target::cycles_now() - c0;
    cycles += used;
    worst = used > worst ? used : worst;
    const ArmOutput<float>* arms[2] = {&out.left, &out.right};
    for (const ArmOutput<float>* a : arms)
      if (!a->acc_lin.allFinite() || !a->acc_ang.allFinite()) return 2;
    if (!outputs_valid(st)) {
      bipose_target::put_str("impedance: tick failed: ");
      bipose_target::put_str(status_name(st));
      bipose_target::put_str("\n");
      return 3;
    }
    if (variable && g_runtime.gain_source() != GainSource::variable) {
      bipose_target::put_str("impedance: variable gains fell back\n");
      return 4;
    }
  }
  bipose_target::report_metrics(tag, bipose_target::kTraceRows, cycles, worst);
  return 0;
}
}  // namespace

int main() {
  bipose_target::io_init();
  int rc = run(false, true, "impedance-fixed-gains");
  if (rc == 0) rc = run(true, true, "impedance-variable-gains");
  if (rc == 0) rc = run(true, false, "impedance-every-tick");
  if (rc == 0) rc = run(false, true, "impedance-fixed-gains-every-component", true);
  if (rc == 0) rc = run(true, true, "impedance-variable-gains-every-component", true);
  return rc;
}
