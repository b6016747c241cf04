// Properties of the variable-impedance policy (impedance.hpp): positive
// definite gains within [k_min, k_max] with D = 2 zeta sqrt(K); the rate
// bound K_n <= (1 + r) K_{n-1} over random covariance sequences; NaN, huge or
// indefinite covariances and garbage inputs fall back to the fixed gains with
// a visible source and no NaN; zero allocations; variable gains off is the
// default tick bit for bit.
#include <catch2/catch.hpp>
#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <memory>
#include <random>
#include <vector>

#include "bipose/testkit/alloc_counter.hpp"
#include "bipose/runtime/impedance.hpp"
#include "kinematic_plant.hpp"
#include "property.hpp"
#include "tick_input.hpp"
#include "bipose/testkit/random_draws.hpp"
#include "trace_scene.hpp"
#include "bipose/testkit/replay_model.hpp"

using namespace bipose;

namespace {

Mat3<double> random_rotation(std::mt19937_64& g) { return quat_to_rotation<double>(bipose_test::random_quat(g)); }

/// Random SPD covariance, eigenvalues log-uniform over [lo, hi].
Mat3<double> random_covariance(std::mt19937_64& g, double lo, double hi) {
  std::uniform_real_distribution<double> u(std::log(lo), std::log(hi));
  const Mat3<double> R = random_rotation(g);
  const Vec3<double> l(std::exp(u(g)), std::exp(u(g)), std::exp(u(g)));
  return R * l.asDiagonal() * R.transpose();
}

/// Largest eigenvalue of L^-1 (B - A) L^-T, A = L L^T: the relative increase from A to B.
double relative_increase(const Mat3<double>& A, const Mat3<double>& B) {
  const Eigen::Matrix3d L = Eigen::LLT<Eigen::Matrix3d>(A).matrixL();
  const Eigen::Matrix3d Li = L.inverse();
  const Eigen::Matrix3d X = Li * (B - A) * Li.transpose();
  return Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(0.5 * (X + X.transpose())).eigenvalues().maxCoeff();
}

TickInput<double> input_of(const bipose_test::Scene& s) {
  return bipose_test::scene_input(s, Vec3<double>(0.02, -0.01, 0.03), Vec3<double>(-0.1, 0.05, 0.2));
}

bool finite(const TickOutput<double>& o) {
  return o.left.attractor_p.allFinite() && o.left.attractor_q.allFinite() && o.left.acc_lin.allFinite() &&
         o.left.acc_ang.allFinite() && o.right.attractor_p.allFinite() && o.right.attractor_q.allFinite() &&
         o.right.acc_lin.allFinite() && o.right.acc_ang.allFinite();
}

}  // namespace

TEST_CASE("symmetric_eigen3: orthogonal V, V diag(l) V^T = A, NaN refused", "[runtime][impedance][property]") {
  auto g = bipose_test::rng(0x1A);
  std::normal_distribution<double> n(0, 1);
  std::uniform_real_distribution<double> sc(-12, 6);
  double worst = 0;
  for (std::uint64_t i = 0; i < bipose_test::prop_count(); ++i) {
    Mat3<double> A;
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) A(r, c) = n(g) * std::pow(10.0, sc(g));
    const Mat3<double> As = 0.5 * (A + A.transpose());  // not in place: Eigen's transpose aliases
    A = As;
    if (i % 5 == 0) A(0, 1) = A(1, 0) = 0;  // partly diagonal
    if (i % 7 == 0) A = Mat3<double>::Identity() * n(g);  // repeated eigenvalues
    Vec3<double> l;
    Mat3<double> V;
    REQUIRE(symmetric_eigen3(A, l, V));
    const double scale = std::max(A.norm(), 1e-300);
    worst = std::max(worst, (V * l.asDiagonal() * V.transpose() - A).norm() / scale);
    CHECK((V.transpose() * V - Mat3<double>::Identity()).norm() <= 1e-14);
  }
  CHECK(worst <= 1e-14);
  Mat3<double> A = Mat3<double>::Identity();
  A(1, 2) = std::nan("");
  Vec3<double> l;
  Mat3<double> V;
  CHECK(!symmetric_eigen3(A, l, V));
  A(1, 2) = std::numeric_limits<double>::infinity();
  CHECK(!symmetric_eigen3(A, l, V));
}

TEST_CASE("gain policy: PD within [k_min, k_max], D = 2 zeta sqrt(K), rate bound over random sequences",
          "[runtime][impedance][property]") {
  auto g = bipose_test::rng(0x1B);
  std::uniform_real_distribution<double> ukmin(1, 300), uratio(1, 30), uzeta(0.3, 2), usig(1e-3, 0.1);
  std::uniform_int_distribution<int> ulen(2, 60);
  double worst_rate = 0;
  int limited = 0, steps = 0;
  for (std::uint64_t i = 0; i < bipose_test::prop_count(); ++i) {
    StiffnessRange<double> r;
    r.k_min = ukmin(g);
    r.k_max = std::min(1e4, r.k_min * uratio(g));
    r.sigma_ref = usig(g);
    const double zeta = uzeta(g), h = 1e-3;
    const double rate = 0.9 * stiffness_rate_bound(r, zeta) * h;
    PartGains<double> prev_g;
    bool have = false;
    const int len = ulen(g);
    for (int n = 0; n < len; ++n, ++steps) {
      // Variances around sigma_ref^2, jumping by orders of magnitude.
      const Mat3<double> sigma = random_covariance(g, 1e-3 * r.sigma_ref * r.sigma_ref, 1e3 * r.sigma_ref * r.sigma_ref);
      PartGains<double> pg;
      REQUIRE(rt::part_gains(r, zeta, rate, 1e4, sigma, have ? &prev_g.K : nullptr, pg));
      CHECK((pg.K - pg.K.transpose()).norm() == 0);
      const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> ek(pg.K), ed(pg.D);
      CHECK(ek.eigenvalues().minCoeff() >= r.k_min * (1 - 1e-12));
      CHECK(ek.eigenvalues().maxCoeff() <= r.k_max * (1 + 1e-12));
      CHECK(ed.eigenvalues().minCoeff() > 0);
      CHECK((pg.D * pg.D - 4 * zeta * zeta * pg.K).norm() <= 1e-9 * pg.K.norm());
      CHECK(pg.k[0] <= pg.k[1]);
      CHECK(pg.k[1] <= pg.k[2]);
      if (have) {
        const double inc = relative_increase(prev_g.K, pg.K);
        worst_rate = std::max(worst_rate, inc / rate);
        CHECK(inc <= rate * (1 + 1e-6) + 1e-12);
        limited += pg.rate_limited ? 1 : 0;
      }
      prev_g = pg;
      have = true;
    }
  }
  std::printf("gain policy: %d steps, %d rate-limited, worst increase / bound %.6f\n", steps, limited, worst_rate);
  CHECK(limited > 0);  // the sequences do exercise the bound
}

TEST_CASE("gain policy: stiffness follows the precision (stiff where the variance is small)",
          "[runtime][impedance]") {
  StiffnessRange<double> r{100, 1000, 0.01};
  PartGains<double> a, b;
  REQUIRE(rt::part_gains(r, 1.0, 1.0, 1e4, Mat3<double>(Vec3<double>(1e-6, 1e-4, 4e-4).asDiagonal()), static_cast<const Mat3<double>*>(nullptr), a));
  CHECK(a.K(0, 0) == Approx(1000));  // variance below sigma_ref^2: k_max
  CHECK(a.K(1, 1) == Approx(1000));  // at sigma_ref^2
  CHECK(a.K(2, 2) == Approx(250));   // 4 sigma_ref^2: a quarter
  REQUIRE(rt::part_gains(r, 1.0, 1.0, 1e4, Mat3<double>(Vec3<double>(1, 1, 0).asDiagonal()), static_cast<const Mat3<double>*>(nullptr), b));
  CHECK(b.K(0, 0) == Approx(100));   // large variance: k_min
  CHECK(b.K(2, 2) == Approx(1000));  // zero variance: k_max
}

TEST_CASE("gain policy faults: NaN, Inf, huge or indefinite covariance refused", "[runtime][impedance]") {
  StiffnessRange<double> r{100, 1000, 0.01};
  PartGains<double> pg;
  const double bad[] = {std::nan(""), std::numeric_limits<double>::infinity(), 1e300, -1.0};
  for (double v : bad) {
    Mat3<double> s = Mat3<double>::Identity() * 1e-4;
    s(0, 0) = v;
    CHECK(!rt::part_gains(r, 1.0, 0.01, 1e4, s, static_cast<const Mat3<double>*>(nullptr), pg));
  }
  Mat3<double> prev = Mat3<double>::Identity();
  prev(2, 2) = std::nan("");
  CHECK(!rt::part_gains(r, 1.0, 0.01, 1e4, Mat3<double>(Mat3<double>::Identity() * 1e-4), &prev, pg));
  ImpedanceConfig<double> c;
  CHECK(validate(c) == Status::ok);
  c.pos[1].k_min = 2000;  // above k_max
  CHECK(validate(c) == Status::bad_argument);
  c = ImpedanceConfig<double>{};
  c.rot[0].sigma_ref = std::nan("");
  CHECK(validate(c) == Status::bad_argument);
  c = ImpedanceConfig<double>{};
  c.rate_fraction = 1.5;
  CHECK(validate(c) == Status::bad_argument);
}

TEST_CASE("ImpedanceReproducer: variable off is the default tick bit for bit, on, finite and in range",
          "[runtime][impedance]") {
  for (ReproductionOrder o : {ReproductionOrder::product_then_gmr, ReproductionOrder::gmr_then_product}) {
    auto plain = std::make_unique<Reproducer<double, 16, 2>>();
    auto imp = std::make_unique<ImpedanceReproducer<double, 16, 2>>();
    auto var = std::make_unique<ImpedanceReproducer<double, 16, 2>>();
    REQUIRE(plain->load(bipose_replay_model, bipose_replay_model_size, o) == Status::ok);
    REQUIRE(imp->load(bipose_replay_model, bipose_replay_model_size, o) == Status::ok);
    REQUIRE(var->load(bipose_replay_model, bipose_replay_model_size, o) == Status::ok);
    CHECK(!imp->variable());
    var->set_variable(true);
    int variable_ticks = 0;
    for (int row = 0; row < bipose_target::kTraceRows; ++row) {
      const TickInput<double> in = input_of(bipose_test::trace_scene(row));
      TickOutput<double> a, b, c;
      REQUIRE(plain->tick(in, a) == imp->tick(in, b));
      REQUIRE(bipose_test::bitwise_equal(a, b));
      CHECK(imp->gain_source() == GainSource::fixed);
      const Status sc = var->tick(in, c);
      CHECK(sc == a.status);
      CHECK(finite(c));
      // The attractors do not depend on the gains.
      CHECK(c.left.attractor_p == a.left.attractor_p);
      CHECK(c.right.attractor_q == a.right.attractor_q);
      if (var->gain_source() == GainSource::variable) {
        ++variable_ticks;
        const ImpedanceConfig<double>& cfg = var->config();
        for (int arm = 0; arm < 2; ++arm) {
          const auto& pp = var->impedance().part[arm][0];
          const auto& pr = var->impedance().part[arm][1];
          CHECK(pp.k[0] >= cfg.pos[arm].k_min * (1 - 1e-12));
          CHECK(pp.k[2] <= cfg.pos[arm].k_max * (1 + 1e-12));
          CHECK(pr.k[0] >= cfg.rot[arm].k_min * (1 - 1e-12));
          CHECK(pr.k[2] <= cfg.rot[arm].k_max * (1 + 1e-12));
        }
      }
    }
    CHECK(variable_ticks == bipose_target::kTraceRows);
  }
}

TEST_CASE("staged policy: one part per update, the rate bound per update, exact covariance and gains on a still scene",
          "[runtime][impedance][property]") {
  for (ReproductionOrder o : {ReproductionOrder::product_then_gmr, ReproductionOrder::gmr_then_product}) {
    auto staged = std::make_unique<ImpedanceReproducer<double, 16, 2>>();
    auto exact = std::make_unique<ImpedanceReproducer<double, 16, 2>>();
    REQUIRE(staged->load(bipose_replay_model, bipose_replay_model_size, o) == Status::ok);
    REQUIRE(exact->load(bipose_replay_model, bipose_replay_model_size, o) == Status::ok);
    ImpedanceConfig<double> cfg;
    REQUIRE(cfg.staged);  // the default
    cfg.staged = false;
    REQUIRE(exact->configure(cfg) == Status::ok);
    staged->set_variable(true);
    exact->set_variable(true);
    const ImpedanceConfig<double>& sc = staged->config();
    // Along the trace: at most one part changes per tick, and a part's
    // stiffness rises by at most kStagedInterval r between its updates.
    Mat3<double> last[2][2];
    bool seen[2][2] = {{false, false}, {false, false}};
    int updates = 0;
    double worst = 0;
    for (int row = 0; row < bipose_target::kTraceRows; ++row) {
      TickOutput<double> out;
      REQUIRE(outputs_valid(staged->tick(input_of(bipose_test::trace_scene(row)), out)));
      REQUIRE(staged->gain_source() == GainSource::variable);
      REQUIRE(finite(out));
      int changed = 0;
      for (int a = 0; a < 2; ++a)
        for (int p = 0; p < 2; ++p) {
          const Mat3<double>& Kn = staged->impedance().part[a][p].K;
          if (row > 0 && Kn != last[a][p]) {
            ++changed;
            if (seen[a][p]) {  // the first update starts from the clamped fixed gains, unlimited
              const StiffnessRange<double>& r = p == 0 ? sc.pos[a] : sc.rot[a];
              const double bound = kStagedInterval * sc.rate_fraction * stiffness_rate_bound(r, sc.zeta) * sc.period;
              const double inc = relative_increase(last[a][p], Kn);
              worst = std::max(worst, inc / bound);
              CHECK(inc <= bound * (1 + 1e-6) + 1e-12);
            }
            seen[a][p] = true;
            ++updates;
          }
          last[a][p] = Kn;
        }
      CHECK(changed <= 1);
    }
    CHECK(updates > bipose_target::kTraceRows / (2 * kStagedEvery));
    std::printf("staged policy (%s): %d part updates in %d ticks, worst increase / bound %.4f\n",
                o == ReproductionOrder::product_then_gmr ? "product-then-gmr" : "gmr-then-product", updates,
                bipose_target::kTraceRows, worst);
    // A still scene: once every component and part has been refreshed, the
    // staged covariance and gains are the exact policy's.
    staged->reset();
    exact->reset();
    const TickInput<double> in = input_of(bipose_test::trace_scene(100));
    TickOutput<double> a, b;
    const int K = staged->reproducer().model().K;
    for (int i = 0; i < 2000; ++i) {
      REQUIRE(outputs_valid(staged->tick(in, a)));
      REQUIRE(outputs_valid(exact->tick(in, b)));
      if (i == K + kStagedInterval)
        for (int arm = 0; arm < 2; ++arm) {
          const ArmCovariance<double>& cs = staged->covariance().arm[arm];
          const ArmCovariance<double>& ce = exact->covariance().arm[arm];
          CHECK((cs.pos - ce.pos).norm() <= 1e-12 * ce.pos.norm());
          CHECK((cs.rot - ce.rot).norm() <= 1e-12 * ce.rot.norm());
        }
    }
    for (int arm = 0; arm < 2; ++arm)
      for (int p = 0; p < 2; ++p) {
        const Mat3<double>& Ks = staged->impedance().part[arm][p].K;
        const Mat3<double>& Ke = exact->impedance().part[arm][p].K;
        CHECK((Ks - Ke).norm() <= 1e-9 * Ke.norm());
      }
    CHECK((a.left.acc_lin - b.left.acc_lin).norm() <= 1e-9 * (1 + b.left.acc_lin.norm()));
    CHECK((a.right.acc_ang - b.right.acc_ang).norm() <= 1e-9 * (1 + b.right.acc_ang.norm()));
  }
}

TEST_CASE("staged policy: components whose weight returns after a jump in t enter with fresh blocks",
          "[runtime][impedance]") {
  // A still scene at t = 1 s until every part is the exact policy's, then t
  // jumps to 3 s, where components weigh that were below the time weights'
  // floor (not formed) before: each part updated after the jump must still
  // be the exact policy's, so those components' blocks were refreshed on the
  // first tick that formed them, not on their turn.
  auto staged = std::make_unique<ImpedanceReproducer<double, 16, 2>>();
  auto exact = std::make_unique<ImpedanceReproducer<double, 16, 2>>();
  const ReproductionOrder o = ReproductionOrder::product_then_gmr;
  REQUIRE(staged->load(bipose_replay_model, bipose_replay_model_size, o) == Status::ok);
  REQUIRE(exact->load(bipose_replay_model, bipose_replay_model_size, o) == Status::ok);
  ImpedanceConfig<double> cfg;
  cfg.staged = false;
  REQUIRE(exact->configure(cfg) == Status::ok);
  staged->set_variable(true);
  exact->set_variable(true);
  staged->reproducer().limits().max_time_step = 10.0;  // the jump is not a fault here
  exact->reproducer().limits().max_time_step = 10.0;
  TickInput<double> in = input_of(bipose_test::trace_scene(100));
  in.t = 1.0;
  const int K = staged->reproducer().model().K;
  TickOutput<double> a, b;
  std::vector<bool> unformed_before(std::size_t(K), false);
  for (int i = 0; i < 3 * K + 3 * kStagedInterval; ++i) {
    if (i == 2 * K + kStagedInterval) {
      const double* w = staged->reproducer().workspace().product.w;
      for (int k = 0; k < K; ++k) unformed_before[std::size_t(k)] = w[k] == 0.0;
      in.t = 3.0;
    }
    REQUIRE(outputs_valid(staged->tick(in, a)));
    REQUIRE(outputs_valid(exact->tick(in, b)));
    if (i < K + kStagedInterval) continue;
    const unsigned blocks = staged->covariance().blocks;  // the part this tick updated, if any
    for (int arm = 0; arm < 2; ++arm) {
      const ArmCovariance<double>& cs = staged->covariance().arm[arm];
      const ArmCovariance<double>& ce = exact->covariance().arm[arm];
      INFO("tick " << i << " arm " << arm << " blocks " << blocks);
      if ((blocks >> (2 * arm)) & 1u) CHECK((cs.pos - ce.pos).norm() <= 1e-12 * ce.pos.norm());
      if ((blocks >> (2 * arm + 1)) & 1u) CHECK((cs.rot - ce.rot).norm() <= 1e-12 * ce.rot.norm());
    }
  }
  // Components that were not formed at 1 s weigh at 3 s: the case under test.
  int returned = 0;
  for (int k = 0; k < K; ++k)
    returned += unformed_before[std::size_t(k)] && staged->reproducer().workspace().product.w[k] != 0.0 ? 1 : 0;
  CHECK(returned > 0);
}

TEST_CASE("ImpedanceReproducer fault injection: garbage inputs and corrupted covariance -> fixed-gain fallback, no NaN",
          "[runtime][impedance][property]") {
  auto g = bipose_test::rng(0x1C);
  std::uniform_int_distribution<int> row(0, bipose_target::kTraceRows - 1), pick(0, 9), field(0, 20);
  const double nasty[] = {std::nan(""), std::numeric_limits<double>::infinity(), -1e300, 1e300, 1e30, 0.0};
  // Every-tick: each garbage tick from a fresh state. Staged: one state over
  // all its ticks, so faults meet the staged updates, warm-ups and restarts.
  std::unique_ptr<ImpedanceReproducer<double, 16, 2>> reps[2];
  for (int m = 0; m < 2; ++m) {
    reps[m] = std::make_unique<ImpedanceReproducer<double, 16, 2>>();
    REQUIRE(reps[m]->load(bipose_replay_model, bipose_replay_model_size) == Status::ok);
    ImpedanceConfig<double> c;
    c.staged = m == 1;
    REQUIRE(reps[m]->configure(c) == Status::ok);
    reps[m]->set_variable(true);
  }
  int runtime_fb = 0, variable = 0, staged_updates = 0;
  for (std::uint64_t i = 0; i < bipose_test::prop_count() * 10; ++i) {
    const bool staged = i % 2 == 1;
    ImpedanceReproducer<double, 16, 2>* var = reps[staged ? 1 : 0].get();
    // Staged: the trace in order (time may not run backwards), from the start again at its end.
    const int r = staged ? int((i / 2) % std::uint64_t(bipose_target::kTraceRows)) : row(g);
    TickInput<double> in = input_of(bipose_test::trace_scene(r));
    if (!staged || r == 0) var->reset();
    if (pick(g) < (staged ? 1 : 6)) {
      double* fields[21] = {&in.t};
      for (int k = 0; k < 3; ++k) {
        fields[1 + k] = &in.left.p[k];
        fields[4 + k] = &in.left.v[k];
        fields[7 + k] = &in.right.w[k];
        fields[10 + k] = &in.object.p[k];
        fields[13 + k] = &in.right.p[k];
      }
      for (int k = 0; k < 4; ++k) fields[16 + k] = &in.left.q[k];
      fields[20] = &in.right.q[0];
      *fields[field(g)] = nasty[std::uniform_int_distribution<int>(0, 5)(g)];
    }
    TickOutput<double> out;
    const Status st = var->tick(in, out);
    REQUIRE(finite(out));
    if (!outputs_valid(st)) {
      CHECK(var->gain_source() == GainSource::fallback_runtime);
      ++runtime_fb;
    } else {
      CHECK((var->gain_source() == GainSource::variable || var->gain_source() == GainSource::fallback_numerical));
      variable += var->gain_source() == GainSource::variable ? 1 : 0;
    }
    if (staged && var->gain_source() == GainSource::variable)
      for (int a = 0; a < 2; ++a)
        for (int p = 0; p < 2; ++p) {
          const PartGains<double>& pg = var->impedance().part[a][p];
          CHECK(pg.K.allFinite());
          CHECK(pg.k[0] > 0);
          staged_updates += pg.rate_limited ? 1 : 0;
        }
  }
  std::printf("impedance fault injection: %d runtime fallbacks, %d variable ticks, %d rate-limited staged parts\n",
              runtime_fb, variable, staged_updates);
  CHECK(runtime_fb > 0);
  CHECK(variable > 0);
  CHECK(staged_updates > 0);  // the staged state did reach rate-limited updates between the faults
  // A corrupted covariance straight into the policy: the tick's fixed-gain output stays.
  auto rp = std::make_unique<Reproducer<double, 16, 2>>();
  auto cw = std::make_unique<CovarianceWorkspace<double, 16>>();
  REQUIRE(rp->load(bipose_replay_model, bipose_replay_model_size) == Status::ok);
  const ImpedanceConfig<double> cfg;
  for (double v : nasty) {
    if (v == 0.0 || v == 1e30) continue;
    const TickInput<double> in = input_of(bipose_test::trace_scene(row(g)));
    TickOutput<double> out, fixed_out;
    rp->reset();
    REQUIRE(outputs_valid(rp->tick(in, out, *cw)));
    fixed_out = out;
    cw->arm[1].rot(0, 2) = v;
    cw->arm[1].rot(2, 0) = v;
    ImpedanceState<double> st;
    ImpedanceOutput<double> io;
    CHECK(apply_variable_impedance(cfg, st, rp->model().gains, *cw, in, out, io) == GainSource::fallback_numerical);
    CHECK(bipose_test::bitwise_equal(out, fixed_out));
    CHECK(io.part[0][0].K(0, 0) == rp->model().gains[0].kp[0]);
  }
}

TEST_CASE("ImpedanceReproducer: zero allocations (load + 1e4 variable ticks, both orders, float and double)",
          "[runtime][impedance][alloc]") {
  auto rd = std::make_unique<ImpedanceReproducer<double, 16, 2>>();
  auto rf = std::make_unique<ImpedanceReproducer<float, 16, 2>>();
  for (ReproductionOrder o : {ReproductionOrder::product_then_gmr, ReproductionOrder::gmr_then_product}) {
    bipose_test::AllocationScope scope;
    REQUIRE(rd->load(bipose_replay_model, bipose_replay_model_size, o) == Status::ok);
    REQUIRE(rf->load(bipose_replay_model, bipose_replay_model_size, o) == Status::ok);
    rd->set_variable(true);
    rf->set_variable(true);
    int ok = 0;
    for (int i = 0; i < 10000; ++i) {
      const TickInput<double> in = input_of(bipose_test::trace_scene(i % bipose_target::kTraceRows));
      const TickInput<float> inf = bipose_test::cast_input<float>(in);  // the same scene, velocities too
      if (i % bipose_target::kTraceRows == 0) {
        rd->reset();
        rf->reset();
      }
      TickOutput<double> od;
      TickOutput<float> of;
      ok += outputs_valid(rd->tick(in, od)) && rd->gain_source() == GainSource::variable;
      ok += outputs_valid(rf->tick(inf, of)) && rf->gain_source() == GainSource::variable;
    }
    CHECK(ok == 20000);
    CHECK(scope.count() == 0);
  }
}

namespace {

struct LoopRun {
  std::vector<Vec3<double>> right_p;
  int variable_ticks = 0;
};

/// 2 s of closed loop on ideal unit-mass arms (kinematic_plant.hpp, integrated
/// as the policy integrates its reference) from the trace's first poses, the
/// object fixed, a push of `push` m/s^2 on the right arm over [0.5, 1.0) s.
LoopRun closed_loop(ImpedanceReproducer<double, 16, 2>& rep, const Vec3<double>& push,
                    std::vector<ArmMeasurement<double>>* states) {
  const bipose_test::Scene s0 = bipose_test::trace_scene(0);
  bipose_test::KinematicPlant plant;
  plant.place(s0.left, s0.right);
  const double h = bipose_test::KinematicPlant::kTick;
  REQUIRE(rep.config().period == h);
  rep.reset();  // a new reproduction: time starts again
  LoopRun run;
  for (int n = 0; n < 2000; ++n) {
    TickInput<double> in;
    in.t = s0.t + n * h;
    in.left = plant.measure(0);
    in.right = plant.measure(1);
    in.object = s0.object;
    TickOutput<double> out;
    const Status st = rep.tick(in, out);
    INFO("tick " << n << ": " << status_name(st));
    REQUIRE(outputs_valid(st));
    run.variable_ticks += rep.gain_source() == GainSource::variable;
    const double t = n * h;
    if (t >= 0.5 && t < 1.0) out.right.acc_lin += push;
    plant.command(out);
    plant.step();
    run.right_p.push_back(plant.measure(1).p);
    if (states != nullptr) {
      states->push_back(plant.measure(0));
      states->push_back(plant.measure(1));
    }
  }
  return run;
}

}  // namespace

TEST_CASE("variable gains act on the deviation from the fixed-gain reference: undisturbed the arms move as with "
          "fixed gains, a push meets the variable stiffness",
          "[runtime][impedance]") {
  for (ReproductionOrder o : {ReproductionOrder::product_then_gmr, ReproductionOrder::gmr_then_product}) {
    INFO(order_name(o));
    auto fixed = std::make_unique<ImpedanceReproducer<double, 16, 2>>();
    auto var = std::make_unique<ImpedanceReproducer<double, 16, 2>>();
    REQUIRE(fixed->load(bipose_replay_model, bipose_replay_model_size, o) == Status::ok);
    REQUIRE(var->load(bipose_replay_model, bipose_replay_model_size, o) == Status::ok);
    var->set_variable(true);
    // Undisturbed: the same motion (the attractors were learned for the fixed gains).
    std::vector<ArmMeasurement<double>> sf, sv;
    closed_loop(*fixed, Vec3<double>::Zero(), &sf);
    const LoopRun v0 = closed_loop(*var, Vec3<double>::Zero(), &sv);
    CHECK(v0.variable_ticks == 2000);
    double dp = 0, dq = 0, travel = 0;
    for (std::size_t i = 0; i < sf.size(); ++i) {
      dp = std::max(dp, (sf[i].p - sv[i].p).norm());
      dq = std::max(dq, quat_error(sf[i].q, sv[i].q).norm());
      travel = std::max(travel, (sf[i].p - sf[i % 2].p).norm());
    }
    INFO("max |p_variable - p_fixed| " << dp << " m, angle " << dq << " rad, travel " << travel << " m");
    CHECK(travel > 0.01);  // the arms do move
    CHECK(dp <= 1e-9);
    CHECK(dq <= 1e-9);
    // A push: both deviate, by amounts of the order F / k of their stiffness.
    const Vec3<double> push(0, -10, 0);
    const LoopRun pf = closed_loop(*fixed, push, nullptr);
    const LoopRun pv = closed_loop(*var, push, nullptr);
    const LoopRun f0 = closed_loop(*fixed, Vec3<double>::Zero(), nullptr);
    const std::size_t end_push = 999;
    const double dev_f = (pf.right_p[end_push] - f0.right_p[end_push]).norm();
    const double dev_v = (pv.right_p[end_push] - v0.right_p[end_push]).norm();
    INFO("deviation at the end of the push: fixed " << dev_f << " m, variable " << dev_v << " m");
    CHECK(dev_f > 1e-3);
    CHECK(dev_v > 10.0 / 1000.0 * 0.5);  // no stiffer than k_max (with margin for the coupling)
    CHECK(dev_v < 10.0 / 100.0 * 2.0);   // no softer than k_min
  }
}
