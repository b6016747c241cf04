// Round trip: a model trained by bipose_train from synthetic demonstrations,
// written to bytes, read by the runtime and stepped, gives the attractors of
// the dense reference (testkit's DenseReference, on the same bytes): 1e-12 in
// double, a stated tolerance in float. The host reproduction
// (bipose::train::reproduce_bimanual, what `bipose regress` prints, a product,
// not the reference) is checked against the same reference, so the tool and
// the runtime agree.
#include <catch2/catch.hpp>
#include <cmath>
#include <memory>

#include "bipose/runtime/reproducer.hpp"
#include "bipose/testkit/reference.hpp"
#include "bipose/train/bimanual.hpp"
#include "bipose/train/model_io.hpp"
#include "bipose/train/reproduce.hpp"
#include "bipose/train/tpgmm.hpp"

using namespace bipose;

namespace {

std::vector<bipose::train::BimanualDemo> synth_demos(int n) {
  std::vector<bipose::train::BimanualDemo> demos;
  for (int d = 0; d < n; ++d) {
    bipose::train::BimanualDemo demo;
    demo.file = "synth" + std::to_string(d);
    const double ph = 0.3 * d;
    for (int i = 0; i < 400; ++i) {
      const double t = 0.02 * i;
      demo.line.push_back(i + 2);
      demo.t.push_back(t);
      Pose<double> l, r, o;
      l.p = Vec3<double>(0.5 + 0.1 * std::sin(0.5 * t + ph), 0.3 + 0.05 * std::cos(0.7 * t), 0.2 + 0.02 * t);
      r.p = Vec3<double>(0.5 + 0.08 * std::cos(0.4 * t - ph), -0.3 + 0.04 * std::sin(0.9 * t), 0.25 - 0.01 * t);
      l.q = qmul(qexp<double>(Vec3<double>(0.3 * std::sin(0.3 * t), 0.2 + 0.05 * d, 0.4 * std::cos(0.2 * t))),
                 quat<double>(0.0, 1.0, 0.0, 0.0));
      r.q = qmul(qexp<double>(Vec3<double>(0.2, 0.3 * std::cos(0.25 * t + ph), 0.1 * t)), quat<double>(0.0, 0.0, 1.0, 0.0));
      o.p = Vec3<double>(0.8 + 0.05 * d, 0.02 * d, -0.1);
      o.q = qexp<double>(Vec3<double>(0.0, 0.0, 0.1 * d));
      if ((i + d) % 37 == 0) l.q = -l.q;  // sign flips in the data: the trainer makes them consistent
      demo.left.push_back(l);
      demo.right.push_back(r);
      demo.object.push_back(o);
    }
    demos.push_back(demo);
  }
  return demos;
}

}  // namespace

TEST_CASE("trained model: runtime tick and host reproduction == dense reference (1e-12 double), both orders, P = 1 and 2",
          "[runtime][roundtrip]") {
  for (int P : {2, 1}) {
    auto demos = synth_demos(4);
    bipose::train::Warnings warnings;
    bipose::train::HemisphereRefs refs;
    bipose::train::BimanualOptions opt;
    opt.frames = P;
    const bipose::train::TPData data = bipose::train::preprocess_bimanual(demos, opt, refs, warnings);
    bipose::train::EMOptions eo;
    eo.K = 8;
    eo.max_iter = 25;
    const bipose::train::EMResult em = bipose::train::train_tpgmm(data, eo);
    ModelInfo info = bipose::train::bimanual_info(opt, refs);
    info.iterations = static_cast<std::uint32_t>(em.iterations);
    info.loglik = em.loglik;
    const std::vector<std::uint8_t> bytes = bipose::train::model_bytes(em.model, info);
    const bipose::train::HostModel hm = bipose::train::parse_model("roundtrip", bytes);
    const bipose_test::DenseReference ref(bytes);
    for (auto order : {ReproductionOrder::product_then_gmr, ReproductionOrder::gmr_then_product}) {
      auto rd = std::make_unique<Reproducer<double, 16, 2>>();
      auto rf = std::make_unique<Reproducer<float, 16, 2>>();
      REQUIRE(rd->load(bytes.data(), bytes.size(), order) == Status::ok);
      REQUIRE(rf->load(bytes.data(), bytes.size(), order) == Status::ok);
      double worst_d = 0, worst_fp = 0, worst_fq = 0, worst_host = 0;
      int steps = 0;
      for (const auto& demo : demos)
        for (std::size_t i = 0; i < demo.size(); i += 3, ++steps) {
          Pose<double> l = demo.left[i], r = demo.right[i], o = demo.object[i];
          if (i % 2) r.q = -r.q;  // the runtime aligns signs itself
          const Eigen::VectorXd x = ref.bimanual(order, demo.t[i], l, r, o).x;
          const Eigen::VectorXd host =
              bipose::train::reproduce_bimanual(hm.gmm, hm.info, demo.t[i], l, r, o, order).mu;
          worst_host = std::max(worst_host, (host - x).lpNorm<Eigen::Infinity>());
          double xd[14] = {};
          REQUIRE(regress_bimanual(rd->model(), rd->workspace(), demo.t[i], l, r, o, xd) == Status::ok);
          Pose<float> lf{l.p.cast<float>(), l.q.cast<float>()}, rf_{r.p.cast<float>(), r.q.cast<float>()},
              of{o.p.cast<float>(), o.q.cast<float>()};
          float xf[14] = {};
          REQUIRE(regress_bimanual(rf->model(), rf->workspace(), float(demo.t[i]), lf, rf_, of, xf) == Status::ok);
          for (int k = 0; k < 14; ++k) worst_d = std::max(worst_d, std::abs(xd[k] - x[k]));
          for (int k : {0, 1, 2, 7, 8, 9}) worst_fp = std::max(worst_fp, std::abs(double(xf[k]) - x[k]));
          for (int k : {3, 4, 5, 6, 10, 11, 12, 13}) worst_fq = std::max(worst_fq, std::abs(double(xf[k]) - x[k]));
        }
      INFO("P " << P << " order " << order_name(order) << " steps " << steps << " double " << worst_d << " float pos "
                << worst_fp << " m, float quat " << worst_fq << ", host " << worst_host);
      CHECK(worst_d < 1e-12);
      CHECK(worst_host < 1e-12);
      // Stated float tolerance (docs/runtime.md): 1e-4 m, 1e-3 per quaternion component.
      CHECK(worst_fp < 1e-4);
      CHECK(worst_fq < 1e-3);
      WARN("vs reference: P " << P << " order " << order_name(order) << " steps " << steps << " double " << worst_d
                               << " float pos " << worst_fp << " m, float quat " << worst_fq << ", host " << worst_host);
    }
  }
}
