// Target image of the fixed-point runtime (docs/fixed-point.md):
// the trained K = 10, P = 2 model (const array) loaded by the float Model in
// gmr-then-product order and converted once to BimanualModelQ; the recorded
// 300-tick trace replayed through
//   - the float tick pieces: regress_bimanual + position/orientation_command
//     (soft-float on the Cortex-M3), and
//   - the fixed tick: tick_q (regress_bimanual_q + eqs. 5, 7 in integers),
// instructions per tick of each under QEMU -icount (SysTick, calibrated, the
// timer reads included), and agreement: exit 1 if any attractor position
// differs by more than 1 mm or orientation by more than 0.5 degree.
// Metrics: float-gmr-then-product.*, fixed-gmr-then-product.*, fixed sizes.
#include <cstddef>
#include <cstdint>

#ifdef BIPOSE_FX_PROFILE  // the stage-profiling image: timer reads inside the tick
namespace bipose_target {
std::uint32_t cycles_now() noexcept;
}
static std::uint32_t g_stage_at[6];
#define BIPOSE_FX_STAGE(n) (g_stage_at[n] = bipose_target::cycles_now())
#endif
#include "bipose/core/attractor.hpp"
#include "bipose/runtime/evaluate.hpp"
#include "bipose/runtime/fixed/tick_q.hpp"
#include "bipose/runtime/model.hpp"
#include "bipose/testkit/replay_model.hpp"
#include "replay_hal.hpp"
#include "replay_io.hpp"
#include "bipose/testkit/trace.hpp"

using namespace bipose;
namespace {
constexpr int kK = 10, kP = 2;
using FModel = Model<float, 15, kK, kP>;
using FWs = Workspace<float, kK>;
using QModel = fx::BimanualModelQ<kK, kP>;
using QWs = fx::WorkspaceQ<kK>;
FModel g_fmodel;
FWs g_fws;
QModel g_qmodel;
QWs g_qws;

struct Row {
  float t;
  Pose<float> l, r, o;
  Vec3<float> lv, lw, rv, rw;
};

Row read_row(int i) {
  const TickInput<float> in = bipose_target::trace_input<float>(i);
  Row r;
  r.t = in.t;
  r.l = Pose<float>{in.left.p, in.left.q.normalized()};
  r.r = Pose<float>{in.right.p, in.right.q.normalized()};
  r.o = Pose<float>{in.object.p, in.object.q.normalized()};
  r.lv = in.left.v;
  r.lw = in.left.w;
  r.rv = in.right.v;
  r.rw = in.right.w;
  return r;
}

std::int32_t q_of(float v, int frac) { return fx::q_of(v, frac); }
fx::PoseQ pose_q(const Pose<float>& p) {
  fx::PoseQ r;
  for (int i = 0; i < 3; ++i) r.p[i] = q_of(p.p[i], fx::kPFrac);
  for (int i = 0; i < 4; ++i) r.q[i] = q_of(p.q[i], fx::kQFrac);
  return r;
}
fx::ArmStateQ arm_q(const Pose<float>& p, const Vec3<float>& v, const Vec3<float>& w) {
  fx::ArmStateQ a;
  a.pose = pose_q(p);
  for (int i = 0; i < 3; ++i) {
    a.v[i] = q_of(v[i], 16);
    a.w[i] = q_of(w[i], 16);
  }
  return a;
}

struct FloatOut {
  float xi[14];
  Vec3<float> acc_lin[2], acc_ang[2];
};

// The float tick's arithmetic (regression + eqs. 5, 7), without the fault checks.
__attribute__((noinline)) Status float_tick(const Row& r, FloatOut& o) {
  const Status st = regress_bimanual(g_fmodel, g_fws, r.t, r.l, r.r, r.o, o.xi);
  if (st != Status::ok) return st;
  const Pose<float>* m[2] = {&r.l, &r.r};
  const Vec3<float>* v[2] = {&r.lv, &r.rv};
  const Vec3<float>* w[2] = {&r.lw, &r.rw};
  for (int a = 0; a < 2; ++a) {
    const int b = a * 7;
    const Vec3<float> xh(o.xi[b], o.xi[b + 1], o.xi[b + 2]);
    const Quat<float> eh(o.xi[b + 3], o.xi[b + 4], o.xi[b + 5], o.xi[b + 6]);
    o.acc_lin[a] = position_command(g_fmodel.gains[a], xh, m[a]->p, *v[a]);
    o.acc_ang[a] = orientation_command(g_fmodel.gains[a], eh, m[a]->q, *w[a]);
  }
  return Status::ok;
}

__attribute__((noinline)) Status fixed_tick(std::int32_t t, const fx::ArmStateQ& l, const fx::ArmStateQ& r,
                                            const fx::PoseQ& o, fx::ArmCommandQ* out) {
  return fx::tick_q(g_qmodel, g_qws, t, l, r, o, out);
}

void metric(const char* name, long v) {
  bipose_target::put_str("metric ");
  bipose_target::put_str(name);
  bipose_target::put_str(" ");
  bipose_target::put_int(v);
  bipose_target::put_str("\n");
}
}  // namespace

int main() {
  bipose_target::io_init();
  Status st = g_fmodel.load(bipose_target::kModel, bipose_target::kModelSize, ReproductionOrder::gmr_then_product);
  if (st == Status::ok) st = g_qmodel.load<float>(bipose_target::kModel, bipose_target::kModelSize);
  if (st != Status::ok) {
    bipose_target::put_str("fixed_runtime: load failed: ");
    bipose_target::put_str(status_name(st));
    bipose_target::put_str("\n");
    return 1;
  }
  const int n = bipose_target::kTraceRows;
  std::uint64_t cf = 0, cq = 0;
  std::uint32_t wf = 0, wq = 0;
  float worst_mm = 0, worst_deg = 0, worst_acc = 0;
  int bad = 0;
  for (int i = 0; i < n; ++i) {
    const Row r = read_row(i);
    FloatOut fo;
    std::uint32_t c0 = bipose_target::cycles_now();
    const Status sf = float_tick(r, fo);
    std::uint32_t u = bipose_target::cycles_now() - c0;
    cf += u;
    wf = u > wf ? u : wf;
    const fx::ArmStateQ lq = arm_q(r.l, r.lv, r.lw), rq = arm_q(r.r, r.rv, r.rw);
    const fx::PoseQ oq = pose_q(r.o);
    const std::int32_t tq = q_of(r.t, fx::kTFrac);
    fx::ArmCommandQ out[2];
    c0 = bipose_target::cycles_now();
    const Status sq = fixed_tick(tq, lq, rq, oq, out);
    u = bipose_target::cycles_now() - c0;
    cq += u;
    wq = u > wq ? u : wq;
#ifdef BIPOSE_FX_PROFILE
    {
      static std::uint64_t acc[6];
      const std::uint32_t end = c0 + u;
      for (int k = 0; k < 6; ++k) acc[k] += (k < 5 ? g_stage_at[k + 1] : end) - g_stage_at[k];
      if (i == n - 1) {
        const char* names[6] = {"gmr", "scale-congruence", "cholesky", "solves", "quat-normalise", "commands"};
        for (int k = 0; k < 6; ++k) {
          bipose_target::put_str("metric profile.");
          bipose_target::put_str(names[k]);
          bipose_target::put_str(" ");
          bipose_target::put_int(long(acc[k] / std::uint64_t(n)));
          bipose_target::put_str("\n");
        }
      }
    }
#endif
    if (sf != Status::ok || sq != Status::ok) {
      ++bad;
      continue;
    }
    for (int a = 0; a < 2; ++a) {
      const int b = a * 7;
      float e2 = 0;
      for (int k = 0; k < 3; ++k) {
        const float e = float(out[a].attractor.p[k]) * (1.0f / 67108864.0f) - fo.xi[b + k];
        e2 += e * e;
        const float al = float(out[a].acc_lin[k]) * (1.0f / 65536.0f) - fo.acc_lin[a][k];
        const float aa = float(out[a].acc_ang[k]) * (1.0f / 65536.0f) - fo.acc_ang[a][k];
        worst_acc = al > worst_acc ? al : (-al > worst_acc ? -al : worst_acc);
        worst_acc = aa > worst_acc ? aa : (-aa > worst_acc ? -aa : worst_acc);
      }
      Quat<float> qf;
      for (int k = 0; k < 4; ++k) qf[k] = float(out[a].attractor.q[k]) * (1.0f / 1073741824.0f);
      const Quat<float> qd(fo.xi[b + 3], fo.xi[b + 4], fo.xi[b + 5], fo.xi[b + 6]);
      const float mm = 1000.0f * std::sqrt(e2), deg = quat_angle(qf, qd) * 57.29578f;
      worst_mm = mm > worst_mm ? mm : worst_mm;
      worst_deg = deg > worst_deg ? deg : worst_deg;
    }
    if (i % 50 == 0) {
      bipose_target::put_str("fixed_runtime: tick ");
      bipose_target::put_int(i);
      bipose_target::put_num(fo.xi[0]);
      bipose_target::put_num(float(out[0].attractor.p[0]) * (1.0f / 67108864.0f));
      bipose_target::put_str("\n");
    }
  }
  // Stage breakdown of the fixed tick: the two per-frame GMRs (weights, means,
  // law of total covariance) alone, at the same inputs.
  std::uint64_t cg = 0;
  std::uint32_t wg = 0;
  for (int i = 0; i < n; ++i) {
    const Row r = read_row(i);
    std::int32_t mloc[fx::kO];
    const std::uint32_t c0 = bipose_target::cycles_now();
    for (int j = 0; j < kP; ++j) fx::gmr_frame_q(g_qmodel, g_qws, j, q_of(r.t, fx::kTFrac), mloc, j, true);
    const std::uint32_t u = bipose_target::cycles_now() - c0;
    cg += u;
    wg = u > wg ? u : wg;
  }
  bipose_target::report_metrics("fixed-stage-gmr-2-frames", n, cg, wg);
  bipose_target::report_metrics("float-gmr-then-product", n, cf, wf);
  bipose_target::report_metrics("fixed-gmr-then-product", n, cq, wq);
  metric("fixed_model_bytes_k10_p2", long(sizeof(QModel)));
  metric("fixed_workspace_bytes_k10", long(sizeof(QWs)));
  metric("float_model_bytes_k10_p2", long(sizeof(FModel)));
  metric("float_workspace_bytes_k10_p2", long(sizeof(FWs)));
  bipose_target::put_str("fixed_runtime: worst |fixed - float| attractor mm, deg, acc:");
  bipose_target::put_num(worst_mm);
  bipose_target::put_num(worst_deg);
  bipose_target::put_num(worst_acc);
  bipose_target::put_str("\n");
  const bool ok = bad == 0 && worst_mm < 1.0f && worst_deg < 0.5f;
  bipose_target::put_str(ok ? "fixed_runtime: fixed point agrees with float\n"
                            : "fixed_runtime: FAILED (status or accuracy)\n");
  return ok ? 0 : 1;
}
