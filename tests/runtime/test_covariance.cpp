// The runtime's attractor covariance (covariance.hpp) against the dense
// reference (testkit's DenseReference: its full GMR covariance), both orders,
// P = 2 (the trained model on its demonstration trace) and P = 1 (random
// factory models): 1e-9 in double, a stated tolerance in float. The
// tangent-space projection is checked against a finite-difference Jacobian of
// the orientation error (core's quat_error), not the runtime's closed form.
// The host reproduction's covariance (bipose::train::reproduce, what the tools
// use, a product, not the reference) is checked against the same reference.
// Asking for the covariance must not change the attractors or accelerations by
// a single bit.
#include <catch2/catch.hpp>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <memory>

#include "bipose/runtime/reproducer.hpp"
#include "bipose/testkit/reference.hpp"
#include "bipose/train/model_io.hpp"
#include "bipose/train/reproduce.hpp"
#include "bipose/testkit/model_factory.hpp"
#include "property.hpp"
#include "bipose/testkit/trace.hpp"
#include "bipose/testkit/replay_model.hpp"
#include "trace_scene.hpp"

using namespace bipose;
using bipose_test::Scene;
using bipose_test::trace_scene;
using bipose_test::bitwise_equal;

namespace {

/// Reference of one arm: position and quaternion blocks of the GMR
/// covariance, and the tangent-space covariance by a central-difference
/// Jacobian of m -> quat_error(m / |m|, q^) at the raw mean m.
struct RefArm {
  Eigen::Matrix3d pos, rot;
  Eigen::Matrix4d quat;
};

void reference_arms(const bipose_test::DenseReference& ref, const Scene& s, ReproductionOrder order, RefArm* out) {
  const bipose_test::Reference r = ref.bimanual(order, s.t, s.left, s.right, s.object, /*cov=*/true);
  for (int a = 0; a < 2; ++a) {
    const int op = a == 0 ? 0 : 7, oq = op + 3;
    out[a].pos = r.cov.block<3, 3>(op, op);
    out[a].quat = r.cov.block<4, 4>(oq, oq);
    const Eigen::Vector4d m = r.raw.segment<4>(oq);
    const Quat<double> qh = m.normalized();
    // Central differences with one Richardson step: O(h^4) truncation, so
    // h can be large enough for rounding to stay near 1e-13.
    auto central = [&](int c, double h) -> Eigen::Vector3d {
      Eigen::Vector4d mp = m, mm = m;
      mp[c] += h;
      mm[c] -= h;
      return (quat_error<double>(mp.normalized(), qh) - quat_error<double>(mm.normalized(), qh)) / (2 * h);
    };
    Eigen::Matrix<double, 3, 4> J;
    const double h = 1e-3 * m.norm();
    for (int c = 0; c < 4; ++c) J.col(c) = (4 * central(c, h / 2) - central(c, h)) / 3;
    out[a].rot = J * out[a].quat * J.transpose();
  }
}

/// The host reproduction's position and quaternion covariance blocks.
void host_arms(const bipose::train::HostModel& hm, const Scene& s, ReproductionOrder order, RefArm* out) {
  const auto frames = bipose::train::bimanual_frames(hm.info, s.left, s.right, s.object);
  const bipose::train::Reproduction r =
      bipose::train::reproduce(hm.gmm, s.t, frames, order, {bimanual::kLeftQuat, bimanual::kRightQuat},
                              bipose::train::TimeWeights::input_marginal, /*normalise=*/false);
  for (int a = 0; a < 2; ++a) {
    const int op = a == 0 ? 0 : 7, oq = op + 3;
    out[a].pos = r.sigma.block<3, 3>(op, op);
    out[a].quat = r.sigma.block<4, 4>(oq, oq);
  }
}

struct Worst {
  double abs = 0, rel = 0;
  void add(const Eigen::MatrixXd& got, const Eigen::MatrixXd& ref) {
    const double d = (got - ref).cwiseAbs().maxCoeff();
    abs = std::max(abs, d);
    rel = std::max(rel, d / std::max(ref.norm(), 1e-300));
  }
};

template <class S, int K, int P>
bool runtime_arms(Reproducer<S, K, P>& rp, CovarianceWorkspace<S, K>& cw, const Scene& s, S* x) {
  auto cast = [](const Pose<double>& p) { return Pose<S>{p.p.template cast<S>(), p.q.template cast<S>()}; };
  return outputs_valid(
             regress_bimanual(rp.model(), rp.workspace(), S(s.t), cast(s.left), cast(s.right), cast(s.object), x, &cw)) &&
         cw.valid;
}

void check_model(const std::vector<std::uint8_t>& bytes, const char* what, int n, std::mt19937_64& g, bool trace) {
  const bipose::train::HostModel hm = bipose::train::parse_model(what, bytes);
  const bipose_test::DenseReference ref(bytes);
  std::uniform_int_distribution<int> row(0, bipose_target::kTraceRows - 1);
  std::normal_distribution<double> off(0.0, 0.02);
  std::uniform_real_distribution<double> ut(0.0, 8.0);
  for (ReproductionOrder o : {ReproductionOrder::product_then_gmr, ReproductionOrder::gmr_then_product}) {
    auto rd = std::make_unique<Reproducer<double, 16, 2>>();
    auto rf = std::make_unique<Reproducer<float, 16, 2>>();
    REQUIRE(rd->load(bytes.data(), bytes.size(), o) == Status::ok);
    REQUIRE(rf->load(bytes.data(), bytes.size(), o) == Status::ok);
    auto cd = std::make_unique<CovarianceWorkspace<double, 16>>();
    auto cf = std::make_unique<CovarianceWorkspace<float, 16>>();
    Worst wd[3], wf[3], wh[2];
    for (int i = 0; i < n; ++i) {
      Scene s;
      if (trace) {
        s = trace_scene(row(g));
        // The right hand pushed off the trace, so the frames disagree.
        s.right.p += Vec3<double>(off(g), off(g), off(g));
      } else {
        s.t = ut(g);
        s.left.p = Vec3<double>(0.4 + off(g), 0.3 + off(g), 0.2 + off(g));
        s.right.p = Vec3<double>(0.4 + off(g), -0.3 + off(g), 0.2 + off(g));
        s.left.q = bipose_test::random_quat(g);
        s.right.q = bipose_test::random_quat(g);
        s.object.p = Vec3<double>(0.8 + off(g), off(g), -0.1);
        s.object.q = bipose_test::random_quat(g);
      }
      RefArm h[2], host[2];
      reference_arms(ref, s, o, h);
      host_arms(hm, s, o, host);
      double xd[14];
      float xf[14];
      REQUIRE(runtime_arms(*rd, *cd, s, xd));
      REQUIRE(runtime_arms(*rf, *cf, s, xf));
      for (int a = 0; a < 2; ++a) {
        wd[0].add(cd->arm[a].pos, h[a].pos);
        wd[1].add(cd->arm[a].quat, h[a].quat);
        wd[2].add(cd->arm[a].rot, h[a].rot);
        wf[0].add(cf->arm[a].pos.cast<double>(), h[a].pos);
        wf[1].add(cf->arm[a].quat.cast<double>(), h[a].quat);
        wf[2].add(cf->arm[a].rot.cast<double>(), h[a].rot);
        wh[0].add(host[a].pos, h[a].pos);
        wh[1].add(host[a].quat, h[a].quat);
      }
    }
    const char* names[3] = {"pos", "quat", "rot"};
    for (int b = 0; b < 3; ++b) {
      std::printf("covariance vs reference %s %s %s: %d draws, double worst %.3g abs %.3g rel, float %.3g abs %.3g rel",
                  what, order_name(o), names[b], n, wd[b].abs, wd[b].rel, wf[b].abs, wf[b].rel);
      if (b < 2) std::printf(", host %.3g abs %.3g rel", wh[b].abs, wh[b].rel);
      std::printf("\n");
      INFO(what << " order " << int(o) << " block " << names[b]);
      CHECK(wd[b].abs <= 1e-9);
      CHECK(wd[b].rel <= 1e-9);
      // Float: stated tolerance 2e-2 relative to the block's norm (the
      // product's precision form loses digits in single precision).
      CHECK(wf[b].rel <= 2e-2);
      if (b < 2) {
        CHECK(wh[b].abs <= 1e-9);
        CHECK(wh[b].rel <= 1e-9);
      }
    }
  }
}

}  // namespace

TEST_CASE("attractor covariance == dense reference: trained P = 2 model on its trace, both orders",
          "[runtime][covariance]") {
  const std::vector<std::uint8_t> bytes(bipose_replay_model, bipose_replay_model + bipose_replay_model_size);
  auto g = bipose_test::rng(0xC0);
  check_model(bytes, "trained-k10p2", int(std::min<std::uint64_t>(bipose_test::prop_count(), 100000)), g, true);
}

TEST_CASE("attractor covariance == dense reference: random P = 1 and P = 2 models, both orders",
          "[runtime][covariance]") {
  auto g = bipose_test::rng(0xC1);
  for (int P : {1, 2}) {
    bipose_test::FactoryOptions fo;
    fo.P = P;
    fo.K = 6;
    const auto bytes = bipose_test::make_model_file(g, fo);
    check_model(bytes, P == 1 ? "factory-P1" : "factory-P2", int(bipose_test::prop_count() / 2 + 1), g, false);
  }
}

TEST_CASE("asking for the covariance changes no output bit, cov invalid on a fault", "[runtime][covariance]") {
  const std::vector<std::uint8_t> bytes(bipose_replay_model, bipose_replay_model + bipose_replay_model_size);
  auto g = bipose_test::rng(0xC2);
  for (int P : {2, 1}) {
    std::vector<std::uint8_t> file = bytes;
    if (P == 1) {
      bipose_test::FactoryOptions fo;
      fo.P = 1;
      file = bipose_test::make_model_file(g, fo);
    }
    for (ReproductionOrder o : {ReproductionOrder::product_then_gmr, ReproductionOrder::gmr_then_product}) {
      auto a = std::make_unique<Reproducer<double, 16, 2>>();
      auto b = std::make_unique<Reproducer<double, 16, 2>>();
      auto cw = std::make_unique<CovarianceWorkspace<double, 16>>();
      REQUIRE(a->load(file.data(), file.size(), o) == Status::ok);
      REQUIRE(b->load(file.data(), file.size(), o) == Status::ok);
      for (int r = 0; r < bipose_target::kTraceRows; ++r) {
        const Scene s = trace_scene(r);
        const TickInput<double> in =
            bipose_test::scene_input(s, Vec3<double>(0.01, -0.02, 0.03), Vec3<double>(-0.1, 0.05, 0.2));
        TickOutput<double> oa, ob;
        const Status sa = a->tick(in, oa);
        const Status sb = b->tick(in, ob, *cw);
        REQUIRE(sa == sb);
        CHECK(cw->valid == outputs_valid(sb));
        REQUIRE(bitwise_equal(oa, ob));
      }
      TickInput<double> bad;
      bad.t = std::nan("");
      TickOutput<double> ob;
      CHECK(b->tick(bad, ob, *cw) == Status::non_finite_input);
      CHECK(!cw->valid);
    }
  }
}
