// Accuracy of the fixed-point gmr-then-product regression
// (runtime/include/bipose/runtime/fixed/bimanual_q.hpp, issue 10) against the
// double runtime (regress_bimanual, same order), SNR-style as CMSIS-DSP's tests
// against float references. Inputs: the paper's nominal reproduction (object
// frame of the recorded trace, the robot tracking the attractor: measured pose
// = previous double attractor) and its extrapolation (object frame shifted
// 0.28 m along -x1, 0.05 m along +x2 and turned -45 degrees about x3, the
// initial poses moved with it), t from 0 to past the last component.
#include <catch2/catch.hpp>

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
#include "bipose/runtime/model.hpp"
#include "trace.hpp"

extern const std::uint8_t bipose_replay_model[];
extern const std::size_t bipose_replay_model_size;

using namespace bipose;
namespace {
constexpr int KM = 16, PM = 2;
using DModel = Model<double, 15, KM, PM>;
using FModel = Model<float, 15, KM, PM>;
using QModel = fx::BimanualModelQ<KM, PM>;

fx::PoseQ to_q(const Pose<double>& p) {
  fx::PoseQ r;
  for (int i = 0; i < 3; ++i) r.p[i] = QModel::q_of(p.p[i], fx::kPFrac);
  for (int i = 0; i < 4; ++i) r.q[i] = QModel::q_of(p.q[i], fx::kQFrac);
  return r;
}

struct Stats {
  double worst_mm = 0, worst_deg = 0, sig = 0, err = 0;
  int n = 0, fails = 0;
  double snr_db() const { return 10 * std::log10(sig / (err > 0 ? err : 1e-300)); }
};

Quat<double> quat_yaw(double a) { return Quat<double>(std::cos(a / 2), 0, 0, std::sin(a / 2)); }

// One reproduction: double and fixed regression side by side.
void run(const DModel& dm, const QModel& qm, const Pose<double>& object, Pose<double> left, Pose<double> right,
         double t_end, Stats& st) {
  auto dws = std::make_unique<Workspace<double, 15, KM, PM>>();
  auto qws = std::make_unique<fx::WorkspaceQ<KM>>();
  for (double t = 0; t <= t_end; t += 0.01) {
    double xd[14];
    REQUIRE(regress_bimanual(dm, *dws, t, left, right, object, xd) == Status::ok);
    std::int32_t xq[14];
    const Status s = fx::regress_bimanual_q(qm, *qws, QModel::q_of(t, fx::kTFrac), to_q(left), to_q(right),
                                            to_q(object), xq);
    ++st.n;
    if (s != Status::ok) {
      ++st.fails;
      continue;
    }
    for (int a = 0; a < 2; ++a) {
      const int b = a * 7;
      double e2 = 0, dot = 0;
      for (int i = 0; i < 3; ++i) {
        const double e = std::ldexp(double(xq[b + i]), -fx::kPFrac) - xd[b + i];
        e2 += e * e;
        st.err += e * e;
        st.sig += xd[b + i] * xd[b + i];
      }
      for (int i = 0; i < 4; ++i) {
        const double q = std::ldexp(double(xq[b + 3 + i]), -fx::kQFrac);
        dot += q * xd[b + 3 + i];
        st.err += (q - xd[b + 3 + i]) * (q - xd[b + 3 + i]);
        st.sig += xd[b + 3 + i] * xd[b + 3 + i];
      }
      st.worst_mm = std::fmax(st.worst_mm, 1e3 * std::sqrt(e2));
      const double ang = 2 * std::acos(std::fmin(1.0, std::fabs(dot))) * 180 / M_PI;
      st.worst_deg = std::fmax(st.worst_deg, ang);
    }
    // The robot tracks the (double) attractor.
    left.p = Vec3<double>(xd[0], xd[1], xd[2]);
    left.q = Quat<double>(xd[3], xd[4], xd[5], xd[6]);
    right.p = Vec3<double>(xd[7], xd[8], xd[9]);
    right.q = Quat<double>(xd[10], xd[11], xd[12], xd[13]);
  }
}

void initial(Pose<double>& l, Pose<double>& r, Pose<double>& o) {
  const float* row = bipose_target::kTrace;
  l.p = Vec3<double>(row[1], row[2], row[3]);
  l.q = Quat<double>(row[4], row[5], row[6], row[7]).normalized();
  r.p = Vec3<double>(row[14], row[15], row[16]);
  r.q = Quat<double>(row[17], row[18], row[19], row[20]).normalized();
  o.p = Vec3<double>(row[27], row[28], row[29]);
  o.q = Quat<double>(row[30], row[31], row[32], row[33]).normalized();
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
  REQUIRE(qm->convert(*dm) == Status::ok);
  REQUIRE(qmf->convert(*fm) == Status::ok);  // what the target does (float load)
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
  const Stats* all[3] = {&nom, &nomf, &ext};
  const char* tags[3] = {"nominal", "nominal (float-converted model)", "extrapolation"};
  for (int i = 0; i < 3; ++i) {
    std::printf("fixed_point %s %s: %d ticks, %d failures, worst %.4f mm, %.4f deg, SNR %.1f dB\n", name, tags[i],
                all[i]->n, all[i]->fails, all[i]->worst_mm, all[i]->worst_deg, all[i]->snr_db());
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
  REQUIRE(qm->convert(*dm) == Status::ok);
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

TEST_CASE("fixed-point model conversion refuses the wrong order", "[fixed_point][runtime]") {
  auto dm = std::make_unique<DModel>();
  REQUIRE(dm->load(bipose_replay_model, bipose_replay_model_size, ReproductionOrder::product_then_gmr) == Status::ok);
  auto qm = std::make_unique<QModel>();
  CHECK(qm->convert(*dm) == Status::bad_argument);
  auto ws = std::make_unique<fx::WorkspaceQ<KM>>();
  std::int32_t out[14];
  CHECK(fx::regress_bimanual_q(*qm, *ws, 0, fx::PoseQ{}, fx::PoseQ{}, fx::PoseQ{}, out) == Status::no_model);
}
