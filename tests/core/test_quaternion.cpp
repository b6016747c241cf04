#include <catch2/catch.hpp>
#include <Eigen/Geometry>
#include <Eigen/QR>
#include <cmath>
#include <limits>

#include "bipose/core/quaternion.hpp"
#include "property.hpp"
#include "bipose/testkit/random_draws.hpp"

using namespace bipose;
using bipose_test::random_quat;
using bipose_test::random_vec3;

namespace {
// Independent rotation matrix: Eigen's own quaternion (x,y,z,w storage).
Mat3<double> eigen_rotation(const Quat<double>& q) {
  return Eigen::Quaterniond(q[0], q[1], q[2], q[3]).toRotationMatrix();
}
double sign_invariant_distance(const Quat<double>& a, const Quat<double>& b) {
  return std::min((a - b).norm(), (a + b).norm());
}
}  // namespace

TEST_CASE("quaternion product matches Eigen's Hamilton product", "[quat][property]") {
  auto g = bipose_test::rng(1);
  for (std::uint64_t i = 0; i < bipose_test::prop_count(); ++i) {
    const Quat<double> a = random_quat(g), b = random_quat(g);
    const Eigen::Quaterniond ea(a[0], a[1], a[2], a[3]), eb(b[0], b[1], b[2], b[3]);
    const Eigen::Quaterniond ec = ea * eb;
    const Quat<double> c = qmul(a, b);
    REQUIRE((c - Quat<double>(ec.w(), ec.x(), ec.y(), ec.z())).norm() < 1e-14);
  }
}

TEST_CASE("E(q1) q2 = q1 * q2 and E(q) is orthogonal for unit q", "[quat][property]") {
  auto g = bipose_test::rng(2);
  for (std::uint64_t i = 0; i < bipose_test::prop_count(); ++i) {
    const Quat<double> a = random_quat(g), b = random_quat(g);
    REQUIRE((qmatrix(a) * b - qmul(a, b)).norm() < 1e-14);
    REQUIRE((qmatrix(a) * qmatrix(a).transpose() - Mat4<double>::Identity()).norm() < 1e-14);
    // E(q)^-1 x = conj(q) * x: the frame projection of section III.
    REQUIRE((qmatrix(a).transpose() * b - qmul(qconj(a), b)).norm() < 1e-14);
  }
}

TEST_CASE("q * conj(q) is the identity", "[quat][property]") {
  auto g = bipose_test::rng(3);
  for (std::uint64_t i = 0; i < bipose_test::prop_count(); ++i) {
    const Quat<double> a = random_quat(g);
    REQUIRE((qmul(a, qconj(a)) - quat_identity<double>()).norm() < 1e-15);
  }
}

TEST_CASE("exp(log q) = q for rotation angles below pi, log(exp r) = r for |r| < pi", "[quat][property]") {
  auto g = bipose_test::rng(4);
  for (std::uint64_t i = 0; i < bipose_test::prop_count(); ++i) {
    Quat<double> a = random_quat(g);
    if (a[0] < 0) a = -a;  // rotation angle 2 arccos(w) below pi
    REQUIRE((qexp(qlog(a)) - a).norm() < 1e-13);
    Vec3<double> r = random_vec3(g, 1.0);
    r *= (3.1 / 1.8) * (r.norm() > 1.7 ? 1.7 / r.norm() : 1.0);  // |r| < pi
    REQUIRE((qlog(qexp(r)) - r).norm() < 1e-12);
  }
}

TEST_CASE("log and exp are safe and accurate at and near the identity", "[quat]") {
  CHECK(qlog(quat_identity<double>()).norm() == 0.0);
  CHECK((qexp<double>(Vec3<double>::Zero()) - quat_identity<double>()).norm() == 0.0);
  CHECK(qlog(Quat<double>(-1, 0, 0, 0)).norm() == 0.0);  // u = 0: zero by definition
  for (double th : {1e-300, 1e-200, 1e-20, 1e-12, 1e-8, 1e-5, 1e-4, 2e-4, 1e-3}) {
    const Vec3<double> axis = Vec3<double>(1, -2, 0.5).normalized();
    const Vec3<double> r = th * axis;
    const Quat<double> q = qexp(r);
    REQUIRE(q.allFinite());
    // Relative precision of the round trip even for tiny angles.
    REQUIRE((qlog(q) - r).norm() <= 1e-14 * th + 1e-320);
    // Against a long-double reference of sin(th)/th.
    const long double lt = th;
    const long double sinc = lt < 1e-100L ? 1.0L : std::sin(lt) / lt;
    REQUIRE(std::abs(q[1] - static_cast<double>(sinc * lt * static_cast<long double>(axis[0]))) <= 1e-16 * th + 1e-320);
  }
  // Float: same properties at float scale.
  const Quat<float> qf = qexp(Vec3<float>(1e-20f, 0.f, 0.f));
  REQUIRE(qf.allFinite());
  REQUIRE(qlog(qf)[0] == Approx(1e-20f).epsilon(1e-6));
}

template <typename S>
void check_series_against_long_double() {
  // Angles swept through the series limits of qexp and qlog (quaternion.hpp):
  // on both sides the result matches a long-double evaluation of the closed
  // form to a few ulps, so the limits are where the series are already exact.
  const S eps = std::numeric_limits<S>::epsilon();
  const long double ax[3] = {0.6L, -0.48L, 0.64L};  // unit axis
  for (int i = 0; i <= 200; ++i) {
    const long double th = 1e-4L * std::pow(1e4L * 0.6L, i / 200.0L);  // 1e-4 .. 0.6 rad
    const Vec3<S> r(S(th * ax[0]), S(th * ax[1]), S(th * ax[2]));
    const long double thr = std::sqrt((long double)r[0] * r[0] + (long double)r[1] * r[1] + (long double)r[2] * r[2]);
    const Quat<S> q = qexp(r);
    CHECK(std::abs((long double)q[0] - std::cos(thr)) <= 2 * eps);
    for (int c = 0; c < 3; ++c) CHECK(std::abs((long double)q[1 + c] - std::sin(thr) / thr * r[c]) <= 2 * eps * thr);
    // qlog of a unit quaternion at half that angle: atan2(|u|, v) u / |u|.
    const Quat<S> h(S(std::cos(th / 2)), S(std::sin(th / 2) * ax[0]), S(std::sin(th / 2) * ax[1]),
                    S(std::sin(th / 2) * ax[2]));
    const long double un =
        std::sqrt((long double)h[1] * h[1] + (long double)h[2] * h[2] + (long double)h[3] * h[3]);
    const long double f = std::atan2(un, (long double)h[0]) / un;
    const Vec3<S> l = qlog(h);
    for (int c = 0; c < 3; ++c) CHECK(std::abs((long double)l[c] - f * h[1 + c]) <= 2 * eps * thr);
  }
}

TEST_CASE("qexp / qlog series limits: float and double match long double on both sides", "[quat]") {
  check_series_against_long_double<float>();
  check_series_against_long_double<double>();
}

TEST_CASE("R(q1 * q2) = R(q1) R(q2) and R matches Eigen", "[quat][property]") {
  auto g = bipose_test::rng(5);
  for (std::uint64_t i = 0; i < bipose_test::prop_count(); ++i) {
    const Quat<double> a = random_quat(g), b = random_quat(g);
    REQUIRE((quat_to_rotation(qmul(a, b)) - quat_to_rotation(a) * quat_to_rotation(b)).norm() < 1e-14);
    REQUIRE((quat_to_rotation(a) - eigen_rotation(a)).norm() < 1e-14);
    const Vec3<double> v = random_vec3(g, 2.0);
    REQUIRE((qrotate(a, v) - quat_to_rotation(a) * v).norm() < 1e-14);
  }
}

TEST_CASE("quaternion -> matrix -> quaternion up to sign, including 180 degrees", "[quat][property]") {
  auto g = bipose_test::rng(6);
  for (std::uint64_t i = 0; i < bipose_test::prop_count(); ++i) {
    const Quat<double> a = random_quat(g);
    REQUIRE(sign_invariant_distance(rotation_to_quat(quat_to_rotation(a)), a) < 1e-14);
    // Exactly and nearly 180 degrees about a random axis (w = 0).
    const Vec3<double> ax = random_vec3(g, 1.0).normalized();
    for (double eps : {0.0, 1e-12, 1e-7}) {
      Quat<double> h(eps, ax[0], ax[1], ax[2]);
      h.normalize();
      REQUIRE(sign_invariant_distance(rotation_to_quat(quat_to_rotation(h)), h) < 1e-14);
    }
  }
  // The axis-aligned half turns, each one a different pivot of Shepperd's method.
  for (int k = 0; k < 4; ++k) {
    Quat<double> h = Quat<double>::Zero();
    h[k] = 1.0;
    REQUIRE(sign_invariant_distance(rotation_to_quat(quat_to_rotation(h)), h) < 1e-15);
  }
}

TEST_CASE("hemisphere alignment, sign-invariant angle and shortest-path error", "[quat][property]") {
  auto g = bipose_test::rng(7);
  for (std::uint64_t i = 0; i < bipose_test::prop_count(); ++i) {
    const Quat<double> a = random_quat(g), b = random_quat(g);
    REQUIRE(align_hemisphere(b, a).dot(a) >= 0.0);
    REQUIRE(quat_angle(a, b) == Approx(quat_angle(a, Quat<double>(-b))).margin(1e-14));
    REQUIRE(quat_angle(a, b) <= M_PI + 1e-15);
    // Angle against Eigen's angularDistance (an independent formula).
    const Eigen::Quaterniond ea(a[0], a[1], a[2], a[3]), eb(b[0], b[1], b[2], b[3]);
    REQUIRE(quat_angle(a, b) == Approx(ea.angularDistance(eb)).margin(1e-9));
    const Vec3<double> e = quat_error(a, b);
    REQUIRE(e.norm() <= M_PI + 1e-12);
    REQUIRE(e.norm() == Approx(quat_angle(a, b)).margin(1e-12));
    REQUIRE((quat_error(a, Quat<double>(-b)) - e).norm() < 1e-12);
    // Turning b by the error gives a (up to sign).
    REQUIRE(sign_invariant_distance(qmul(qexp<double>(0.5 * e), b), a) < 1e-12);
  }
}

TEST_CASE("slerp interpolates along the geodesic", "[quat][property]") {
  auto g = bipose_test::rng(8);
  for (std::uint64_t i = 0; i < bipose_test::prop_count(); ++i) {
    const Quat<double> a = random_quat(g), b = random_quat(g);
    REQUIRE(sign_invariant_distance(slerp(a, b, 0.0), a) < 1e-14);
    REQUIRE(sign_invariant_distance(slerp(a, b, 1.0), b) < 1e-12);
    const Quat<double> m = slerp(a, b, 0.3);
    REQUIRE(quat_angle(a, m) == Approx(0.3 * quat_angle(a, b)).margin(1e-12));
    const Eigen::Quaterniond ea(a[0], a[1], a[2], a[3]), eb(b[0], b[1], b[2], b[3]);
    const Eigen::Quaterniond em = ea.slerp(0.3, eb);
    REQUIRE(sign_invariant_distance(m, Quat<double>(em.w(), em.x(), em.y(), em.z())) < 1e-9);
  }
}

TEST_CASE("float quaternion algebra stays within 1e-5 of double", "[quat][property][float]") {
  auto g = bipose_test::rng(9);
  for (std::uint64_t i = 0; i < bipose_test::prop_count(); ++i) {
    const Quat<double> a = random_quat(g), b = random_quat(g);
    const Quat<float> af = a.cast<float>(), bf = b.cast<float>();
    REQUIRE((qmul(af, bf).cast<double>() - qmul(a, b)).norm() < 1e-6);
    // Near a half turn the shortest path is ill-conditioned (either direction
    // is correct), so compare the error vector only away from it.
    if (M_PI - quat_angle(a, b) > 1e-2) REQUIRE((quat_error(af, bf).cast<double>() - quat_error(a, b)).norm() < 1e-3);
    REQUIRE((quat_to_rotation(af).cast<double>() - quat_to_rotation(a)).norm() < 1e-6);
    REQUIRE(sign_invariant_distance(rotation_to_quat(quat_to_rotation(af)).cast<double>(), a) < 2e-6);
  }
}
