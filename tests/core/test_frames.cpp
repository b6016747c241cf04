#include <catch2/catch.hpp>

#include "bipose/core/frames.hpp"
#include "property.hpp"
#include "bipose/testkit/random_draws.hpp"

using namespace bipose;
using bipose_test::random_quat;
using bipose_test::random_vec3;

namespace {
Pose<double> random_pose(std::mt19937_64& g) {
  Pose<double> p;
  p.p = random_vec3(g, 1.0);
  p.q = random_quat(g);
  return p;
}
}  // namespace

TEST_CASE("pose composition and inverse", "[frames][property]") {
  auto g = bipose_test::rng(20);
  for (std::uint64_t i = 0; i < bipose_test::prop_count(); ++i) {
    const Pose<double> a = random_pose(g), b = random_pose(g), c = random_pose(g);
    const Pose<double> e = compose(a, inverse(a));
    REQUIRE(e.p.norm() < 1e-14);
    REQUIRE(quat_angle(e.q, quat_identity<double>()) < 1e-7);
    const Pose<double> l = compose(compose(a, b), c), r = compose(a, compose(b, c));
    REQUIRE((l.p - r.p).norm() < 1e-13);
    REQUIRE((l.q - r.q).norm() < 1e-14);
    // Against homogeneous matrices.
    Eigen::Matrix4d Ta = Eigen::Matrix4d::Identity(), Tb = Eigen::Matrix4d::Identity();
    Ta.topLeftCorner<3, 3>() = quat_to_rotation(a.q);
    Ta.topRightCorner<3, 1>() = a.p;
    Tb.topLeftCorner<3, 3>() = quat_to_rotation(b.q);
    Tb.topRightCorner<3, 1>() = b.p;
    const Eigen::Matrix4d Tab = Ta * Tb;
    const Pose<double> ab = compose(a, b);
    REQUIRE((Tab.topRightCorner<3, 1>() - ab.p).norm() < 1e-13);
    REQUIRE((Tab.topLeftCorner<3, 3>() - quat_to_rotation(ab.q)).norm() < 1e-13);
  }
}

TEST_CASE("bimanual task frames of section V-A", "[frames][property]") {
  using namespace bimanual;
  auto g = bipose_test::rng(21);
  for (std::uint64_t i = 0; i < bipose_test::prop_count(); ++i) {
    const Pose<double> L = random_pose(g), R = random_pose(g), O = random_pose(g);
    Frame<double, D> f[2];
    REQUIRE(bimanual_task_frames(2, L, R, O, f) == 2);
    // Orthogonal A (the runtime's fast path depends on it), time untouched.
    for (const auto& fr : f) {
      REQUIRE((fr.A * fr.A.transpose() - Eigen::Matrix<double, D, D>::Identity()).norm() < 1e-13);
      REQUIRE(fr.A(0, 0) == 1.0);
      REQUIRE(fr.b[0] == 0.0);
    }
    // A data vector of the measured poses, projected into frame 1, holds the
    // left pose seen from the right end-effector and vice versa.
    Eigen::Matrix<double, D, 1> xi;
    xi << 0.7, L.p, L.q, R.p, R.q;
    const Eigen::Matrix<double, D, 1> loc = f[0].A.transpose() * (xi - f[0].b);
    const Pose<double> l_in_r = compose(inverse(R), L), r_in_l = compose(inverse(L), R);
    REQUIRE(loc[kTime] == 0.7);
    REQUIRE((loc.segment<3>(kLeftPos) - l_in_r.p).norm() < 1e-13);
    REQUIRE((loc.segment<4>(kLeftQuat) - l_in_r.q).norm() < 1e-13);
    REQUIRE((loc.segment<3>(kRightPos) - r_in_l.p).norm() < 1e-13);
    REQUIRE((loc.segment<4>(kRightQuat) - r_in_l.q).norm() < 1e-13);
    // Frame 2: both arms seen from the object.
    const Eigen::Matrix<double, D, 1> loc2 = f[1].A.transpose() * (xi - f[1].b);
    REQUIRE((loc2.segment<3>(kLeftPos) - compose(inverse(O), L).p).norm() < 1e-13);
    REQUIRE((loc2.segment<4>(kRightQuat) - compose(inverse(O), R).q).norm() < 1e-13);
    // P = 1: the object frame alone.
    Frame<double, D> f1[1];
    REQUIRE(bimanual_task_frames(1, L, R, O, f1) == 1);
    REQUIRE((f1[0].A - f[1].A).norm() == 0.0);
    REQUIRE(bimanual_task_frames(3, L, R, O, f1) == 0);
  }
}
