// Rigid-motion equivariance of the bimanual regression (docs/runtime.md
// "Hemispheres"): moving and turning the whole scene (both end-effectors and
// the object) by any rigid motion g = (R, p) moves and turns the attractors
// the same way, x' = p + R x and e' = q_g e (up to the sign of e), in every
// path: the dense reference (testkit's DenseReference), the host reproduction
// (`bipose regress`, a product the tools use, not the reference), the runtime
// in double and float, both orders, and the fixed-point runtime
// (gmr-then-product). Each runtime path is also compared with the reference
// on the unmoved scene.
// Scenes come from the trained model with its recorded demonstration trace,
// and from random models with random poses. Draws: --prop-count (default
// 200 per source; CI runs a few thousand in all), e.g.
//   build/release/tests/runtime/test_equivariance --prop-count 1000000
// BIPOSE_EQUIVARIANCE_MODELS=N draws N random models per P instead of one
// (the first is the default's), each reported with its fixed point's worst
// scene against the reference (t, position and rotation error).
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdlib>
#include <memory>
#include <random>
#include <vector>

#include "bipose/runtime/evaluate.hpp"
#include "bipose/runtime/fixed/bimanual_q.hpp"
#include "bipose/runtime/model.hpp"
#include "bipose/train/model_io.hpp"
#include "bipose/train/reproduce.hpp"
#include "bipose/testkit/model_factory.hpp"
#include "bipose/testkit/reference.hpp"
#include "property.hpp"
#include "bipose/testkit/trace.hpp"
#include "bipose/testkit/replay_model.hpp"
#include "trace_scene.hpp"

using namespace bipose;

namespace {

constexpr int KM = 16, PM = 2;
using QModel = fx::BimanualModelQ<KM, PM>;

using bipose_test::Scene;
using bipose_test::trace_scene;

struct Rigid {
  Quat<double> q;
  Vec3<double> p;
  Pose<double> apply(const Pose<double>& a) const {
    Pose<double> r;
    r.p = p + qrotate(q, a.p);
    r.q = qmul(q, a.q);
    return r;
  }
};

Rigid random_motion(std::mt19937_64& g) {
  std::normal_distribution<double> n(0.0, 0.5);
  Rigid m;
  m.q = bipose_test::random_quat(g);  // uniform on SO(3)
  m.p = Vec3<double>(n(g), n(g), n(g));
  return m;
}

/// Largest position error [m] and rotation error [rad] of the moved scene's
/// attractors x1 against the unmoved ones x0 moved by g.
void compare(const Rigid& g, const double* x0, const double* x1, double& pos, double& ang) {
  pos = ang = 0;
  for (int a = 0; a < 2; ++a) {
    const int b = a * 7;
    const Vec3<double> p0(x0[b], x0[b + 1], x0[b + 2]), p1(x1[b], x1[b + 1], x1[b + 2]);
    const Quat<double> q0(x0[b + 3], x0[b + 4], x0[b + 5], x0[b + 6]), q1(x1[b + 3], x1[b + 4], x1[b + 5], x1[b + 6]);
    pos = std::fmax(pos, (p1 - (g.p + qrotate(g.q, p0))).norm());
    ang = std::fmax(ang, quat_angle(q1, qmul(g.q, q0)));  // sign-invariant
  }
}

/// Every path's attractors for one model file and order.
struct Paths {
  bipose_test::DenseReference ref;
  bipose::train::HostModel host;
  ReproductionOrder order;
  std::unique_ptr<Model<double, 15, KM, PM>> md = std::make_unique<Model<double, 15, KM, PM>>();
  std::unique_ptr<Model<float, 15, KM, PM>> mf = std::make_unique<Model<float, 15, KM, PM>>();
  std::unique_ptr<Workspace<double, KM>> wd = std::make_unique<Workspace<double, KM>>();
  std::unique_ptr<Workspace<float, KM>> wf = std::make_unique<Workspace<float, KM>>();
  std::unique_ptr<QModel> mq = std::make_unique<QModel>();
  std::unique_ptr<fx::WorkspaceQ<KM>> wq = std::make_unique<fx::WorkspaceQ<KM>>();
  bool fixed = false;
  bool trained;

  Paths(const std::vector<std::uint8_t>& bytes, ReproductionOrder o, bool trained_model)
      : ref(bytes), host(bipose::train::parse_model("model", bytes)), order(o), trained(trained_model) {
    REQUIRE(md->load(bytes.data(), bytes.size(), o) == Status::ok);
    REQUIRE(mf->load(bytes.data(), bytes.size(), o) == Status::ok);
    fixed = o == ReproductionOrder::gmr_then_product && mq->load<double>(bytes.data(), bytes.size()) == Status::ok;
  }
  void ref_x(const Scene& s, double* x) const {
    const Eigen::VectorXd r = ref.bimanual(order, s.t, s.left, s.right, s.object).x;
    for (int i = 0; i < 14; ++i) x[i] = r[i];
  }
  void host_x(const Scene& s, double* x) const {
    const auto r = bipose::train::reproduce_bimanual(host.gmm, host.info, s.t, s.left, s.right, s.object,
                                                    order);
    for (int i = 0; i < 14; ++i) x[i] = r.mu[i];
  }
  bool double_x(const Scene& s, double* x) {
    wd->reset();
    return outputs_valid(regress_bimanual(*md, *wd, s.t, s.left, s.right, s.object, x));
  }
  bool float_x(const Scene& s, double* x) {
    auto cast = [](const Pose<double>& p) {
      Pose<float> r;
      r.p = p.p.cast<float>();
      r.q = p.q.cast<float>();
      return r;
    };
    wf->reset();
    float xf[14];
    if (!outputs_valid(regress_bimanual(*mf, *wf, float(s.t), cast(s.left), cast(s.right), cast(s.object), xf)))
      return false;
    for (int i = 0; i < 14; ++i) x[i] = xf[i];
    return true;
  }
  bool fixed_x(const Scene& s, double* x) {
    auto to_q = [](const Pose<double>& p) {
      fx::PoseQ r;
      for (int i = 0; i < 3; ++i) r.p[i] = fx::q_of(p.p[i], fx::kPFrac);
      for (int i = 0; i < 4; ++i) r.q[i] = fx::q_of(p.q[i], fx::kQFrac);
      return r;
    };
    std::int32_t xq[14];
    if (!outputs_valid(fx::regress_bimanual_q(*mq, *wq, fx::q_of(s.t, fx::kTFrac), to_q(s.left), to_q(s.right),
                                              to_q(s.object), xq)))
      return false;
    for (int a = 0; a < 2; ++a) {
      for (int i = 0; i < 3; ++i) x[a * 7 + i] = std::ldexp(double(xq[a * 7 + i]), -fx::kPFrac);
      for (int i = 0; i < 4; ++i) x[a * 7 + 3 + i] = std::ldexp(double(xq[a * 7 + 3 + i]), -fx::kQFrac);
    }
    return true;
  }
};

struct Worst {
  double pos = 0, ang = 0;
  double t_pos = 0, t_ang = 0;  ///< the scene times of the two worsts
  int n = 0;
  void add(double p, double a, double t) {
    if (p > pos) pos = p, t_pos = t;
    if (a > ang) ang = a, t_ang = t;
    ++n;
  }
};

enum { kHost, kDouble, kFloat, kFixed, kReference, kPaths };

/// Checks one scene and motion on every path; tolerances: 1e-9 (m, rad) in
/// double, 1e-4 in float, the fixed point's documented accuracy
/// (docs/fixed-point.md: 0.05 mm and 0.01 degree, five times its measured
/// worst). w[path]: equivariance; c[path]: the path against the reference on
/// the unmoved scene, to the same tolerances.
void check_scene(Paths& p, const Scene& s, const Rigid& g, Worst* w, Worst* c) {
  Scene m;
  m.t = s.t;
  m.left = g.apply(s.left);
  m.right = g.apply(s.right);
  m.object = g.apply(s.object);
  const Rigid same{Quat<double>(1, 0, 0, 0), Vec3<double>::Zero()};
  double r0[14], x0[14], x1[14], pos, ang;
  auto check = [&](Worst& into, double tol_pos, double tol_ang) {
    into.add(pos, ang, s.t);
    CHECK(pos <= tol_pos);
    CHECK(ang <= tol_ang);
  };
  p.ref_x(s, r0);
  p.ref_x(m, x1);
  compare(g, r0, x1, pos, ang);
  check(w[kReference], 1e-9, 1e-9);
  p.host_x(s, x0);
  p.host_x(m, x1);
  compare(g, x0, x1, pos, ang);
  check(w[kHost], 1e-9, 1e-9);
  compare(same, r0, x0, pos, ang);
  check(c[kHost], 1e-9, 1e-9);
  REQUIRE(p.double_x(s, x0));
  REQUIRE(p.double_x(m, x1));
  compare(g, x0, x1, pos, ang);
  check(w[kDouble], 1e-9, 1e-9);
  compare(same, r0, x0, pos, ang);
  check(c[kDouble], 1e-9, 1e-9);
  if (p.float_x(s, x0) && p.float_x(m, x1)) {
    compare(g, x0, x1, pos, ang);
    check(w[kFloat], 1e-4, 1e-4);
    compare(same, r0, x0, pos, ang);
    check(c[kFloat], 1e-4, 1e-4);
  }
  if (p.fixed && p.fixed_x(s, x0) && p.fixed_x(m, x1)) {
    compare(g, x0, x1, pos, ang);
    check(w[kFixed], 5e-5, 0.01 * M_PI / 180);
    compare(same, r0, x0, pos, ang);
    // The documented accuracy holds for trained models. Random factory models
    // get 2e-4 m, 2e-3 rad (measured worst 5.0e-5 m, 5.6e-4 rad over 10
    // models x 20 000 draws, BIPOSE_EQUIVARIANCE_MODELS=10 --prop-count
    // 20000): their components' means lie far apart (positions +-0.4 m and
    // orientations independent on S^3, where a trained model's neighbours
    // are close), so the mixture's spread d = m_k - m is ~1 instead of
    // ~0.01, and the random poses make the frames disagree by ~1 (m, and in
    // quaternion components): the covariance's 2^-20 weight cut and the Q16
    // time and log weights are amplified by both, the rotation also by the
    // short mixture quaternion (|q| down to ~0.05 before normalisation).
    if (p.trained)
      check(c[kFixed], 5e-5, 0.01 * M_PI / 180);
    else
      check(c[kFixed], 2e-4, 2e-3);
  }
}

void report(const char* what, const Worst* w, const Worst* c) {
  const char* names[kPaths] = {"host", "double", "float", "fixed", "reference"};
  for (int i = 0; i < kPaths; ++i)
    if (w[i].n > 0)
      std::printf("equivariance %s %s: %d draws, worst %.3g m, %.3g rad\n", what, names[i], w[i].n, w[i].pos,
                  w[i].ang);
  for (int i = 0; i < kPaths; ++i)
    if (c[i].n > 0)
      std::printf("vs reference %s %s: %d draws, worst %.3g m, %.3g rad\n", what, names[i], c[i].n, c[i].pos,
                  c[i].ang);
}

}  // namespace

TEST_CASE("rigid motions of the whole scene move the attractors alike: trained model, demonstration poses",
          "[runtime][equivariance][property]") {
  const std::vector<std::uint8_t> bytes(bipose_replay_model, bipose_replay_model + bipose_replay_model_size);
  auto g = bipose_test::rng(0xE9);
  std::uniform_int_distribution<int> row(0, bipose_target::kTraceRows - 1);
  std::normal_distribution<double> off(0.0, 0.03);
  for (ReproductionOrder o : {ReproductionOrder::product_then_gmr, ReproductionOrder::gmr_then_product}) {
    Paths p(bytes, o, true);
    Worst w[kPaths], c[kPaths];
    for (std::uint64_t i = 0; i < bipose_test::prop_count(); ++i) {
      Scene s = trace_scene(row(g));
      // Hands off the demonstrated pose (a push): the frames disagree.
      s.right.p += Vec3<double>(off(g), off(g), off(g));
      s.right.q = qmul(qexp(Vec3<double>(4 * off(g), 4 * off(g), 4 * off(g))), s.right.q);
      check_scene(p, s, random_motion(g), w, c);
    }
    report((std::string("trained ") + order_name(o)).c_str(), w, c);
  }
}

TEST_CASE("rigid motions of the whole scene move the attractors alike: random models and poses, P = 1 and 2",
          "[runtime][equivariance][property]") {
  auto g = bipose_test::rng(0xEA);
  std::uniform_real_distribution<double> u(-0.5, 0.5), ut(0.0, 8.0);
  const char* models_env = std::getenv("BIPOSE_EQUIVARIANCE_MODELS");
  const int models = models_env != nullptr && std::atoi(models_env) > 1 ? std::atoi(models_env) : 1;
  for (int P : {2, 1})
    for (int model = 0; model < models; ++model) {
      bipose_test::FactoryOptions fo;
      fo.K = 6;
      fo.P = P;
      const std::vector<std::uint8_t> bytes = bipose_test::make_model_file(g, fo);
      REQUIRE(!bytes.empty());
      for (ReproductionOrder o : {ReproductionOrder::product_then_gmr, ReproductionOrder::gmr_then_product}) {
        Paths p(bytes, o, false);
        Worst w[kPaths], c[kPaths];
        for (std::uint64_t i = 0; i < bipose_test::prop_count(); ++i) {
          Scene s;
          s.t = ut(g);
          Pose<double>* ps[3] = {&s.left, &s.right, &s.object};
          for (Pose<double>* q : ps) {
            q->p = Vec3<double>(u(g), u(g), u(g));
            q->q = bipose_test::random_quat(g);
          }
          check_scene(p, s, random_motion(g), w, c);
        }
        report((std::string(P == 2 ? "random P=2 " : "random P=1 ") + order_name(o)).c_str(), w, c);
        if (models > 1 && p.fixed)
          std::printf("fixed vs reference, random P=%d model %d: worst %.3g m (t %.4f s), %.3g rad (t %.4f s)\n", P,
                      model, c[kFixed].pos, c[kFixed].t_pos, c[kFixed].ang, c[kFixed].t_ang);
      }
    }
}
