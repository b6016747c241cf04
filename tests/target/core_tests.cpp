// Core math on the target (float, hard FPU): the properties of the host
// suite that matter for the runtime, with float tolerances.
#include <cmath>

#include "bipose/core/attractor.hpp"
#include "bipose/core/frames.hpp"
#include "bipose/core/gmr.hpp"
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
  // GMR on one Gaussian: the closed-form conditional.
  constexpr int DM = 4;
  VecN<S, DM> mu(3);
  mu << 0.5f, 1.0f, -1.0f;
  MatN<S, DM> sig(3, 3);
  sig << 2.0f, 0.5f, 0.2f, 0.5f, 1.0f, 0.1f, 0.2f, 0.1f, 0.5f;
  const S prior = 1.0f;
  VecN<S, DM> out;
  MatN<S, DM> cov;
  S w[1];
  TARGET_CHECK((gmr_on_first<S, DM>(1, &prior, &mu, &sig, 1.5f, 0.0f, out, cov, w)));
  TARGET_CHECK(std::fabs(out[0] - (1.0f + 0.5f / 2.0f * 1.0f)) < 1e-6f);
  TARGET_CHECK(std::fabs(cov(0, 0) - (1.0f - 0.25f / 2.0f)) < 1e-6f);
  // Attractor (8) inverted by (7).
  const ArmGains<S> g = paper_gains_left<S>();
  const Quat<S> e = random_quat();
  const Vec3<S> om(0.3f, -0.2f, 0.1f), omd(1.0f, 2.0f, -1.5f);
  TARGET_CHECK((orientation_command(g, orientation_attractor(g, e, om, omd), e, om) - omd).norm() < 5e-3f);
  return bipose_target::finish("core_tests (target)");
}
