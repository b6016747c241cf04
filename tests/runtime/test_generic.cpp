// Generic path: any D, arbitrary invertible A (A^-1 cached), both orders,
// against the straightforward dense evaluation; the bimanual fast path equals
// the generic path on the same frames.
#include <catch2/catch.hpp>
#include <memory>

#include "bipose/runtime/reproducer.hpp"
#include "bipose/testkit/model_factory.hpp"
#include "bipose/testkit/reference.hpp"
#include "property.hpp"

using namespace bipose;

namespace {
constexpr int GDM = 16, GKM = 12, GPM = 3;
using GModel = Model<double, GDM, GKM, GPM>;
using GWs = GenericWorkspace<double, GDM, GKM, GPM>;

void random_frame(std::mt19937_64& g, int D, bool decoupled_input, TaskFrame<double, GDM>& f) {
  std::normal_distribution<double> n(0.0, 1.0);
  f.A = MatN<double, GDM>::Identity(D, D);
  for (int r = 0; r < D; ++r)
    for (int c = 0; c < D; ++c) f.A(r, c) += 0.4 * n(g);
  if (decoupled_input) {
    for (int c = 1; c < D; ++c) f.A(0, c) = f.A(c, 0) = 0;
    f.A(0, 0) = 1.0 + 0.1 * n(g);
  }
  f.b = VecN<double, GDM>::Zero(D);
  for (int r = 0; r < D; ++r) f.b[r] = 0.3 * n(g);
}
}  // namespace

TEST_CASE("generic evaluate equals the straightforward dense evaluation", "[runtime][generic]") {
  auto g = bipose_test::rng(601);
  const ReproductionOrder orders[2] = {ReproductionOrder::product_then_gmr, ReproductionOrder::gmr_then_product};
  for (int D : {2, 4, 9, 16})
    for (int P : {1, 3})
      for (ReproductionOrder order : orders) {
        bipose_test::FactoryOptions o;
        o.K = 7;
        o.P = P;
        o.eig_lo = 0.05;
        o.eig_hi = 0.5;
        const auto bytes = bipose_test::make_model_file(g, o, false, D);
        REQUIRE(!bytes.empty());
        auto m = std::make_unique<GModel>();
        auto ws = std::make_unique<GWs>();
        REQUIRE(m->load(bytes.data(), bytes.size(), order) == Status::ok);
        const bipose_test::DenseReference dense(bytes);
        TaskFrame<double, GDM> frames[GPM];
        double worst = 0;
        for (int c = 0; c < 40; ++c) {
          if (c % 4 == 0)  // frames change every 4th call; cached in between
            for (int j = 0; j < P; ++j) random_frame(g, D, order == ReproductionOrder::gmr_then_product, frames[j]);
          std::vector<Eigen::MatrixXd> A;
          std::vector<Eigen::VectorXd> b;
          for (int j = 0; j < P; ++j) {
            A.emplace_back(frames[j].A);
            b.emplace_back(frames[j].b);
          }
          const double t = 8.0 * std::uniform_real_distribution<double>(0, 1)(g);
          double out[GDM];
          REQUIRE(outputs_valid(evaluate(*m, *ws, frames, t, out)));
          const Eigen::VectorXd ref = dense.eval(order, A, b, t).x;
          for (int i = 0; i < D - 1; ++i) worst = std::max(worst, std::abs(out[i] - ref[i]) / (1 + std::abs(ref[i])));
        }
        INFO("D " << D << " P " << P << " order " << order_name(order) << " worst rel " << worst);
        CHECK(worst < 1e-9);
      }
}

TEST_CASE("generic evaluate after another model is loaded and reset() equals a fresh workspace", "[runtime][generic]") {
  // The workspace keeps the model's components (and the frames' transforms)
  // between calls: reset() must drop them, or the second model is evaluated
  // with the first one's.
  auto g = bipose_test::rng(604);
  bipose_test::FactoryOptions o;
  o.K = 7;
  o.P = 3;
  const int D = 9;
  const auto first = bipose_test::make_model_file(g, o, false, D);
  const auto second = bipose_test::make_model_file(g, o, false, D);
  auto m = std::make_unique<GModel>();
  auto ws = std::make_unique<GWs>();
  auto fresh = std::make_unique<GWs>();
  TaskFrame<double, GDM> frames[GPM];
  for (int j = 0; j < o.P; ++j) random_frame(g, D, false, frames[j]);
  double out[GDM], ref[GDM];
  REQUIRE(m->load(first.data(), first.size()) == Status::ok);
  REQUIRE(outputs_valid(evaluate(*m, *ws, frames, 1.5, out)));
  REQUIRE(m->load(second.data(), second.size()) == Status::ok);
  ws->reset();
  REQUIRE(outputs_valid(evaluate(*m, *ws, frames, 1.5, out)));
  REQUIRE(outputs_valid(evaluate(*m, *fresh, frames, 1.5, ref)));
  for (int i = 0; i < D - 1; ++i) CHECK(out[i] == ref[i]);
}

TEST_CASE("generic evaluate refuses singular / coupled frames", "[runtime][generic]") {
  auto g = bipose_test::rng(602);
  bipose_test::FactoryOptions o;
  o.K = 3;
  o.P = 1;
  const auto bytes = bipose_test::make_model_file(g, o, false, 4);
  auto m = std::make_unique<GModel>();
  auto ws = std::make_unique<GWs>();
  double out[GDM];
  TaskFrame<double, GDM> f;
  f.A = MatN<double, GDM>::Zero(4, 4);
  f.b = VecN<double, GDM>::Zero(4);
  CHECK(evaluate(*m, *ws, &f, 0.0, out) == Status::no_model);
  REQUIRE(m->load(bytes.data(), bytes.size()) == Status::ok);
  CHECK(evaluate(*m, *ws, &f, 0.0, out) == Status::bad_argument);
  f.A = MatN<double, GDM>::Identity(5, 5);
  f.b = VecN<double, GDM>::Zero(5);
  CHECK(evaluate(*m, *ws, &f, 0.0, out) == Status::bad_argument);  // wrong size
  REQUIRE(m->load(bytes.data(), bytes.size(), ReproductionOrder::gmr_then_product) == Status::ok);
  ws->reset();
  f.A = MatN<double, GDM>::Identity(4, 4);
  f.b = VecN<double, GDM>::Zero(4);
  f.A(0, 2) = 0.5;  // input coupled to an output: not allowed in gmr_then_product
  CHECK(evaluate(*m, *ws, &f, 0.0, out) == Status::bad_argument);
  f.A(0, 2) = 0.0;
  CHECK(evaluate(*m, *ws, &f, 0.0, out) == Status::ok);
  f.b[1] = std::numeric_limits<double>::quiet_NaN();
  CHECK(evaluate(*m, *ws, &f, 0.0, out) == Status::non_finite_input);
}

TEST_CASE("bimanual fast path equals the generic path on the same frames", "[runtime][generic]") {
  auto g = bipose_test::rng(603);
  for (ReproductionOrder order : {ReproductionOrder::product_then_gmr, ReproductionOrder::gmr_then_product}) {
    const auto bytes = bipose_test::make_model_file(g, bipose_test::FactoryOptions{});
    // test_reproducer.cpp's capacity: one instantiation per unity-built executable.
    auto rep = std::make_unique<Reproducer<double, 16, 2>>();
    auto gm = std::make_unique<GModel>();
    auto gws = std::make_unique<GWs>();
    REQUIRE(rep->load(bytes.data(), bytes.size(), order) == Status::ok);
    REQUIRE(gm->load(bytes.data(), bytes.size(), order) == Status::ok);
    double worst = 0;
    for (int c = 0; c < 50; ++c) {
      Pose<double> l, r, o;
      l.p = Vec3<double>::Random();
      r.p = Vec3<double>::Random();
      o.p = Vec3<double>::Random();
      l.q = bipose_test::random_quat(g);
      r.q = bipose_test::random_quat(g);
      o.q = bipose_test::random_quat(g);
      const double t = 0.15 * c;
      double xb[14] = {}, xg[GDM] = {};
      REQUIRE(outputs_valid(regress_bimanual(rep->model(), rep->workspace(), t, l, r, o, xb)));
      // Generic frames built from the aligned poses, as the runtime aligns them.
      const Quat<double>* refs = rep->model().quat_ref;
      l.q = align_hemisphere(l.q, refs[0]);
      r.q = align_hemisphere(r.q, refs[1]);
      o.q = align_hemisphere(o.q, refs[2]);
      TaskFrame<double, GDM> fr[2];
      const Frame<double, 15> f1 = partner_frame(l, r), f2 = object_frame(o);
      fr[0].A = f1.A;
      fr[0].b = f1.b;
      fr[1].A = f2.A;
      fr[1].b = f2.b;
      REQUIRE(outputs_valid(evaluate(*gm, *gws, fr, t, xg)));
      for (int i = 0; i < 14; ++i) worst = std::max(worst, std::abs(xb[i] - xg[i]));
    }
    INFO("worst " << worst);
    CHECK(worst < 1e-12);
  }
}
