// The per-tick reproducer of a bimanual model (docs/runtime.md).
//
//   Model<S, D_MAX, K_MAX, P_MAX>      read-only, precomputed at load (model.hpp)
//   Workspace<S, K_MAX>                caller-owned caches, scratch, fault state (workspace.hpp)
//   tick(model, ws, in, out, limits)   one control tick, noexcept, returns a Status
//   Reproducer<S, K_MAX, P_MAX>        Model + Workspace + limits bundled
//
// A tick aligns the measured quaternions (left, right, object) to the model's
// hemisphere references, regresses the attractors (both orders), and commands
//   (5) acc_lin = Kp (x^ - x) - Kv v,  (7) acc_ang = Ko 2 log(e^ * e-bar) - Kw w
// (shortest path). On a fault it returns a distinct status and a safe output:
// the last valid attractor held, damping only (-Kv v, -Kw w, non-finite
// measured rates treated as 0); it never writes a NaN. No heap, no
// exceptions, bounded loops.
#pragma once

#include <cstddef>
#include <cstdint>

#include "bipose/core/attractor.hpp"
#include "bipose/core/frames.hpp"
#include "bipose/core/model_file.hpp"
#include "bipose/core/quaternion.hpp"
#include "bipose/core/status.hpp"
#include "bipose/runtime/accept_model.hpp"
#include "bipose/runtime/evaluate.hpp"
#include "bipose/runtime/fault_state.hpp"
#include "bipose/runtime/model.hpp"
#include "bipose/runtime/types.hpp"

namespace bipose {

namespace rt {

template <class S>
inline Vec3<S> finite_or_zero(const Vec3<S>& v) noexcept {
  Vec3<S> r;
  for (int i = 0; i < 3; ++i) r[i] = std::isfinite(v[i]) ? v[i] : S(0);
  return r;
}

template <class S>
inline bool input_finite(const TickInput<S>& in) noexcept {
  const ArmMeasurement<S>* arms[2] = {&in.left, &in.right};
  if (!std::isfinite(in.t)) return false;
  for (const ArmMeasurement<S>* a : arms)
    if (!a->p.allFinite() || !a->q.allFinite() || !a->v.allFinite() || !a->w.allFinite()) return false;
  return in.object.p.allFinite() && in.object.q.allFinite();
}

/// The float/double arithmetic of one tick for the fault state machine
/// (fault_state.hpp): the checks, the regression and the commands (5), (7).
template <class S, int D_MAX, int K_MAX, int P_MAX, class Cov>
struct TickSteps {
  const Model<S, D_MAX, K_MAX, P_MAX>& m;
  Workspace<S, K_MAX>& ws;
  const TickInput<S>& in;
  TickOutput<S>& out;
  const FaultLimits<S>& lim;
  Cov cov;
  Pose<S> left, right, object;

  bool loaded() const noexcept { return m.loaded() && m.info.schema == Schema::bimanual; }
  bool finite() const noexcept { return input_finite(in); }
  bool unit_quaternions() const noexcept {
    const Quat<S>* qs[3] = {&in.left.q, &in.right.q, &in.object.q};
    for (const Quat<S>* q : qs) {
      const S dev = q->norm() - S(1);
      if (dev > lim.unit_tolerance || dev < -lim.unit_tolerance) return false;
    }
    return true;
  }
  S t() const noexcept { return in.t; }
  bool jumps_from(S last) const noexcept { return in.t - last > lim.max_time_step; }
  const Pose<S>& normalise() noexcept {
    left.p = in.left.p;
    left.q = in.left.q.normalized();
    right.p = in.right.p;
    right.q = in.right.q.normalized();
    object.p = in.object.p;
    object.q = in.object.q.normalized();
    return object;
  }
  bool object_jumped(const Pose<S>& now, const Pose<S>& last) const noexcept {
    const S dp = (now.p - last.p).norm();
    const S da = quat_angle(now.q, last.q);
    return dp > lim.object_jump_pos || da > lim.object_jump_angle;
  }
  int settle_ticks() const noexcept { return lim.object_settle_ticks; }

  Status command() noexcept {
    S xi[bimanual::D - 1];
    // Past the trained time range the attractors are the range's end (the task
    // finished: hold the goal); time_clamped is not a fault.
    const Status st = regress_bimanual(m, ws, in.t, left, right, object, xi, cov);
    bool ok = outputs_valid(st);
    for (int i = 0; ok && i < bimanual::D - 1; ++i) ok = std::isfinite(xi[i]);
    if (!ok) return outputs_valid(st) ? Status::numerical_failure : st;
    ArmOutput<S>* arm[2] = {&out.left, &out.right};
    const ArmMeasurement<S>* meas[2] = {&in.left, &in.right};
    const Quat<S> qm[2] = {left.q, right.q};
    for (int a = 0; a < 2; ++a) {
      const int base = a == 0 ? bimanual::kLeftPos - 1 : bimanual::kRightPos - 1;
      const Vec3<S> xh(xi[base], xi[base + 1], xi[base + 2]);
      const Quat<S> eh(xi[base + 3], xi[base + 4], xi[base + 5], xi[base + 6]);
      arm[a]->attractor_p = xh;
      arm[a]->attractor_q = eh;
      arm[a]->acc_lin = position_command(m.gains[a], xh, meas[a]->p, meas[a]->v);
      arm[a]->acc_ang = orientation_command(m.gains[a], eh, qm[a], meas[a]->w);
      ok = ok && arm[a]->acc_lin.allFinite() && arm[a]->acc_ang.allFinite();
    }
    if (!ok) {
      if constexpr (kWithCovariance<Cov>)
        if (cov != nullptr) cov->valid = false;
      return Status::numerical_failure;
    }
    return st;
  }
  /// The attractor guard (docs/runtime.md "Attractor guard"): per arm, a
  /// step from the held attractor longer than speed dt, or a turn larger than
  /// rate dt (|held . e^| < cos(rate dt / 2)), is cut to that length along
  /// the segment, or to that angle along the geodesic (held * (cos h, sin h u),
  /// u the axis of conj(held) e^); the commands follow the limited attractor.
  bool limit(const Pose<S>* held, S last) noexcept {
    const S dt = in.t - last;
    bool any = false;
    ArmOutput<S>* arm[2] = {&out.left, &out.right};
    const ArmMeasurement<S>* meas[2] = {&in.left, &in.right};
    const Quat<S>* qm[2] = {&left.q, &right.q};
    for (int a = 0; a < 2; ++a) {
      const S vmax = lim.max_attractor_speed[a], wmax = lim.max_attractor_rate[a];
      bool limited = false;
      if (vmax > S(0) && vmax < std::numeric_limits<S>::infinity()) {
        const Vec3<S> step = arm[a]->attractor_p - held[a].p;
        const S n2 = step.squaredNorm(), b = vmax * dt;
        if (n2 > b * b) {
          arm[a]->attractor_p = held[a].p + step * (b / std::sqrt(n2));
          limited = true;
        }
      }
      const S half = wmax * dt / S(2);
      if (wmax > S(0) && half < S(1.5707963267948966)) {
        const S c = std::cos(half), d = held[a].q.dot(arm[a]->attractor_q);
        if ((d < S(0) ? -d : d) < c) {
          const Quat<S> rel = qmul(qconj(held[a].q), d < S(0) ? Quat<S>(-arm[a]->attractor_q) : arm[a]->attractor_q);
          const Vec3<S> v = rel.template tail<3>();
          const S vn = v.norm();
          Quat<S> step = quat_identity<S>();  // vn = 0: no axis, no turn
          if (vn > S(0)) {
            const S sh = std::sin(half) / vn;
            step = Quat<S>(c, sh * v[0], sh * v[1], sh * v[2]);
          }
          arm[a]->attractor_q = qmul(held[a].q, step).normalized();
          limited = true;
        }
      }
      if (!limited) continue;
      any = true;
      arm[a]->acc_lin = position_command(m.gains[a], arm[a]->attractor_p, meas[a]->p, meas[a]->v);
      arm[a]->acc_ang = orientation_command(m.gains[a], arm[a]->attractor_q, *qm[a], meas[a]->w);
    }
    // The covariance is the regressed attractor's, not the limited one's.
    if constexpr (kWithCovariance<Cov>)
      if (any && cov != nullptr) cov->valid = false;
    return any;
  }
  Pose<S> attractor(int a) const noexcept {
    const ArmOutput<S>& o = a == 0 ? out.left : out.right;
    Pose<S> h;
    h.p = o.attractor_p;
    h.q = o.attractor_q;
    return h;
  }
  Status accept(Status st) noexcept {
    out.status = st;
    return st;
  }

  /// Safe output: hold the last valid attractor (else the measured pose if
  /// usable, else the origin/identity), damping only.
  void safe_output(const Pose<S>* held, Status st) noexcept {
    const ArmMeasurement<S>* meas[2] = {&in.left, &in.right};
    ArmOutput<S>* arm[2] = {&out.left, &out.right};
    for (int a = 0; a < 2; ++a) {
      if (held != nullptr) {
        arm[a]->attractor_p = held[a].p;
        arm[a]->attractor_q = held[a].q;
      } else {
        arm[a]->attractor_p = meas[a]->p.allFinite() ? meas[a]->p : Vec3<S>::Zero();
        const S n = meas[a]->q.allFinite() ? meas[a]->q.norm() : S(0);
        arm[a]->attractor_q =
            n > S(kSafeQuatNormLo) && n < S(kSafeQuatNormHi) ? Quat<S>(meas[a]->q / n) : quat_identity<S>();
      }
      if (m.loaded()) {
        arm[a]->acc_lin = -(m.gains[a].kv.array() * finite_or_zero(meas[a]->v).array()).matrix();
        arm[a]->acc_ang = -(m.gains[a].kw.array() * finite_or_zero(meas[a]->w).array()).matrix();
        if (!arm[a]->acc_lin.allFinite()) arm[a]->acc_lin.setZero();
        if (!arm[a]->acc_ang.allFinite()) arm[a]->acc_ang.setZero();
      } else {
        arm[a]->acc_lin.setZero();
        arm[a]->acc_ang.setZero();
      }
    }
    out.status = st;
  }
};

}  // namespace rt

/// One control tick (see the file comment), through the fault state machine
/// of fault_state.hpp (its precedence and recovery). Without a fault: ok, or
/// time_clamped when t is outside the model's trained range (attractors at the
/// nearest end of the range; valid outputs, not a fault). With cov (opt-in)
/// the attractors' covariance too (covariance.hpp); cov->valid only after a
/// tick with valid outputs.
template <class S, int D_MAX, int K_MAX, int P_MAX, class Cov = NoCovariance>
inline Status tick(const Model<S, D_MAX, K_MAX, P_MAX>& m, Workspace<S, K_MAX>& ws,
                   const TickInput<S>& in, TickOutput<S>& out, const FaultLimits<S>& lim = FaultLimits<S>{},
                   Cov cov = Cov{}) noexcept {
  if constexpr (kWithCovariance<Cov>)
    if (cov != nullptr) cov->valid = false;
  rt::TickSteps<S, D_MAX, K_MAX, P_MAX, Cov> steps{m, ws, in, out, lim, cov, {}, {}, {}};
  return ws.fault.run(steps);
}

/// Model + Workspace + fault limits for one bimanual reproduction (D = 15).
/// About sizeof(Reproducer) bytes of static storage; no heap.
template <class S, int K_MAX, int P_MAX>
class Reproducer {
 public:
  using ModelType = Model<S, bimanual::D, K_MAX, P_MAX>;
  using WorkspaceType = Workspace<S, K_MAX>;

  /// Validates and precomputes; refuses non-bimanual files (bad_schema).
  /// Starts a new reproduction; on refusal no model is loaded (ticks:
  /// no_model). To replace a running model use swap().
  /// The model's attractor bounds replace limits()' (0 for a version-1 file: no guard).
  Status load(const std::uint8_t* bytes, std::size_t size,
              ReproductionOrder order = ReproductionOrder::product_then_gmr) noexcept {
    ws_.reset();
    model_.unload();
    ModelView v;
    const Status vst = rt::validate_bimanual_file<S, K_MAX, P_MAX>(bytes, size, true, v);
    if (vst != Status::ok) return vst;
    const Status st = model_.load(v, order);
    if (st == Status::ok) set_bounds(v);
    return st;
  }
  /// Model swap at run time: an accepted file starts a new reproduction on
  /// it (as load()); a refused one returns the reader's status (the swap was
  /// refused) and leaves the current model and reproduction running
  /// untouched, because the file is validated by read_model (the same checks,
  /// in S arithmetic) before the current model is overwritten. Only if that
  /// validation passes and the precomputation still fails is the model left
  /// unloaded (no_model). load() and swap() take a file as accept_model.hpp
  /// describes.
  Status swap(const std::uint8_t* bytes, std::size_t size,
              ReproductionOrder order = ReproductionOrder::product_then_gmr) noexcept {
    ModelView v;
    const Status vst = rt::validate_bimanual_file<S, K_MAX, P_MAX>(bytes, size, true, v);
    if (vst != Status::ok) return vst;
    ws_.reset();
    const Status st = model_.load(v, order);
    if (st == Status::ok) set_bounds(v);
    return st;
  }
  /// No model: every tick is no_model (safe output; ControlLoop damps it).
  void unload() noexcept {
    model_.unload();
    ws_.reset();
  }
  Status tick(const TickInput<S>& in, TickOutput<S>& out) noexcept { return bipose::tick(model_, ws_, in, out, limits_); }
  /// The same tick, plus the attractors' covariance into cov (covariance.hpp).
  Status tick(const TickInput<S>& in, TickOutput<S>& out, CovarianceWorkspace<S, K_MAX>& cov) noexcept {
    return bipose::tick(model_, ws_, in, out, limits_, &cov);
  }
  /// The time weights' floor relative to the largest weight
  /// (Model::set_time_weight_floor; default epsilon): 0 forms every component
  /// on every tick. Kept across load() and swap().
  void set_time_weight_floor(S relative) noexcept { model_.set_time_weight_floor(relative); }
  /// New reproduction (time restarts, caches and held attractor forgotten).
  void reset() noexcept { ws_.reset(); }
  bool loaded() const noexcept { return model_.loaded(); }

  const ModelType& model() const noexcept { return model_; }
  WorkspaceType& workspace() noexcept { return ws_; }
  /// The tick's fault thresholds; load() and swap() set the attractor bounds from the file.
  FaultLimits<S>& limits() noexcept { return limits_; }

 private:
  void set_bounds(const ModelView& v) noexcept {
    for (int a = 0; a < 2; ++a) {
      limits_.max_attractor_speed[a] = v.attractor_bound_as<S>(a, false);
      limits_.max_attractor_rate[a] = v.attractor_bound_as<S>(a, true);
    }
  }

  ModelType model_;
  WorkspaceType ws_;
  FaultLimits<S> limits_;
};

}  // namespace bipose
