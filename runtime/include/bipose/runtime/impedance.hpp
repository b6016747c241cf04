// Variable impedance from the regressed covariance (opt-in; docs/runtime.md
// "Variable impedance"). Fixed gains (the model's, eqs. 5 and 7) stay the
// default; ImpedanceReproducer with variable gains off runs exactly
// Reproducer::tick.
//
// Policy, per arm and per part (translation: covariance.hpp's pos;
// rotation: its tangent-space rot), with the part's range [k_min, k_max]
// [1/s^2] and reference deviation sigma_ref [m or rad]:
//   Sigma = V diag(l) V^T                     (Jacobi, bounded sweeps)
//   k_i   = clamp(k_max sigma_ref^2 / l_i, k_min, k_max)   (stiffness ~ precision)
//   K*    = V diag(k) V^T                     the target
//   K_n   = K_{n-1} + s (K* - K_{n-1}),  s in [0, 1] the largest with
//           K_n <= (1 + r) K_{n-1},  r = rate_fraction gamma h   (the rate bound)
//   D_n   = U diag(2 zeta sqrt(kappa)) U^T,  K_n = U diag(kappa) U^T
//   reference r: the unit-mass system of eqs. (5), (7) with the model's fixed
//           gains, driven by the attractors, integrated once per tick from
//           the measured state (what the arm does with fixed gains, undisturbed)
//   acc_lin = a_r + K_pos (x_r - x) + D_pos (v_r - v)
//   acc_ang = alpha_r + K_rot 2 log(e_r * e-bar) + D_rot (w_r - w)
// The attractors are learned for the fixed gains (eqs. 6, 8), so only the
// deviation from the reference meets the variable gains; undisturbed, the arm
// moves exactly as with fixed gains.
// gamma = 2 zeta sqrt(k_min) / (1 + 2 zeta^2) [1/s] (derivation in
// docs/runtime.md: a strict Lyapunov function of the error dynamics exists
// while dK/dt <= gamma K); h the control period. K_n is a convex combination
// of matrices with spectra in [k_min, k_max], so it is symmetric positive
// definite with its spectrum there (its eigenvalues are clamped to it again
// against rounding). Any numerical fault (non-finite or absurd covariance, a
// non-converged eigen-decomposition, a non-finite command) keeps the tick's
// fixed-gain output and reports GainSource::fallback_numerical; a runtime
// fault keeps the tick's safe output (fallback_runtime).
// The default staged policy spreads this over ticks (ImpedanceConfig::staged;
// docs/runtime.md "Variable impedance"); staged = false runs it every tick.
// No heap, no exceptions, bounded loops, noexcept.
#pragma once

#include <cmath>
#include <cstdint>
#include <limits>

#include "bipose/core/attractor.hpp"
#include "bipose/core/quaternion.hpp"
#include "bipose/core/status.hpp"
#include "bipose/runtime/covariance.hpp"
#include "bipose/core/linalg.hpp"
#include "bipose/runtime/reproducer.hpp"
#include "bipose/runtime/types.hpp"

namespace bipose {

/// Symmetric 3 x 3 eigen-decomposition A = V diag(l) V^T by cyclic Jacobi
/// rotations on the symmetric part of A (at most kJacobiSweeps sweeps; a
/// symmetric 3 x 3 converges quadratically, in 3 to 5 sweeps). V is
/// orthogonal (a product of plane rotations). False on a non-finite input or
/// no convergence.
constexpr int kJacobiSweeps = 16;
template <class S>
inline bool symmetric_eigen3(const Mat3<S>& A, Vec3<S>& l, Mat3<S>& V) noexcept {
  Mat3<S> a = S(0.5) * (A + A.transpose());
  V.setIdentity();
  if (!a.allFinite()) return false;
  const S eps = std::numeric_limits<S>::epsilon();
  const S fro2 = a.squaredNorm();
  if (!std::isfinite(fro2)) return false;
  constexpr int P[3] = {0, 0, 1}, Q[3] = {1, 2, 2};
  for (int sweep = 0; sweep <= kJacobiSweeps; ++sweep) {
    const S off = a(0, 1) * a(0, 1) + a(0, 2) * a(0, 2) + a(1, 2) * a(1, 2);
    if (off <= eps * eps * fro2) {
      l = a.diagonal();
      return l.allFinite() && V.allFinite();
    }
    if (sweep == kJacobiSweeps) break;
    for (int i = 0; i < 3; ++i) {
      const int p = P[i], q = Q[i];
      const S apq = a(p, q);
      if (apq == S(0)) continue;
      const S theta = (a(q, q) - a(p, p)) / (S(2) * apq);
      const S t = (theta >= S(0) ? S(1) : S(-1)) / (std::fabs(theta) + std::sqrt(theta * theta + S(1)));
      const S c = S(1) / std::sqrt(t * t + S(1)), s = t * c;
      // a <- G^T a G and V <- V G for the plane rotation G (G_pp = G_qq = c,
      // G_pq = s, G_qp = -s), in place: only rows and columns p, q change.
      for (int r = 0; r < 3; ++r) {
        const S arp = a(r, p), arq = a(r, q);
        a(r, p) = c * arp - s * arq;
        a(r, q) = s * arp + c * arq;
        const S vrp = V(r, p), vrq = V(r, q);
        V(r, p) = c * vrp - s * vrq;
        V(r, q) = s * vrp + c * vrq;
      }
      for (int k = 0; k < 3; ++k) {
        const S apk = a(p, k), aqk = a(q, k);
        a(p, k) = c * apk - s * aqk;
        a(q, k) = s * apk + c * aqk;
      }
      a(p, q) = S(0);
      a(q, p) = S(0);
    }
  }
  return false;
}

/// V diag(d) V^T for a 3 x 3 V, exactly symmetric (each entry formed once).
template <class S>
inline Mat3<S> from_eigen3(const Mat3<S>& V, const Vec3<S>& d) noexcept {
  Mat3<S> R;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j <= i; ++j) {
      const S v = V(i, 0) * d[0] * V(j, 0) + V(i, 1) * d[1] * V(j, 1) + V(i, 2) * d[2] * V(j, 2);
      R(i, j) = v;
      R(j, i) = v;
    }
  return R;
}

/// One part's range: stiffness [k_min, k_max] [1/s^2] and the deviation
/// sigma_ref [m or rad] at which the stiffness reaches k_max.
template <class S>
struct StiffnessRange {
  S k_min, k_max, sigma_ref;
};

/// Parameters of the gain policy (a runtime config: the model file does not change).
template <class S>
struct ImpedanceConfig {
  StiffnessRange<S> pos[2] = {{S(100), S(1000), S(0.005)}, {S(100), S(1000), S(0.005)}};  ///< left, right
  StiffnessRange<S> rot[2] = {{S(50), S(500), S(0.05)}, {S(50), S(500), S(0.05)}};
  S zeta = S(1);              ///< damping ratio
  S period = S(0.001);        ///< control period h [s]
  S rate_fraction = S(0.9);   ///< fraction of the derived rate bound gamma used, (0, 1]
  S max_variance = S(1e4);    ///< a covariance entry above it [m^2, rad^2] is a numerical fault
  /// Staged policy (the default): one part's gains every kStagedEvery ticks,
  /// in turn, from a covariance whose per-component blocks are refreshed one
  /// component per tick; false recomputes every part from this tick's exact
  /// covariance at every tick.
  bool staged = true;
};

/// The staged policy updates one part every kStagedEvery ticks, the four
/// parts in turn (left translation, left rotation, right translation, right
/// rotation: the order of the covariance blocks), so each part every
/// kStagedInterval ticks (8 ms at 1 kHz).
constexpr int kStagedParts = 4;
constexpr int kStagedEvery = 2;
constexpr int kStagedInterval = kStagedParts * kStagedEvery;

/// The derived rate bound gamma [1/s] of a part (file comment).
template <class S>
inline S stiffness_rate_bound(const StiffnessRange<S>& r, S zeta) noexcept {
  return S(2) * zeta * std::sqrt(r.k_min) / (S(1) + S(2) * zeta * zeta);
}

/// ok, or bad_argument for a range outside GainRange (core/attractor.hpp),
/// k_min > k_max, or a non-positive / non-finite parameter.
template <class S>
inline Status validate(const ImpedanceConfig<S>& c) noexcept {
  for (int a = 0; a < 2; ++a) {
    const StiffnessRange<S>* parts[2] = {&c.pos[a], &c.rot[a]};
    for (int p = 0; p < 2; ++p) {
      const StiffnessRange<S>& r = *parts[p];
      const int g = p == 0 ? 0 : 2;  // GainRange index of Kp / Ko
      if (!GainRange<S>::contains(g, r.k_min) || !GainRange<S>::contains(g, r.k_max) || !(r.k_min <= r.k_max))
        return Status::bad_argument;
      if (!(r.sigma_ref > S(0)) || !std::isfinite(r.sigma_ref)) return Status::bad_argument;
    }
  }
  if (!(c.zeta > S(0) && c.zeta <= S(100))) return Status::bad_argument;
  if (!(c.period > S(0) && c.period <= S(1))) return Status::bad_argument;
  if (!(c.rate_fraction > S(0) && c.rate_fraction <= S(1))) return Status::bad_argument;
  if (!(c.max_variance > S(0)) || !std::isfinite(c.max_variance)) return Status::bad_argument;
  return Status::ok;
}

/// Where a tick's gains came from.
enum class GainSource : std::uint8_t {
  fixed,               ///< variable gains off: the model's gains (Reproducer::tick)
  variable,            ///< the policy's
  fallback_numerical,  ///< policy fault: the tick's fixed-gain output went out
  fallback_runtime,    ///< runtime fault: the tick's safe output (damping only, fixed gains)
};

constexpr const char* gain_source_name(GainSource s) noexcept {
  switch (s) {
    case GainSource::fixed: return "fixed";
    case GainSource::variable: return "variable";
    case GainSource::fallback_numerical: return "fallback_numerical";
    case GainSource::fallback_runtime: return "fallback_runtime";
  }
  return "unknown";
}

/// One part's gains: stiffness K, damping D (symmetric 3 x 3), K's eigenvalues (ascending).
template <class S>
struct PartGains {
  Mat3<S> K = Mat3<S>::Zero(), D = Mat3<S>::Zero();
  Vec3<S> k = Vec3<S>::Zero();
  bool rate_limited = false;
};

/// The gains of a tick: [arm][0 translation, 1 rotation].
template <class S>
struct ImpedanceOutput {
  PartGains<S> part[2][2];
  GainSource source = GainSource::fixed;
};

/// The policy's memory: the previous tick's stiffness per arm and part, and
/// the reference motion per arm: the unit-mass system of eqs. (5) and (7)
/// with the model's fixed gains, driven by the attractors (what the arm does
/// with fixed gains when nothing disturbs it), integrated once per tick.
template <class S>
struct ImpedanceState {
  PartGains<S> g[2][2];  ///< the gains applied last, per arm and part
  bool have[2][2] = {{false, false}, {false, false}};
  ArmMeasurement<S> ref[2];  ///< the reference's p, q, v, w per arm
  bool have_ref = false;     ///< false: the next variable tick starts the reference at the measured state
  // Staged policy: the next part (0..3) and component (0..K-1) to update,
  // and whether every component's blocks have been refreshed since the start.
  int stage_part = 0, stage_component = 0, stage_tick = 0;
  bool stage_warm = false;
  void restart_stage() noexcept {
    stage_part = 0;
    stage_component = 0;
    stage_tick = 0;
    stage_warm = false;
  }
  void reset() noexcept {
    for (auto& a : have)
      for (bool& h : a) h = false;
    have_ref = false;
    restart_stage();
  }
};

namespace rt {

template <class S>
inline Vec3<S> sorted3(Vec3<S> v) noexcept {
  for (int i = 0; i < 2; ++i)
    for (int j = 0; j < 2 - i; ++j)
      if (v[j] > v[j + 1]) {
        const S t = v[j];
        v[j] = v[j + 1];
        v[j + 1] = t;
      }
  return v;
}

/// g from K = U diag(kappa) U^T: kappa clamped to the range (against
/// rounding), D = U diag(2 zeta sqrt(kappa)) U^T.
template <class S>
inline void set_part(const StiffnessRange<S>& r, S zeta, const Mat3<S>& U, Vec3<S> kappa, PartGains<S>& g) noexcept {
  Vec3<S> d;
  for (int i = 0; i < 3; ++i) {
    kappa[i] = kappa[i] < r.k_min ? r.k_min : (kappa[i] > r.k_max ? r.k_max : kappa[i]);
    d[i] = S(2) * zeta * std::sqrt(kappa[i]);
  }
  g.K = from_eigen3(U, kappa);  // exactly symmetric; finite: U orthogonal, kappa in the range
  g.D = from_eigen3(U, d);
  g.k = sorted3(kappa);
}

/// The policy for one part (file comment): from the covariance sigma and the
/// previous stiffness (if any) to g. False on any numerical fault.
template <class S>
inline bool part_gains(const StiffnessRange<S>& r, S zeta, S rate, S max_variance, const Mat3<S>& sigma,
                       const Mat3<S>* prev, PartGains<S>& g) noexcept {
  for (int i = 0; i < 9; ++i)  // NaN fails the comparison
    if (!(std::fabs(sigma.data()[i]) <= max_variance)) return false;
  Vec3<S> l;
  Mat3<S> V;
  if (!symmetric_eigen3(sigma, l, V)) return false;
  // A covariance is positive semi-definite: a clearly negative eigenvalue is a fault.
  const S tol = S(64) * std::numeric_limits<S>::epsilon() * (std::fabs(l[0]) + std::fabs(l[1]) + std::fabs(l[2]));
  const S c = r.k_max * r.sigma_ref * r.sigma_ref;
  Vec3<S> k;
  for (int i = 0; i < 3; ++i) {
    if (l[i] < -tol) return false;
    // Zero variance (or rounding below it): the precision is unbounded, k_max.
    const S ki = l[i] > S(0) ? c / l[i] : r.k_max;
    k[i] = ki < r.k_min ? r.k_min : (ki > r.k_max ? r.k_max : ki);  // NaN-free: l[i] finite, c > 0
  }
  const Mat3<S> Kt = from_eigen3(V, k);
  g.rate_limited = false;
  if (prev != nullptr) {
    // Largest s with s (K* - K_p) <= r K_p: s mu_max <= r, mu_max the largest
    // eigenvalue of X = L^-1 (K* - K_p) L^-T, K_p = L L^T. When r I - X is
    // positive definite (its Cholesky factor exists), s = 1 and K* goes out
    // as it is, from its own eigen-decomposition: the rate bound costs one
    // 3 x 3 factorisation in the common case.
    S Lf[la::packed_size(3)], inv_diag[3];
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j <= i; ++j) Lf[la::pidx(i, j)] = (*prev)(i, j);
    if (!la::cholesky<3>(Lf, 3, inv_diag)) return false;
    const Mat3<S> dK = Kt - *prev;
    Mat3<S> Y;  // Y = L^-1 dK, then X = L^-1 Y^T (= L^-1 dK L^-T, dK symmetric)
    for (int cidx = 0; cidx < 3; ++cidx) {
      S col[3] = {dK(0, cidx), dK(1, cidx), dK(2, cidx)};
      la::forward<3>(Lf, inv_diag, 3, col);
      for (int i = 0; i < 3; ++i) Y(i, cidx) = col[i];
    }
    Mat3<S> X;
    for (int cidx = 0; cidx < 3; ++cidx) {
      S col[3] = {Y(cidx, 0), Y(cidx, 1), Y(cidx, 2)};
      la::forward<3>(Lf, inv_diag, 3, col);
      for (int i = 0; i < 3; ++i) X(i, cidx) = col[i];
    }
    S R[la::packed_size(3)], inv_r[3];
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j <= i; ++j) R[la::pidx(i, j)] = (i == j ? rate : S(0)) - S(0.5) * (X(i, j) + X(j, i));
    if (!la::cholesky<3>(R, 3, inv_r)) {
      Vec3<S> mu;
      Mat3<S> W;
      if (!symmetric_eigen3(X, mu, W)) return false;
      const S mu_max = mu.maxCoeff();
      if (mu_max > rate) {
        const Mat3<S> K = *prev + (rate / mu_max) * dK;
        g.rate_limited = true;
        Vec3<S> kappa;
        Mat3<S> U;
        if (!symmetric_eigen3(K, kappa, U)) return false;
        set_part(r, zeta, U, kappa, g);
        return true;
      }
    }
  }
  set_part(r, zeta, V, k, g);
  return true;
}

template <class S>
inline PartGains<S> fixed_part(const Vec3<S>& k, const Vec3<S>& d) noexcept {
  PartGains<S> g;
  g.K = k.asDiagonal();
  g.D = d.asDiagonal();
  g.k = sorted3(k);
  return g;
}

/// The staged policy's gains for a part not yet computed: the fixed
/// stiffness clamped into the part's range, D = 2 zeta sqrt(K).
template <class S>
inline PartGains<S> clamped_part(const StiffnessRange<S>& r, S zeta, const Vec3<S>& k_fixed) noexcept {
  Vec3<S> k, d;
  for (int i = 0; i < 3; ++i) {
    k[i] = k_fixed[i] < r.k_min ? r.k_min : (k_fixed[i] > r.k_max ? r.k_max : k_fixed[i]);
    d[i] = S(2) * zeta * std::sqrt(k[i]);
  }
  return fixed_part(k, d);
}

}  // namespace rt

/// Applies the policy after a tick computed with covariance cov: on success
/// overwrites out's accelerations with the variable-gain commands and
/// returns variable; otherwise leaves out as the tick wrote it (fixed gains,
/// or the safe output) and returns the fallback. io gets the gains that went
/// out; st the stiffness history (set to the fixed gains on a fallback, so the
/// next variable tick is rate-limited from what was applied).
/// update: bit 2a + p recomputes part p of arm a from cov (the covariance
/// block of the same index); the other parts keep their last gains (the
/// range-clamped fixed ones before their first update). stride: ticks
/// between two updates of a part, which scales the per-update rate bound.
template <class S, int K_MAX>
inline GainSource apply_variable_impedance(const ImpedanceConfig<S>& cfg, ImpedanceState<S>& st,
                                           const ArmGains<S> (&fixed)[2], const CovarianceWorkspace<S, K_MAX>& cov,
                                           const TickInput<S>& in, TickOutput<S>& out, ImpedanceOutput<S>& io,
                                           unsigned update = 0xFu, int stride = 1) noexcept {
  auto fallback = [&](GainSource src) noexcept {
    st.have_ref = false;  // the fixed-gain command went out: restart the reference from the arm
    for (int a = 0; a < 2; ++a) {
      io.part[a][0] = rt::fixed_part(fixed[a].kp, fixed[a].kv);
      io.part[a][1] = rt::fixed_part(fixed[a].ko, fixed[a].kw);
      for (int p = 0; p < 2; ++p) {
        st.g[a][p] = io.part[a][p];
        st.have[a][p] = true;
      }
    }
    io.source = src;
    return src;
  };
  if (!outputs_valid(out.status)) return fallback(GainSource::fallback_runtime);
  if (!cov.valid) return fallback(GainSource::fallback_numerical);
  const ArmMeasurement<S>* meas[2] = {&in.left, &in.right};
  ArmOutput<S>* arm[2] = {&out.left, &out.right};
  PartGains<S>(&g)[2][2] = st.g;  // updated in place: a fallback overwrites every part
  Vec3<S> acc_lin[2], acc_ang[2], ref_a[2], ref_al[2];
  ArmMeasurement<S> ref[2] = {st.ref[0], st.ref[1]};
  for (int a = 0; a < 2; ++a) {
    const StiffnessRange<S>* ranges[2] = {&cfg.pos[a], &cfg.rot[a]};
    const Mat3<S>* sig[2] = {&cov.arm[a].pos, &cov.arm[a].rot};
    const Vec3<S>* k_fixed[2] = {&fixed[a].kp, &fixed[a].ko};
    for (int p = 0; p < 2; ++p) {
      if (((update >> (2 * a + p)) & 1u) == 0) {
        if (!st.have[a][p]) g[a][p] = rt::clamped_part(*ranges[p], cfg.zeta, *k_fixed[p]);
        continue;
      }
      const S rate = cfg.rate_fraction * stiffness_rate_bound(*ranges[p], cfg.zeta) * cfg.period * S(stride);
      PartGains<S> ng;
      if (!rt::part_gains(*ranges[p], cfg.zeta, rate, cfg.max_variance, *sig[p],
                          st.have[a][p] ? &g[a][p].K : nullptr, ng))
        return fallback(GainSource::fallback_numerical);
      g[a][p] = ng;
      st.have[a][p] = true;
    }
    const Quat<S> qm = meas[a]->q.normalized();
    if (!st.have_ref) {
      ref[a] = *meas[a];
      ref[a].q = qm;
    }
    // The reference's acceleration (fixed gains toward the attractor), plus
    // the variable impedance on the arm's deviation from the reference: with
    // no disturbance the arm moves as with fixed gains (the attractors were
    // learned for them, eqs. 6 and 8); a push meets K and D.
    ref_a[a] = position_command(fixed[a], arm[a]->attractor_p, ref[a].p, ref[a].v);
    ref_al[a] = orientation_command(fixed[a], arm[a]->attractor_q, ref[a].q, ref[a].w);
    acc_lin[a] = ref_a[a] + g[a][0].K * (ref[a].p - meas[a]->p) + g[a][0].D * (ref[a].v - meas[a]->v);
    acc_ang[a] = ref_al[a] + g[a][1].K * quat_error(ref[a].q, qm) + g[a][1].D * (ref[a].w - meas[a]->w);
    if (!acc_lin[a].allFinite() || !acc_ang[a].allFinite()) return fallback(GainSource::fallback_numerical);
  }
  // Advance the reference by one period (semi-implicit Euler; w in W, so the
  // rotation multiplies from the left).
  const S h = cfg.period;
  for (int a = 0; a < 2; ++a) {
    ArmMeasurement<S>& r = st.ref[a];
    r.v = ref[a].v + h * ref_a[a];
    r.p = ref[a].p + h * r.v;
    r.w = ref[a].w + h * ref_al[a];
    r.q = qmul(qexp<S>(S(0.5) * h * r.w), ref[a].q).normalized();
  }
  st.have_ref = true;
  for (int a = 0; a < 2; ++a) {
    arm[a]->acc_lin = acc_lin[a];
    arm[a]->acc_ang = acc_ang[a];
    for (int p = 0; p < 2; ++p) io.part[a][p] = g[a][p];
  }
  io.source = GainSource::variable;
  return io.source;
}

/// Reproducer + covariance + gain policy. Variable gains off (the default):
/// tick() is Reproducer::tick, bit for bit. On: the tick with covariance,
/// then apply_variable_impedance. Same Status as the tick (the gain source
/// is separate: gain_source(), impedance()).
template <class S, int K_MAX, int P_MAX>
class ImpedanceReproducer {
 public:
  using ReproducerType = Reproducer<S, K_MAX, P_MAX>;

  Status load(const std::uint8_t* bytes, std::size_t size,
              ReproductionOrder order = ReproductionOrder::product_then_gmr) noexcept {
    state_.reset();
    return rep_.load(bytes, size, order);
  }
  /// bad_argument (and the configuration unchanged) for an invalid config.
  Status configure(const ImpedanceConfig<S>& c) noexcept {
    const Status s = validate(c);
    if (s == Status::ok) {
      cfg_ = c;
      state_.reset();
    }
    return s;
  }
  void set_variable(bool on) noexcept {
    variable_ = on;
    state_.reset();
  }
  bool variable() const noexcept { return variable_; }

  Status tick(const TickInput<S>& in, TickOutput<S>& out) noexcept {
    if (!variable_) {
      io_.source = GainSource::fixed;
      return rep_.tick(in, out);
    }
    if (!cfg_.staged) {
      cov_.blocks = 0xFu;
      cov_.component = -1;
      const Status s = rep_.tick(in, out, cov_);
      apply_variable_impedance(cfg_, state_, rep_.model().gains, cov_, in, out, io_);
      return s;
    }
    // Staged: this tick refreshes one component's conditional blocks
    // (product_then_gmr; the others' are from the last K - 1 ticks) and,
    // every kStagedEvery ticks, updates one part from its block. Until every
    // component has been refreshed once, no part is updated.
    ImpedanceState<S>& st = state_;
    const bool per_component = rep_.model().order == ReproductionOrder::product_then_gmr;
    const int K = rep_.model().K;
    if (!per_component) st.stage_warm = true;
    const bool warm = st.stage_warm || st.stage_component == K - 1;
    cov_.component = per_component ? st.stage_component : -1;
    const bool update = warm && st.stage_tick == 0;
    cov_.blocks = update ? 1u << st.stage_part : 0u;
    const Status s = rep_.tick(in, out, cov_);
    const GainSource src =
        apply_variable_impedance(cfg_, st, rep_.model().gains, cov_, in, out, io_, cov_.blocks, kStagedInterval);
    if (src != GainSource::variable) {
      st.restart_stage();  // the cached component blocks may be from a faulty tick
    } else {
      st.stage_component = st.stage_component + 1 == K ? 0 : st.stage_component + 1;
      st.stage_warm = warm;
      if (update) st.stage_part = (st.stage_part + 1) % kStagedParts;
      if (warm) st.stage_tick = (st.stage_tick + 1) % kStagedEvery;
    }
    return s;
  }
  void reset() noexcept {
    rep_.reset();
    state_.reset();
  }
  bool loaded() const noexcept { return rep_.loaded(); }

  ReproducerType& reproducer() noexcept { return rep_; }
  const ImpedanceConfig<S>& config() const noexcept { return cfg_; }
  const ImpedanceOutput<S>& impedance() const noexcept { return io_; }
  GainSource gain_source() const noexcept { return io_.source; }
  const CovarianceWorkspace<S, K_MAX>& covariance() const noexcept { return cov_; }

 private:
  ReproducerType rep_;
  CovarianceWorkspace<S, K_MAX> cov_;
  ImpedanceConfig<S> cfg_;
  ImpedanceState<S> state_;
  ImpedanceOutput<S> io_;
  bool variable_ = false;
};

}  // namespace bipose
