// Core math on the target (float, hard FPU): the properties of the host
// suite that matter for the runtime, with float tolerances.
#include <cmath>

#include "bipose/core/attractor.hpp"
#include "bipose/core/frames.hpp"
#include "bipose/core/linalg.hpp"
#include "target_check.hpp"

using namespace bipose;
using S = float;

namespace {
// Deterministic pseudo-random numbers (xorshift32), no <random> on target.
std::uint32_t g_state = 2463534242u;
S uniform(S lo, S hi) {
  g_state ^= g_state << 13;
  g_state ^= g_state >> 17;
  g_state ^= g_state << 5;
  return lo + (hi - lo) * static_cast<S>(g_state) / S(4294967296.0f);
}
Quat<S> random_quat() { return Quat<S>(uniform(-1, 1), uniform(-1, 1), uniform(-1, 1), uniform(-1, 1)).normalized(); }
}  // namespace

int main() {
  for (int i = 0; i < 200; ++i) {
    const Quat<S> a = random_quat(), b = random_quat();
    TARGET_CHECK((qmatrix(a) * b - qmul(a, b)).norm() < 1e-6f);
    TARGET_CHECK((qmatrix(a) * qmatrix(a).transpose() - Mat4<S>::Identity()).norm() < 1e-5f);
    TARGET_CHECK((qmul(a, qconj(a)) - quat_identity<S>()).norm() < 1e-6f);
    Quat<S> h = a[0] < 0 ? Quat<S>(-a) : a;
    TARGET_CHECK((qexp(qlog(h)) - h).norm() < 1e-5f);
    TARGET_CHECK((quat_to_rotation(qmul(a, b)) - quat_to_rotation(a) * quat_to_rotation(b)).norm() < 1e-5f);
    const Quat<S> r = rotation_to_quat(quat_to_rotation(a));
    TARGET_CHECK(std::fmin((r - a).norm(), (r + a).norm()) < 1e-5f);
    TARGET_CHECK(std::fabs(quat_angle(a, b) - quat_angle(a, Quat<S>(-b))) < 1e-5f);
  }
  TARGET_CHECK(qlog(quat_identity<S>()).norm() == 0.0f);
  TARGET_CHECK(qexp<S>(Vec3<S>(1e-30f, 0, 0)).allFinite());
  // GMR on one Gaussian through la:: (the runtime's path: the joint
  // precision conditioned on t) equals the closed-form conditional from the
  // covariance: y | t = mu_y + S_yt / S_tt (t - mu_t), precision of t 1 / S_tt.
  {
    const S sig[9] = {2.0f, 0.5f, 0.2f, 0.5f, 1.0f, 0.1f, 0.2f, 0.1f, 0.5f}, mu[3] = {0.5f, 1.0f, -1.0f};
    S inv[9], G[18];
    TARGET_CHECK(la::invert(sig, 3, 3, inv, G));
    S M[6], eta[3];
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c <= r; ++c) M[la::pidx(r, c)] = inv[r * 3 + c];
      eta[r] = inv[r * 3] * mu[0] + inv[r * 3 + 1] * mu[1] + inv[r * 3 + 2] * mu[2];
    }
    const S t = 1.5f;
    S d[2], u[2], v[2], schur = 0.0f;
    TARGET_CHECK((la::condition_on_first<2>(M, eta, 2, d, u, v, schur, static_cast<S*>(nullptr))));
    TARGET_CHECK(std::fabs(schur - 0.5f) < 1e-6f);
    for (int i = 0; i < 2; ++i) v[i] -= u[i] * t;
    la::backward<2, 1>(M, d, 2, v);
    TARGET_CHECK(std::fabs(v[0] - (1.0f + 0.5f / 2.0f * 1.0f)) < 1e-5f);
    TARGET_CHECK(std::fabs(v[1] - (-1.0f + 0.2f / 2.0f * 1.0f)) < 1e-5f);
  }
  // Attractor (8) inverted by (7).
  const ArmGains<S> g = paper_gains_left<S>();
  const Quat<S> e = random_quat();
  const Vec3<S> om(0.3f, -0.2f, 0.1f), omd(1.0f, 2.0f, -1.5f);
  TARGET_CHECK((orientation_command(g, orientation_attractor(g, e, om, omd), e, om) - omd).norm() < 5e-3f);
  return bipose_target::finish("core_tests (target)");
}
