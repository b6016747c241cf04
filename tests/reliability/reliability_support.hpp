// Helpers of the reliability tests (docs/reliability.md): random valid
// bimanual models with wide parameter ranges (near-singular covariances,
// random gains, K and P drawn), random tick inputs from nominal to hostile,
// and output checks. Independent of the other rooms' test helpers.
#pragma once

#include <Eigen/Dense>
#include <cmath>
#include <cstdint>
#include <limits>
#include <random>
#include <vector>

#include "bipose/core/attractor.hpp"
#include "bipose/core/model_file.hpp"
#include "bipose/core/quaternion.hpp"
#include "bipose/runtime/types.hpp"
#include "bipose/testkit/model_factory.hpp"
#include "bipose/testkit/output_checks.hpp"
#include "bipose/testkit/random_draws.hpp"
#include "tick_input.hpp"

namespace bipose_rel {

using namespace bipose;

inline double uni(std::mt19937_64& g, double lo, double hi) { return std::uniform_real_distribution<double>(lo, hi)(g); }
inline int uint_in(std::mt19937_64& g, int lo, int hi) { return std::uniform_int_distribution<int>(lo, hi)(g); }
inline bool chance(std::mt19937_64& g, double p) { return uni(g, 0.0, 1.0) < p; }

using bipose_test::random_quat;

/// A random rotation by `angle` about a random axis, times q.
inline Quat<double> rotate_by(std::mt19937_64& g, const Quat<double>& q, double angle) {
  std::normal_distribution<double> n(0.0, 1.0);
  Vec3<double> ax(n(g), n(g), n(g));
  ax.normalize();
  return qmul(qexp<double>(Vec3<double>(0.5 * angle * ax)), q);
}

struct ModelSpec {
  int K = 1, P = 1;
  bool near_singular = false;
  bool f32 = false;
};

/// Random SPD n x n with eigenvalues log-uniform in [lo, hi] (a few at `tiny`
/// when near_singular), time variance var_t.
inline Eigen::MatrixXd random_spd(std::mt19937_64& g, int n, double lo, double hi, double var_t, bool near_singular) {
  const Eigen::MatrixXd Q = bipose_test::random_orthogonal(g, n);
  Eigen::VectorXd ev(n);
  for (int i = 0; i < n; ++i) ev[i] = std::exp(uni(g, std::log(lo), std::log(hi)));
  if (near_singular) {
    const int m = uint_in(g, 1, 3);
    for (int i = 0; i < m; ++i) ev[uint_in(g, 0, n - 1)] = hi * std::pow(10.0, -uni(g, 7.0, 11.0));
  }
  return bipose_test::with_time_variance(Q * ev.asDiagonal() * Q.transpose(), var_t);
}

/// A valid bimanual model file (D = 15): K components, P frames ({object} or
/// {partner, object}), random hemisphere references and positive gains.
inline std::vector<std::uint8_t> random_bimanual_model(std::mt19937_64& g, const ModelSpec& spec) {
  ModelInfo info;
  info.scalar = spec.f32 ? PayloadScalar::f32 : PayloadScalar::f64;
  info.K = static_cast<std::uint16_t>(spec.K);
  Quat<double> refs[3];
  for (Quat<double>& r : refs) r = canonical_sign(random_quat(g));  // the reader requires the trainer's sign
  const bool paper = chance(g, 0.5);
  ArmGains<double> gains[2] = {paper_gains_left<double>(), paper_gains_right<double>()};
  if (!paper)
    for (ArmGains<double>& ga : gains)
      for (int i = 0; i < 3; ++i) {
        ga.kp[i] = uni(g, 10.0, 1000.0);
        ga.kv[i] = uni(g, 1.0, 100.0);
        ga.ko[i] = uni(g, 10.0, 1000.0);
        ga.kw[i] = uni(g, 1.0, 100.0);
      }
  set_bimanual_header(info, spec.P, refs, gains);
  info.iterations = 1;
  info.reg = chance(g, 0.5) ? 1e-4 : 0.0;
  bipose_test::ModelArrays a(info);
  const int D = info.D, K = spec.K, P = spec.P;
  double psum = 0.0;
  for (auto& p : a.priors) psum += p = uni(g, 0.05, 1.0);
  for (auto& p : a.priors) p /= psum;
  const double duration = uni(g, 1.0, 20.0), bin = duration / K;
  for (int p = 0; p < P; ++p)
    for (int k = 0; k < K; ++k) {
      double* m = a.mean(p, k);
      m[0] = (k + uni(g, 0.2, 0.8)) * bin;
      for (int d = 1; d < D; ++d) m[d] = uni(g, -0.8, 0.8);
      bipose_test::random_quaternion_blocks(g, m);
      const double lo = std::pow(10.0, -uni(g, 2.0, 5.0));
      const Eigen::MatrixXd S =
          random_spd(g, D, lo, 10.0 * lo + 0.05, uni(g, 0.05, 0.5) * bin * bin, spec.near_singular && chance(g, 0.5));
      a.set_covariance(p, k, S);
    }
  return a.bytes();
}

/// Reader statuses (a load may refuse a generated near-singular model).
inline bool is_load_status(Status s) {
  switch (s) {
    case Status::ok:
    case Status::covariance_not_spd:
    case Status::numerical_failure:
      return true;
    default:
      return false;
  }
}

using bipose_test::output_finite;  // testkit/include/bipose/testkit/output_checks.hpp

template <class S>
bool input_finite(const TickInput<S>& in) {
  const ArmMeasurement<S>* a[2] = {&in.left, &in.right};
  if (!std::isfinite(in.t)) return false;
  for (const ArmMeasurement<S>* x : a)
    if (!x->p.allFinite() || !x->q.allFinite() || !x->v.allFinite() || !x->w.allFinite()) return false;
  return in.object.p.allFinite() && in.object.q.allFinite();
}

/// Largest scaled difference |a - b| / max(1, |a|) over every output entry;
/// `quat_sign_free` compares attractor quaternions up to sign.
template <class S>
double scaled_diff(const TickOutput<S>& a, const TickOutput<S>& b, bool quat_sign_free = false) {
  double d = 0;
  auto vd = [&](const auto& x, const auto& y) {
    for (int i = 0; i < x.size(); ++i) {
      const double xi = double(x[i]), yi = double(y[i]);
      d = std::max(d, std::fabs(xi - yi) / std::max(1.0, std::fabs(xi)));
    }
  };
  const ArmOutput<S>* x[2] = {&a.left, &a.right};
  const ArmOutput<S>* y[2] = {&b.left, &b.right};
  for (int i = 0; i < 2; ++i) {
    vd(x[i]->attractor_p, y[i]->attractor_p);
    if (quat_sign_free && x[i]->attractor_q.dot(y[i]->attractor_q) < 0) {
      const Quat<S> neg = -y[i]->attractor_q;
      vd(x[i]->attractor_q, neg);
    } else {
      vd(x[i]->attractor_q, y[i]->attractor_q);
    }
    vd(x[i]->acc_lin, y[i]->acc_lin);
    vd(x[i]->acc_ang, y[i]->acc_ang);
  }
  return d;
}

/// Random input generator with a persistent scenario (time base, object pose,
/// arm poses drifting), so the object cache, the jump detector and the settle
/// counter are exercised as well as hostile single ticks.
class InputGen {
 public:
  explicit InputGen(std::mt19937_64& g) : g_(g) { restart(); }

  void restart() {
    t_ = uni(g_, 0.0, 2.0);
    object_.p = Vec3<double>(uni(g_, 0.3, 1.2), uni(g_, -0.5, 0.5), uni(g_, -0.8, 0.2));
    object_.q = random_quat(g_);
    left_.p = Vec3<double>(uni(g_, 0.2, 0.8), uni(g_, 0.0, 0.6), uni(g_, -0.2, 0.6));
    left_.q = random_quat(g_);
    right_.p = Vec3<double>(uni(g_, 0.2, 0.8), uni(g_, -0.6, 0.0), uni(g_, -0.2, 0.6));
    right_.q = random_quat(g_);
  }

  /// What kind of hostile content the last input had (for statistics).
  enum Kind { nominal, extreme, non_finite, non_unit, edge, backwards, jump, time_glitch };
  Kind kind = nominal;

  TickInput<double> next() {
    kind = nominal;
    // Scenario evolution: 1 ms ticks, arms drift, the object mostly still.
    t_ += 0.001;
    left_.p += Vec3<double>(uni(g_, -1e-3, 1e-3), uni(g_, -1e-3, 1e-3), uni(g_, -1e-3, 1e-3));
    right_.p += Vec3<double>(uni(g_, -1e-3, 1e-3), uni(g_, -1e-3, 1e-3), uni(g_, -1e-3, 1e-3));
    left_.q = rotate_by(g_, left_.q, uni(g_, 0.0, 5e-3));
    right_.q = rotate_by(g_, right_.q, uni(g_, 0.0, 5e-3));
    if (chance(g_, 0.002)) restart();
    if (chance(g_, 0.01)) {  // small steady object motion, below the jump thresholds
      object_.p += Vec3<double>(uni(g_, -0.01, 0.01), uni(g_, -0.01, 0.01), 0.0);
      object_.q = rotate_by(g_, object_.q, uni(g_, 0.0, 0.05));
    }
    if (chance(g_, 0.002)) {  // object-frame jump
      object_.p += Vec3<double>(uni(g_, -0.5, 0.5), uni(g_, -0.5, 0.5), uni(g_, -0.2, 0.2));
      object_.q = rotate_by(g_, object_.q, uni(g_, 0.1, 3.0));
      kind = jump;
    }
    TickInput<double> in;
    in.t = t_;
    in.left.p = left_.p;
    in.left.q = left_.q;
    in.right.p = right_.p;
    in.right.q = right_.q;
    in.object = object_;
    for (ArmMeasurement<double>* a : {&in.left, &in.right}) {
      a->v = Vec3<double>(uni(g_, -1, 1), uni(g_, -1, 1), uni(g_, -1, 1));
      a->w = Vec3<double>(uni(g_, -2, 2), uni(g_, -2, 2), uni(g_, -2, 2));
    }
    // Random sign of every quaternion (the model must not care).
    for (Quat<double>* q : {&in.left.q, &in.right.q, &in.object.q})
      if (chance(g_, 0.5)) *q = -*q;
    const double r = uni(g_, 0.0, 1.0);
    if (r < 0.03) {  // extreme magnitudes: positions, velocities, time
      kind = extreme;
      double* f[] = {&in.left.p[0], &in.left.p[2], &in.right.p[1], &in.object.p[0], &in.left.v[1],
                     &in.right.w[2], &in.right.v[0], &in.left.w[0]};
      const int n = uint_in(g_, 1, 3);
      for (int i = 0; i < n; ++i) *f[uint_in(g_, 0, 7)] = (chance(g_, 0.5) ? 1 : -1) * std::pow(10.0, uni(g_, -300, 300));
      if (chance(g_, 0.02)) {  // a clock glitch: a finite time far ahead
        in.t = t_ + std::pow(10.0, uni(g_, 0, 300));
        kind = time_glitch;
      }
    } else if (r < 0.05) {  // NaN / Inf injection into any scalar of the input
      kind = non_finite;
      double* f[] = {&in.t,        &in.left.p[0],  &in.left.p[1],  &in.left.q[0],  &in.left.q[3],  &in.left.v[2],
                     &in.left.w[1], &in.right.p[2], &in.right.q[1], &in.right.q[2], &in.right.v[0], &in.right.w[2],
                     &in.object.p[0], &in.object.p[2], &in.object.q[0], &in.object.q[3]};
      const double sp[] = {std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::infinity(),
                           -std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::quiet_NaN()};
      *f[uint_in(g_, 0, 15)] = sp[uint_in(g_, 0, 3)];
    } else if (r < 0.07) {  // non-unit quaternions: slightly off (accepted, renormalised) or far off
      kind = non_unit;
      Quat<double>* qs[] = {&in.left.q, &in.right.q, &in.object.q};
      Quat<double>& q = *qs[uint_in(g_, 0, 2)];
      const double s = chance(g_, 0.5) ? 1.0 + uni(g_, -9e-4, 9e-4) : (chance(g_, 0.5) ? uni(g_, 0.0, 0.99) : uni(g_, 1.01, 1e6));
      q *= s;
      if (chance(g_, 0.1)) q.setZero();
    } else if (r < 0.09) {  // edges: subnormal/zero components, exact unit axes, tiny steps
      kind = edge;
      switch (uint_in(g_, 0, 4)) {
        case 0: in.left.q = Quat<double>(0, 1, 0, 0); break;            // 180 deg about x
        case 1: in.right.q = Quat<double>(1e-310, 0, 0, 1); break;     // subnormal scalar part
        case 2: in.left.p = Vec3<double>(5e-324, -5e-324, 0); break;   // smallest subnormals
        case 3: in.t = std::nextafter(t_ - 0.001, 1e300); break;       // barely forward
        default: in.object.q = Quat<double>(0.5, 0.5, 0.5, 0.5); break;
      }
    } else if (r < 0.095) {  // time backwards
      kind = backwards;
      in.t = t_ - uni(g_, 1e-6, 1.0);
    }
    return in;
  }

 private:
  std::mt19937_64& g_;
  double t_ = 0;
  Pose<double> object_, left_, right_;
};

using bipose_test::cast_input;  // tests/support/tick_input.hpp

}  // namespace bipose_rel
