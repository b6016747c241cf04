// Driver for the host instruction-count gate (scripts/bench_gate.py): runs N
// ticks of the real bipose::Reproducer (capacities K_MAX = 16, P_MAX = 2, as
// the target replay image) and, under `valgrind --tool=callgrind
// --collect-atstart=no`, collects instructions only inside the tick loop
// (CALLGRIND_TOGGLE_COLLECT), so load, trace conversion and process start-up
// are not counted.
//
//   gate_tick SCALAR ORDER TICKS [K P [generic]]
//     SCALAR  float | double
//     ORDER   product-then-gmr | gmr-then-product
//     TICKS   number of ticks (inputs cycle through the 300-row target trace)
//     K P     optional: a random factory model (testkit/include/bipose/testkit/model_factory.hpp,
//             seed 20150928) with K components and P frames instead of the
//             trained K = 10, P = 2 model of testkit/data.
//     generic optional: a generic D = 15 factory model through the generic
//             path bipose::evaluate (Model<S, 15, 16, 3>, P = 1..3), frames
//             (dense A, b) built from the trace before the measured loop:
//             frame 0 the partner frame of the measured arms (changes every
//             tick), frame 1 the object frame, frame 2 a fixed second
//             object-like frame. Only evaluate() is collected.
//
//   gate_tick SCALAR ORDER TICKS every-component
//             the trained model with the time weights' floor at 0
//             (Reproducer::set_time_weight_floor): every component formed
//             on every tick, the bound of a tick at any t.
//
//   gate_tick SCALAR ORDER TICKS straightforward
//             the same ticks written the straightforward way
//             (testkit/include/bipose/testkit/straightforward.hpp: dynamic Eigen, an inverse
//             per frame and component) on the same trained model and trace,
//             plus the same commands (eqs. 5, 7): the baseline of the
//             deterministic instruction ratio in docs/performance.md.
//
// Prints "status ok ticks N" (exit 0) or the failing status (exit 1).
#include <valgrind/callgrind.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <random>
#include <vector>

#include "bipose/runtime/evaluate.hpp"
#include "bipose/runtime/reproducer.hpp"
#include "bipose/core/attractor.hpp"
#include "bipose/testkit/model_factory.hpp"
#include "bipose/testkit/straightforward.hpp"
#include "bipose/testkit/trace.hpp"
#include "bipose/testkit/replay_model.hpp"

using namespace bipose;

namespace {

template <class S>
std::vector<TickInput<S>> trace_inputs() {
  std::vector<TickInput<S>> in;
  for (int i = 0; i < bipose_target::kTraceRows; ++i) in.push_back(bipose_target::trace_input<S>(i));
  return in;
}

template <class S>
int run(ReproductionOrder order, long ticks, const std::uint8_t* bytes, std::size_t size,
        bool every_component = false) {
  static Reproducer<S, 16, 2> rep;  // static storage, as in firmware
  if (every_component) rep.set_time_weight_floor(S(0));
  const Status ls = rep.load(bytes, size, order);
  if (ls != Status::ok) {
    std::printf("load failed: %s\n", status_name(ls));
    return 1;
  }
  const std::vector<TickInput<S>> in = trace_inputs<S>();
  const std::size_t rows = in.size();
  TickOutput<S> out;
  Status worst = Status::ok;
  CALLGRIND_TOGGLE_COLLECT;
  for (long n = 0; n < ticks; ++n) {
    const std::size_t r = static_cast<std::size_t>(n) % rows;
    if (r == 0) rep.reset();
    const Status s = rep.tick(in[r], out);
    if (!outputs_valid(s)) worst = s;
  }
  CALLGRIND_TOGGLE_COLLECT;
  if (worst != Status::ok) {
    std::printf("tick failed: %s\n", status_name(worst));
    return 1;
  }
  std::printf("status ok ticks %ld\n", ticks);
  return 0;
}

template <class S>
int run_generic(ReproductionOrder order, long ticks, const std::uint8_t* bytes, std::size_t size) {
  constexpr int PM = 3;
  static Model<S, 15, 16, PM> m;
  static GenericWorkspace<S, 15, 16, PM> ws;
  const Status ls = m.load(bytes, size, order);
  if (ls != Status::ok) {
    std::printf("load failed: %s\n", status_name(ls));
    return 1;
  }
  const int P = m.P;
  const std::vector<TickInput<S>> in = trace_inputs<S>();
  const std::size_t rows = in.size();
  std::vector<TaskFrame<S, 15>> frames(rows * PM);
  Pose<S> obj2;
  obj2.p = Vec3<S>(S(0.7), S(0.2), S(0.05));
  obj2.q = Quat<S>(S(0.9), S(0.1), S(0.0), S(0.42)).normalized();
  for (std::size_t r = 0; r < rows; ++r) {
    const Pose<S> l{in[r].left.p, in[r].left.q}, rr{in[r].right.p, in[r].right.q};
    const Frame<S, 15> f[PM] = {partner_frame(l, rr), object_frame(in[r].object), object_frame(obj2)};
    for (int j = 0; j < PM; ++j) {
      frames[r * PM + std::size_t(j)].A = f[j].A;
      frames[r * PM + std::size_t(j)].b = f[j].b;
    }
  }
  S out[15];
  Status worst = Status::ok;
  CALLGRIND_TOGGLE_COLLECT;
  for (long n = 0; n < ticks; ++n) {
    const std::size_t r = static_cast<std::size_t>(n) % rows;
    const Status s = evaluate(m, ws, frames.data() + r * PM, in[r].t, out);
    if (!outputs_valid(s)) worst = s;  // time_clamped: the trace starts before a factory model's range
  }
  CALLGRIND_TOGGLE_COLLECT;
  if (worst != Status::ok) {
    std::printf("evaluate failed: %s (P %d)\n", status_name(worst), P);
    return 1;
  }
  std::printf("status ok ticks %ld\n", ticks);
  return 0;
}

template <class S>
int run_straightforward(ReproductionOrder order, long ticks, const std::uint8_t* bytes, std::size_t size) {
  ModelView v;
  const Status rs = read_model<15, 16, 2>(bytes, size, v);
  if (rs != Status::ok) {
    std::printf("read failed: %s\n", status_name(rs));
    return 1;
  }
  const auto dm = bipose_test::dense_model<S>(v);
  const bool gmr_first = order == ReproductionOrder::gmr_then_product;
  const std::vector<TickInput<S>> in = trace_inputs<S>();
  const std::size_t rows = in.size();
  const ArmGains<S> gl = paper_gains_left<S>(), gr = paper_gains_right<S>();
  S sink = S(0);
  CALLGRIND_TOGGLE_COLLECT;
  for (long n = 0; n < ticks; ++n) {
    const TickInput<S>& x = in[static_cast<std::size_t>(n) % rows];
    const Pose<S> l{x.left.p, x.left.q}, r{x.right.p, x.right.q};
    const auto xi = bipose_test::straightforward_bimanual<S>(dm, gmr_first, x.t, l, r, x.object);
    const Vec3<S> xl = xi.template segment<3>(0), xr = xi.template segment<3>(7);
    const Quat<S> ql = xi.template segment<4>(3), qr = xi.template segment<4>(10);
    sink += position_command(gl, xl, l.p, x.left.v)[0] + orientation_command(gl, ql, l.q, x.left.w)[0] +
            position_command(gr, xr, r.p, x.right.v)[0] + orientation_command(gr, qr, r.q, x.right.w)[0];
  }
  CALLGRIND_TOGGLE_COLLECT;
  if (!std::isfinite(sink)) {
    std::printf("straightforward produced a non-finite command\n");
    return 1;
  }
  std::printf("status ok ticks %ld\n", ticks);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 4 && argc != 5 && argc != 6 && argc != 7) {
    std::fprintf(stderr,
                 "usage: gate_tick float|double product-then-gmr|gmr-then-product TICKS [K P [generic] | "
                 "every-component | straightforward]\n");
    return 2;
  }
  const bool is_float = std::strcmp(argv[1], "float") == 0;
  if (!is_float && std::strcmp(argv[1], "double") != 0) {
    std::fprintf(stderr, "gate_tick: scalar must be float or double, got '%s'\n", argv[1]);
    return 2;
  }
  ReproductionOrder order{};
  if (!order_from_name(argv[2], order)) {
    std::fprintf(stderr, "gate_tick: unknown order '%s'\n", argv[2]);
    return 2;
  }
  const long ticks = std::strtol(argv[3], nullptr, 10);
  if (argc == 5 && std::strcmp(argv[4], "every-component") == 0)
    return is_float ? run<float>(order, ticks, bipose_replay_model, bipose_replay_model_size, true)
                    : run<double>(order, ticks, bipose_replay_model, bipose_replay_model_size, true);
  if (argc == 5) {
    if (std::strcmp(argv[4], "straightforward") != 0) {
      std::fprintf(stderr, "gate_tick: 4th argument must be 'every-component' or 'straightforward', got '%s'\n",
                   argv[4]);
      return 2;
    }
    return is_float ? run_straightforward<float>(order, ticks, bipose_replay_model, bipose_replay_model_size)
                    : run_straightforward<double>(order, ticks, bipose_replay_model, bipose_replay_model_size);
  }
  std::vector<std::uint8_t> factory;
  const std::uint8_t* bytes = bipose_replay_model;
  std::size_t size = bipose_replay_model_size;
  const bool generic = argc == 7;
  if (generic && std::strcmp(argv[6], "generic") != 0) {
    std::fprintf(stderr, "gate_tick: 6th argument must be 'generic', got '%s'\n", argv[6]);
    return 2;
  }
  if (argc >= 6) {
    std::mt19937_64 g(20150928);
    bipose_test::FactoryOptions o;
    o.K = std::atoi(argv[4]);
    o.P = std::atoi(argv[5]);
    factory = bipose_test::make_model_file(g, o, !generic, 15);
    bytes = factory.data();
    size = factory.size();
  }
  if (generic)
    return is_float ? run_generic<float>(order, ticks, bytes, size) : run_generic<double>(order, ticks, bytes, size);
  return is_float ? run<float>(order, ticks, bytes, size) : run<double>(order, ticks, bytes, size);
}
