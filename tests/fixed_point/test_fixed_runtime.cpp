// Accuracy of the fixed-point gmr-then-product regression
// (runtime/include/bipose/runtime/fixed/bimanual_q.hpp) against the
// double runtime (regress_bimanual, same order), SNR-style as CMSIS-DSP's tests
// against float references. Inputs: the paper's nominal reproduction (object
// frame of the recorded trace, the robot tracking the attractor: measured pose
// = previous double attractor) and its extrapolation (object frame shifted
// 0.28 m along -x1, 0.05 m along +x2 and turned -45 degrees about x3, the
// initial poses moved with it), t from 0 to past the last component.
#include <catch2/catch.hpp>

#include <Eigen/Eigenvalues>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <iterator>
#include <memory>
#include <string>
#include <vector>

#include "bipose/runtime/evaluate.hpp"
#include "bipose/runtime/fixed/bimanual_q.hpp"
#include "bipose/runtime/fixed/tick_q.hpp"
#include <random>
#include "bipose/runtime/model.hpp"
#include "bipose/testkit/trace.hpp"
#include "bipose/testkit/replay_model.hpp"

using namespace bipose;
namespace {
constexpr int KM = 16, PM = 2;
using DModel = Model<double, 15, KM, PM>;
using FModel = Model<float, 15, KM, PM>;
using QModel = fx::BimanualModelQ<KM, PM>;

fx::PoseQ to_q(const Pose<double>& p) {
  fx::PoseQ r;
  for (int i = 0; i < 3; ++i) r.p[i] = fx::q_of(p.p[i], fx::kPFrac);
  for (int i = 0; i < 4; ++i) r.q[i] = fx::q_of(p.q[i], fx::kQFrac);
  return r;
}

struct Stats {
  double worst_mm = 0, worst_deg = 0, sig = 0, err = 0, worst_acc = 0;
  int n = 0, fails = 0;
  double snr_db() const { return 10 * std::log10(sig / (err > 0 ? err : 1e-300)); }
};

Quat<double> quat_yaw(double a) { return Quat<double>(std::cos(a / 2), 0, 0, std::sin(a / 2)); }

// One reproduction: double and fixed regression side by side.
void run(const DModel& dm, const QModel& qm, const Pose<double>& object, Pose<double> left, Pose<double> right,
         double t_end, Stats& st, double perturb = 0) {
  std::mt19937 rng(11);
  std::normal_distribution<double> nd;
  auto dws = std::make_unique<Workspace<double, KM>>();
  auto qws = std::make_unique<fx::WorkspaceQ<KM>>();
  for (double t = 0; t <= t_end; t += 0.01) {
    double xd[14];
    // Past the trained range both regress at its end (time_clamped).
    const Status sd = regress_bimanual(dm, *dws, t, left, right, object, xd);
    REQUIRE(outputs_valid(sd));
    std::int32_t xq[14];
    const Status s = fx::regress_bimanual_q(qm, *qws, fx::q_of(t, fx::kTFrac), to_q(left), to_q(right),
                                            to_q(object), xq);
    ++st.n;
    if (s != sd) {
      ++st.fails;
      continue;
    }
    for (int a = 0; a < 2; ++a) {
      const int b = a * 7;
      double e2 = 0;
      Quat<double> qf, qd;
      for (int i = 0; i < 3; ++i) {
        const double e = std::ldexp(double(xq[b + i]), -fx::kPFrac) - xd[b + i];
        e2 += e * e;
        st.err += e * e;
        st.sig += xd[b + i] * xd[b + i];
      }
      for (int i = 0; i < 4; ++i) {
        qf[i] = std::ldexp(double(xq[b + 3 + i]), -fx::kQFrac);
        qd[i] = xd[b + 3 + i];
        st.err += (qf[i] - qd[i]) * (qf[i] - qd[i]);
        st.sig += qd[i] * qd[i];
      }
      st.worst_mm = std::fmax(st.worst_mm, 1e3 * std::sqrt(e2));
      const double ang = quat_angle(qf, qd) * 180 / M_PI;  // atan2 form: no acos(1 - eps) artefact
      st.worst_deg = std::fmax(st.worst_deg, ang);
    }
    // Commands (5), (7) of the fixed tick against the double formulas, for a
    // measured pose lagging the attractor and non-zero rates.
    {
      const Vec3<double> v(0.1, -0.05, 0.02), w(0.2, -0.1, 0.3);
      fx::ArmStateQ as[2];
      const Pose<double>* mp[2] = {&left, &right};
      for (int a = 0; a < 2; ++a) {
        as[a].pose = to_q(*mp[a]);
        for (int i = 0; i < 3; ++i) {
          as[a].v[i] = fx::q_of(v[i], 16);
          as[a].w[i] = fx::q_of(w[i], 16);
        }
      }
      fx::ArmCommandQ cq[2];
      REQUIRE(outputs_valid(fx::tick_q(qm, *qws, fx::q_of(t, fx::kTFrac), as[0], as[1], to_q(object), cq)));
      for (int a = 0; a < 2; ++a) {
        const int b = a * 7;
        const Vec3<double> xh(xd[b], xd[b + 1], xd[b + 2]);
        const Quat<double> eh(xd[b + 3], xd[b + 4], xd[b + 5], xd[b + 6]);
        const Vec3<double> al = position_command(dm.gains[a], xh, mp[a]->p, v);
        const Vec3<double> aa = orientation_command(dm.gains[a], eh, mp[a]->q, w);
        for (int i = 0; i < 3; ++i) {
          st.worst_acc = std::fmax(st.worst_acc, std::fabs(std::ldexp(double(cq[a].acc_lin[i]), -16) - al[i]));
          st.worst_acc = std::fmax(st.worst_acc, std::fabs(std::ldexp(double(cq[a].acc_ang[i]), -16) - aa[i]));
        }
      }
    }
    // The robot tracks the (double) attractor.
    left.p = Vec3<double>(xd[0], xd[1], xd[2]);
    left.q = Quat<double>(xd[3], xd[4], xd[5], xd[6]);
    right.p = Vec3<double>(xd[7], xd[8], xd[9]);
    right.q = Quat<double>(xd[10], xd[11], xd[12], xd[13]);
    if (perturb > 0) {  // tracking errors: perturb m position, 4 perturb rad orientation (1 sigma)
      Pose<double>* ps[2] = {&left, &right};
      for (Pose<double>* p : ps) {
        p->p += perturb * Vec3<double>(nd(rng), nd(rng), nd(rng));
        p->q = qmul(qexp(Vec3<double>(2 * perturb * nd(rng), 2 * perturb * nd(rng), 2 * perturb * nd(rng))), p->q)
                   .normalized();
      }
    }
  }
}

void initial(Pose<double>& l, Pose<double>& r, Pose<double>& o) {
  const TickInput<double> in = bipose_target::trace_input<double>(0);
  l = Pose<double>{in.left.p, in.left.q.normalized()};
  r = Pose<double>{in.right.p, in.right.q.normalized()};
  o = Pose<double>{in.object.p, in.object.q.normalized()};
}

double t_end_of(const DModel& m) {
  double te = 0;
  for (int j = 0; j < m.P; ++j)
    for (int k = 0; k < m.K; ++k) te = std::fmax(te, m.mu[j][k][0] + 2 / std::sqrt(m.inv_stt[j][k]));
  return te;
}

void check_model(const std::uint8_t* bytes, std::size_t size, const char* name) {
  auto dm = std::make_unique<DModel>();
  auto fm = std::make_unique<FModel>();
  REQUIRE(dm->load(bytes, size, ReproductionOrder::gmr_then_product) == Status::ok);
  REQUIRE(fm->load(bytes, size, ReproductionOrder::gmr_then_product) == Status::ok);
  auto qm = std::make_unique<QModel>();
  auto qmf = std::make_unique<QModel>();
  REQUIRE(qm->load<double>(bytes, size) == Status::ok);
  REQUIRE(qmf->load<float>(bytes, size) == Status::ok);  // what the target does (float load)
  Pose<double> l, r, o;
  initial(l, r, o);
  const double te = t_end_of(*dm);
  // Nominal.
  Stats nom, nomf;
  run(*dm, *qm, o, l, r, te, nom);
  run(*dm, *qmf, o, l, r, te, nomf);
  // Extrapolation: the object frame and the initial poses moved rigidly.
  const Quat<double> dq = quat_yaw(-M_PI / 4);
  const Vec3<double> dp(-0.28, 0.05, 0);
  auto move = [&](Pose<double>& p) {
    p.p = o.p + dp + quat_to_rotation(dq) * (p.p - o.p);
    p.q = qmul(dq, p.q).normalized();
  };
  Pose<double> le = l, re = r, oe = o;
  move(le);
  move(re);
  oe.p = o.p + dp;
  oe.q = qmul(dq, o.q).normalized();
  Stats ext;
  run(*dm, *qm, oe, le, re, te, ext);
  // P = 1 (mu = A m + b, no product): the same model with only its first frame.
  auto dm1 = std::make_unique<DModel>(*dm);
  dm1->P = 1;
  auto qm1 = std::make_unique<QModel>();
  *qm1 = *qm;  // its block exponents are those of both frames: a valid scaling of frame 0
  qm1->P = 1;
  Stats one;
  run(*dm1, *qm1, oe, le, re, te, one);
  // Perturbed: measured poses off the attractor by 5 cm and ~11 degrees (1 sigma), so
  // the partner frame disagrees with the object frame (large mu1 - mu0).
  Stats per;
  run(*dm, *qm, o, l, r, te, per, 0.05);
  const Stats* all[5] = {&nom, &nomf, &ext, &one, &per};
  const char* tags[5] = {"nominal", "nominal (model loaded in float)", "extrapolation",
                         "extrapolation, P = 1 (frame 0 only)", "perturbed (5 cm, 11 deg tracking errors)"};
  for (int i = 0; i < 5; ++i) {
    std::printf("fixed_point %s %s: %d ticks, %d failures, worst %.4f mm, %.4f deg, SNR %.1f dB, "
                "worst |acc - acc_double| %.2e\n", name, tags[i], all[i]->n, all[i]->fails, all[i]->worst_mm,
                all[i]->worst_deg, all[i]->snr_db(), all[i]->worst_acc);
    CHECK(all[i]->worst_acc < 0.05);  // = Kp 500 x 0.1 mm, Ko 250 x 0.2 mrad
    CHECK(all[i]->fails == 0);
    CHECK(all[i]->worst_mm < 1.0);
    CHECK(all[i]->worst_deg < 0.5);
    CHECK(all[i]->snr_db() > 60.0);
  }
}

std::vector<std::uint8_t> read_file(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  return std::vector<std::uint8_t>(std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>());
}
}  // namespace

TEST_CASE("fixed-point gmr-then-product matches double: trained K=10 P=2 model", "[fixed_point][runtime]") {
  check_model(bipose_replay_model, bipose_replay_model_size, "model_k10p2_trained");
}

TEST_CASE("fixed-point gmr-then-product matches double: reliability models", "[fixed_point][runtime]") {
  const char* files[2] = {"sweep_k10p2.bpm", "sweep_k6p2.bpm"};
  for (const char* f : files) {
    const std::vector<std::uint8_t> b = read_file(std::string(BIPOSE_SOURCE_DIR) + "/tests/reliability/data/" + f);
    REQUIRE(!b.empty());
    check_model(b.data(), b.size(), f);
  }
}

TEST_CASE("fixed-point regression: q and -q give the same output", "[fixed_point][runtime]") {
  auto dm = std::make_unique<DModel>();
  REQUIRE(dm->load(bipose_replay_model, bipose_replay_model_size, ReproductionOrder::gmr_then_product) == Status::ok);
  auto qm = std::make_unique<QModel>();
  REQUIRE(qm->load<double>(bipose_replay_model, bipose_replay_model_size) == Status::ok);
  auto ws = std::make_unique<fx::WorkspaceQ<KM>>();
  Pose<double> l, r, o;
  initial(l, r, o);
  std::int32_t a[14], b[14];
  fx::PoseQ lq = to_q(l), rq = to_q(r), oq = to_q(o);
  REQUIRE(fx::regress_bimanual_q(*qm, *ws, 2 << 16, lq, rq, oq, a) == Status::ok);
  for (int i = 0; i < 4; ++i) {
    lq.q[i] = -lq.q[i];
    oq.q[i] = -oq.q[i];
  }
  REQUIRE(fx::regress_bimanual_q(*qm, *ws, 2 << 16, lq, rq, oq, b) == Status::ok);
  for (int i = 0; i < 14; ++i) CHECK(a[i] == b[i]);
}

TEST_CASE("fixed-point model load refuses product-then-gmr with its own status", "[fixed_point][runtime]") {
  auto qm = std::make_unique<QModel>();
  CHECK(qm->load<double>(bipose_replay_model, bipose_replay_model_size, ReproductionOrder::product_then_gmr) ==
        Status::unsupported_order);
  CHECK(!qm->loaded);
  auto ws = std::make_unique<fx::WorkspaceQ<KM>>();
  std::int32_t out[14];
  CHECK(fx::regress_bimanual_q(*qm, *ws, 0, fx::PoseQ{}, fx::PoseQ{}, fx::PoseQ{}, out) == Status::no_model);
}

TEST_CASE("fixed-point quaternion error 2 log(a conj(b)) matches double", "[fixed_point]") {
  std::mt19937 rng(7);
  std::normal_distribution<double> nd;
  double worst = 0;
  for (int n = 0; n < 20000; ++n) {
    Quat<double> a(nd(rng), nd(rng), nd(rng), nd(rng)), b(nd(rng), nd(rng), nd(rng), nd(rng));
    a.normalize();
    b.normalize();
    if (n % 2) b = qmul(a, qexp(Vec3<double>(1e-3 * nd(rng), 1e-3 * nd(rng), 1e-3 * nd(rng)))).normalized();
    const Vec3<double> r = quat_error(a, b);
    std::int32_t aq[4], bq[4], rq[3];
    for (int c = 0; c < 4; ++c) {
      aq[c] = fx::q_of(a[c], 30);
      bq[c] = fx::q_of(b[c], 30);
    }
    fx::quat_error_q(aq, bq, rq);
    for (int c = 0; c < 3; ++c) worst = std::fmax(worst, std::fabs(std::ldexp(double(rq[c]), -28) - r[c]));
  }
  std::printf("fixed_point quat_error_q: worst |r - r_double| = %.2e rad\n", worst);
  CHECK(worst < 1e-6);
}

// Why the fixed-point runtime refuses product-then-gmr (docs/fixed-point.md
// "Orders"): the matrices each order factorises per tick, measured on the
// trained models. gmr-then-product factorises the frames' GMR covariances
// (their sum S0 + S1); product-then-gmr would factorise, per component and
// tick, the product of the components' precisions (time included).
TEST_CASE("fixed point: the dynamic range of each order's factorised matrices", "[fixed_point][orders]") {
  const std::vector<std::uint8_t> sweep =
      read_file(std::string(BIPOSE_SOURCE_DIR) + "/tests/reliability/data/sweep_k10p2.bpm");
  const std::pair<const std::uint8_t*, std::size_t> models[2] = {{bipose_replay_model, bipose_replay_model_size},
                                                                  {sweep.data(), sweep.size()}};
  for (const auto& mb : models) {
    REQUIRE(mb.second > 0);
    auto ptg = std::make_unique<DModel>();
    auto gtp = std::make_unique<DModel>();
    REQUIRE(ptg->load(mb.first, mb.second, ReproductionOrder::product_then_gmr) == Status::ok);
    REQUIRE(gtp->load(mb.first, mb.second, ReproductionOrder::gmr_then_product) == Status::ok);
    double lam_cond = 0, lam_max = 0, lam_min = 1e300, cov_cond = 0;
    for (int j = 0; j < ptg->P; ++j)
      for (int k = 0; k < ptg->K; ++k) {
        Eigen::Matrix<double, 15, 15> L;
        for (int r = 0; r < 15; ++r)
          for (int c = 0; c < 15; ++c) L(r, c) = ptg->mat[j][k](r, c);
        const Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 15, 15>> e(L, Eigen::EigenvaluesOnly);
        lam_cond = std::fmax(lam_cond, e.eigenvalues()[14] / e.eigenvalues()[0]);
        lam_max = std::fmax(lam_max, L.diagonal().maxCoeff());
        lam_min = std::fmin(lam_min, L.diagonal().minCoeff());
        Eigen::Matrix<double, 14, 14> C;
        for (int r = 0; r < 14; ++r)
          for (int c = 0; c < 14; ++c) C(r, c) = gtp->mat[j][k](r, c) + (r == c ? gtp->reg : 0.0);
        const Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 14, 14>> ec(C, Eigen::EigenvaluesOnly);
        cov_cond = std::fmax(cov_cond, ec.eigenvalues()[13] / ec.eigenvalues()[0]);
      }
    std::printf("fixed_point orders (K = %d): product-then-gmr precisions: diagonal %.3g .. %.3g (%.1f bits), "
                "worst condition %.3g (%.1f bits); gmr-then-product conditional covariances + reg: worst "
                "condition %.3g (%.1f bits)\n",
                ptg->K, lam_min, lam_max, std::log2(lam_max / lam_min), lam_cond, std::log2(lam_cond), cov_cond,
                std::log2(cov_cond));
    // The claim of docs/fixed-point.md: product-then-gmr's matrices need far
    // more of an int32's 31 bits than gmr-then-product's.
    CHECK(std::log2(lam_cond) > std::log2(cov_cond) + 4);
  }
}

TEST_CASE("fixed-point Cholesky: a matrix far from SPD is refused without overflowing its sums",
          "[fixed_point][faults]") {
  // The identity but for the last row and column, every entry of which is at
  // the Q30 extremes: that row's factor entries saturate and their squares,
  // summed, would pass int64 (undefined behaviour, found by the fuzzer under
  // UBSan). Refused as soon as the row's sum of squares exceeds any pivot.
  using fx::i32;
  constexpr int N = 14;
  for (const i32 off : {INT32_MAX, INT32_MIN + 1}) {
    i32 L[N * N];
    fx::Recip inv[N];
    for (int r = 0; r < N; ++r)
      for (int c = 0; c < N; ++c) L[r * N + c] = r == c ? i32(1) << 30 : (r == N - 1 || c == N - 1 ? off : 0);
    CHECK_FALSE(fx::cholesky_q<N>(L, inv));
  }
  // An SPD matrix still factorises: 0.5 I + 0.03 (all ones), in Q30.
  i32 L[N * N];
  fx::Recip inv[N];
  for (int r = 0; r < N; ++r)
    for (int c = 0; c < N; ++c) L[r * N + c] = i32(((r == c ? 0.5 : 0.0) + 0.03) * 1073741824.0);
  CHECK(fx::cholesky_q<N>(L, inv));
}
