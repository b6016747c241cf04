// Orientations over more than a hemisphere: demonstrations that turn 330
// degrees (generic, one declared quaternion block) and 270 degrees (bimanual,
// one arm turning while the other holds) reproduce at 1 kHz without a jump, in
// the host reproduction and the runtime (double, float, fixed point), in both
// orders (docs/runtime.md "Hemispheres", docs/training.md).
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "bipose/core/columns.hpp"
#include "bipose/core/quaternion.hpp"
#include "bipose/train/bimanual.hpp"
#include "bipose/train/model_io.hpp"
#include "bipose/train/reproduce.hpp"
#include "bipose/train/train_model.hpp"
#include "runtime_runs.hpp"
#include "train_helpers.hpp"

using namespace bipose::train;
using namespace train_test;
using bipose::Quat;
using bipose::ReproductionOrder;

namespace {

constexpr double kDeg = M_PI / 180.0;
constexpr double kTick = 0.001;  // 1 kHz

Quat<double> turn(const Eigen::Vector3d& axis, double angle) {
  return bipose::qexp<double>(0.5 * angle * axis.normalized());
}
// 0 -> 1 with zero speed at both ends (the demonstrations start and stop at
// rest), after holding still for the first 40%: the samples' mean orientation
// is then near the start, and the end more than a hemisphere (of S^3) from it.
double smooth(double s) {
  const double u = std::min(1.0, std::max(0.0, (s - 0.4) / 0.6));
  return u * u * (3.0 - 2.0 * u);
}

/// How far a reproduction is from one orientation per tick (sign-invariant angles).
struct Figures {
  double max_step = 0, max_dev = 0, rms_dev = 0;
  int not_ok = 0, limited = 0;
  std::string first_bad;
};

/// q: the reproduction per tick; ref: the expected orientation at the ticks
/// every `stride` (ticks without one: ref empty entries are skipped via has_ref).
Figures figures(const std::vector<Quat<double>>& q, const std::vector<bipose::Status>* status,
                const std::vector<std::pair<std::size_t, Quat<double>>>& ref) {
  Figures f;
  for (std::size_t n = 1; n < q.size(); ++n) f.max_step = std::max(f.max_step, bipose::quat_angle(q[n], q[n - 1]));
  double s2 = 0;
  for (const auto& r : ref) {
    const double a = bipose::quat_angle(q[r.first], r.second);
    f.max_dev = std::max(f.max_dev, a);
    s2 += a * a;
  }
  f.rms_dev = ref.empty() ? 0.0 : std::sqrt(s2 / double(ref.size()));
  if (status)
    for (const bipose::Status s : *status)
      if (s != bipose::Status::ok) {
        ++f.not_ok;
        f.limited += s == bipose::Status::attractor_limited;
        if (f.first_bad.empty()) f.first_bad = bipose::status_name(s);
      }
  f.max_step /= kDeg;
  f.max_dev /= kDeg;
  f.rms_dev /= kDeg;
  return f;
}

void report(const std::string& what, const Figures& f) {
  // Before/after figures on demand (the tests assert them either way).
  if (std::getenv("BIPOSE_ANY_RANGE_REPORT"))
    std::printf("%-44s max step %8.3f deg  dev rms %8.3f max %8.3f deg  not ok %d (attractor_limited %d)\n",
                what.c_str(), f.max_step, f.max_dev == 0 ? 0.0 : f.rms_dev, f.max_dev, f.not_ok, f.limited);
}

void check(const std::string& what, const Figures& f) {
  report(what, f);
  INFO(what << ": max step " << f.max_step << " deg, max deviation " << f.max_dev << " deg, rms " << f.rms_dev
            << " deg, " << f.not_ok << " tick(s) not ok (first " << f.first_bad << ")");
  CHECK(f.max_step <= 1.0);
  CHECK(f.max_dev <= 2.0);
  CHECK(f.not_ok == 0);
}

bool no_hemisphere_warning(const Warnings& w) {
  for (const std::string& s : w)
    if (s.find("hemisphere") != std::string::npos) return false;
  return true;
}

/// Components of one frame whose time marginals overlap (means within two
/// standard deviations of their difference) have quaternion means in one
/// hemisphere: what the runtime's blend needs, and what the trainer's
/// continuous frame-local data give without any post-EM sign fixing.
int overlapping_opposite(const TPGMM& g, const std::vector<int>& starts) {
  int bad = 0;
  for (int j = 0; j < g.P; ++j)
    for (int k = 0; k < g.K; ++k)
      for (int l = k + 1; l < g.K; ++l) {
        const double dt = g.m(j, k)[0] - g.m(j, l)[0], var = g.s(j, k)(0, 0) + g.s(j, l)(0, 0);
        if (dt * dt > 4.0 * var) continue;
        for (const int s : starts) bad += g.m(j, k).segment<4>(s).dot(g.m(j, l).segment<4>(s)) < 0.0;
      }
  return bad;
}

const ReproductionOrder kOrders[2] = {ReproductionOrder::product_then_gmr, ReproductionOrder::gmr_then_product};

// ---- generic: one pose block, turning 0 to 330 degrees ----------------------

constexpr double kGenericT = 4.0;
const Eigen::Vector3d kAxis(0.3, -0.2, 0.93);
const Quat<double> kStart = turn(Eigen::Vector3d(1, 0, 0), 0.4);

double generic_angle(int d, double t) { return (330.0 + 3.0 * (d - 1)) * kDeg * smooth(t / kGenericT); }
Quat<double> generic_q(int d, double t) { return bipose::qmul(turn(kAxis, generic_angle(d, t)), kStart); }

bipose::TaskFrame<double> pose_frame(const Quat<double>& q, const Eigen::Vector3d& p) {
  bipose::TaskFrame<double> f;
  f.A = Eigen::MatrixXd::Identity(kPoseD, kPoseD);
  f.A.block<3, 3>(1, 1) = bipose::quat_to_rotation(q);
  f.A.block<4, 4>(kPoseQ, kPoseQ) = bipose::qmatrix(q);
  f.b = Eigen::VectorXd::Zero(kPoseD);
  f.b.segment<3>(1) = p;
  return f;
}
std::vector<bipose::TaskFrame<double>> generic_frames() {
  return {pose_frame(turn(Eigen::Vector3d(0, 0, 1), 0.3), Eigen::Vector3d(0.2, -0.1, 0.05)),
          pose_frame(bipose::quat_identity<double>(), Eigen::Vector3d::Zero())};
}

void write_generic(const TempDir& dir) {
  std::string s = "demo,t,px,py,pz,qw,qx,qy,qz\n", f = frame_header(kPoseD, true);
  const auto frames = generic_frames();
  for (int d = 0; d < 3; ++d) {
    for (int n = 0; n <= 200; ++n) {
      const double t = kGenericT * n / 200.0;
      const double u = smooth(t / kGenericT);
      const Eigen::Vector3d p(0.3 + 0.1 * u, 0.05 * std::sin(2 * t) + 0.005 * (d - 1), 0.2);
      const Quat<double> q = generic_q(d, t);
      s += std::to_string(d) + "," + fmt(t) + "," + fmt(p[0]) + "," + fmt(p[1]) + "," + fmt(p[2]);
      for (int c = 0; c < 4; ++c) s += "," + fmt(q[c]);
      s += "\n";
    }
    for (int j = 0; j < 2; ++j) {
      f += std::to_string(d) + ",-1," + std::to_string(j);
      for (int r = 0; r < kPoseD; ++r)
        for (int c = 0; c < kPoseD; ++c) f += "," + fmt(frames[std::size_t(j)].A(r, c));
      for (int i = 0; i < kPoseD; ++i) f += "," + fmt(frames[std::size_t(j)].b[i]);
      f += "\n";
    }
  }
  write_text(dir.str("samples.csv"), s);
  write_text(dir.str("frames.csv"), f);
}

// ---- bimanual: the left arm turns 270 degrees, the right one holds ----------

constexpr double kBiT = 6.0, kBiRate = 100.0;
const Eigen::Vector3d kLeftAxis(0.1, 0.2, 0.97);
const Quat<double> kLeft0 = turn(Eigen::Vector3d(0, 1, 0), 1.2);
const Quat<double> kRight0 = turn(Eigen::Vector3d(0.2, 1, 0), 1.4);

PoseStep bimanual_pose(int d, double t) {
  PoseStep s;
  s.t = t;
  const double u = smooth(t / kBiT);
  s.left.p = Eigen::Vector3d(0.5 + 0.05 * u, 0.25 + 0.01 * (d - 1), 0.4);
  s.left.q = bipose::qmul(turn(kLeftAxis, (270.0 + 2.0 * (d - 1)) * kDeg * u), kLeft0);
  s.right.p = Eigen::Vector3d(0.55, -0.2 + 0.005 * (d - 1), 0.2);
  s.right.q = bipose::qmul(turn(Eigen::Vector3d(1, 0, 0), 0.5 * kDeg * (d - 1)), kRight0);
  s.object.p = Eigen::Vector3d(0.9, 0.0, 0.0);
  s.object.q = turn(Eigen::Vector3d(0, 0, 1), -0.1);
  return s;
}

void write_bimanual(const TempDir& dir) {
  for (int d = 0; d < 3; ++d) {
    std::ostringstream s;
    bipose::columns::put(s, bipose::columns::kDemo);
    s << "\n";
    for (int n = 0; n < int(kBiT * kBiRate); ++n) {
      const PoseStep p = bimanual_pose(d, n / kBiRate);
      s << fmt(p.t);
      for (const bipose::Pose<double>* x : {&p.left, &p.right, &p.object}) {
        for (int i = 0; i < 3; ++i) s << "," << fmt(x->p[i]);
        for (int i = 0; i < 4; ++i) s << "," << fmt(x->q[i]);
      }
      s << "\n";
    }
    write_text(dir.str("demo" + std::to_string(d) + ".csv"), s.str());
  }
}

}  // namespace

TEST_CASE("a generic pose block turning 330 degrees reproduces without a jump", "[train][any-range]") {
  TempDir dir("anyrange_generic");
  write_generic(dir);
  const TrainingSet set = generic_set(dir.str("samples.csv"), dir.str("frames.csv"), {"qw"});
  CHECK(no_hemisphere_warning(set.warnings));
  TrainOptions to;  // 16 states: six would be spent on the 40% held still
  to.kmin = to.kmax = 16;
  const TrainResult tr = train_set(set, to);
  const HostModel m = parse_model("generic", tr.bytes);
  CHECK(overlapping_opposite(m.gmm, {kPoseQ}) == 0);
  {
    TrainOptions km = to;  // k-means clusters the same continuous data
    km.em.init = Init::kmeans;
    CHECK(overlapping_opposite(parse_model("kmeans", train_set(set, km).bytes).gmm, {kPoseQ}) == 0);
  }
  const bipose::InputRange<double> range = trained_range(m.gmm);
  std::vector<double> input;
  std::vector<std::pair<std::size_t, Quat<double>>> ref;
  for (double t = 0; t <= kGenericT + 1e-9; t += kTick)
    if (t >= range.begin && t <= range.end) {
      ref.emplace_back(input.size(), generic_q(1, t));  // demo 1's angle is the demonstrations' mean
      input.push_back(t);
    }
  REQUIRE(input.size() > 3000);
  const auto frames = generic_frames();
  for (const ReproductionOrder order : kOrders) {
    std::vector<Quat<double>> host;
    for (const double t : input) {
      const Reproduction r = reproduce(m.gmm, t, frames, order, {kPoseQ});
      host.emplace_back(r.mu.segment<4>(kPoseQ - 1));
    }
    check(std::string("generic host ") + bipose::order_name(order), figures(host, nullptr, ref));
    for (const Precision p : {Precision::f64, Precision::f32}) {
      const RuntimeRun run = run_generic_runtime(tr.bytes, order, p, input, frames, kPoseQ);
      REQUIRE(run.load == bipose::Status::ok);
      check(std::string("generic runtime ") + precision_name(p) + " " + bipose::order_name(order),
            figures(run.q[0], &run.status, ref));
    }
  }
}

TEST_CASE("a bimanual set with one arm turning 270 degrees reproduces without a jump", "[train][any-range]") {
  TempDir dir("anyrange_bimanual");
  write_bimanual(dir);
  const BimanualOptions bo;
  const TrainingSet set = bimanual_set(dir.str(), bo);
  CHECK(no_hemisphere_warning(set.warnings));
  const TrainResult tr = train_set(set, TrainOptions{});
  const HostModel m = parse_model("bimanual", tr.bytes);
  CHECK(overlapping_opposite(m.gmm, {bipose::bimanual::kLeftQuat, bipose::bimanual::kRightQuat}) == 0);

  // The demonstrations' mean attractor orientation at each demonstration step.
  Warnings w;
  std::vector<BimanualDemo> demos = load_bimanual_dir(dir.str(), w);
  const HemisphereRefs refs = make_hemisphere_consistent(demos);
  std::vector<Eigen::MatrixXd> xi;
  for (const BimanualDemo& d : demos) xi.push_back(attractor_samples(d, bo, refs));
  const int qs[2] = {bipose::bimanual::kLeftQuat, bipose::bimanual::kRightQuat};

  const bipose::InputRange<double> range = trained_range(m.gmm);
  std::vector<PoseStep> steps;
  std::vector<std::pair<std::size_t, Quat<double>>> ref[2];
  for (int n = 0; n < int(kBiT / kTick); ++n) {
    const double t = n * kTick;
    if (t < range.begin || t > range.end) continue;
    if (n % int(1.0 / (kTick * kBiRate)) == 0)
      for (int a = 0; a < 2; ++a) {
        const Eigen::Index c = n / int(1.0 / (kTick * kBiRate));
        Quat<double> sum = Quat<double>::Zero();
        const Quat<double> first = xi[0].block<4, 1>(qs[a], c);
        for (const Eigen::MatrixXd& x : xi) sum += bipose::align_hemisphere(Quat<double>(x.block<4, 1>(qs[a], c)), first);
        ref[a].emplace_back(steps.size(), sum.normalized());
      }
    steps.push_back(bimanual_pose(1, t));  // demo 1: the demonstrations' mean motion
  }
  REQUIRE(steps.size() > 4000);
  const char* arm[2] = {"left", "right"};
  for (const ReproductionOrder order : kOrders) {
    std::vector<Quat<double>> host[2];
    for (const PoseStep& s : steps) {
      const Reproduction r = reproduce_bimanual(m.gmm, m.info, s.t, s.left, s.right, s.object, order);
      for (int a = 0; a < 2; ++a) host[a].emplace_back(r.mu.segment<4>(qs[a] - 1));
    }
    for (int a = 0; a < 2; ++a)
      check(std::string("bimanual host ") + bipose::order_name(order) + " " + arm[a], figures(host[a], nullptr, ref[a]));
    for (const Precision p : {Precision::f64, Precision::f32, Precision::fixed}) {
      if (p == Precision::fixed && order != ReproductionOrder::gmr_then_product) continue;  // its one order
      const RuntimeRun run = run_bimanual_runtime(tr.bytes, order, p, steps);
      REQUIRE(run.load == bipose::Status::ok);
      for (int a = 0; a < 2; ++a) {
        double v = 0;  // the fastest attractor position step [m/s]
        for (std::size_t n = 1; n < run.p[a].size(); ++n) v = std::max(v, (run.p[a][n] - run.p[a][n - 1]).norm() / kTick);
        INFO(arm[a] << " attractor position: fastest " << v << " m/s, guard " << m.info.max_attractor_speed[a] << " m/s");
        check(std::string("bimanual runtime ") + precision_name(p) + " " + bipose::order_name(order) + " " + arm[a],
              figures(run.q[a], &run.status, ref[a]));
      }
    }
  }
}

TEST_CASE("train --guard-factor scales the attractor guard and refuses what is not a positive factor",
          "[train][any-range][cli]") {
  TempDir in("guard_in"), out("guard_out");
  write_synth_demos(in.str(), 3, SynthOptions{3.0, 50.0, false});
  const std::string base = "train " + in.str() + " --states 3 --quiet -o ";
  for (const char* bad : {"0", "-1", "nan", "inf", "1e7", "x"}) {
    const RunResult r = run_bipose(base + out.str("bad.bin") + " --guard-factor " + bad);
    INFO(bad << ": " << r.err);
    CHECK(r.code != 0);
    CHECK(r.err.find("--guard-factor") != std::string::npos);
    CHECK(!fs::exists(out.str("bad.bin")));
  }
  REQUIRE(run_bipose(base + out.str("f1.bin") + " --guard-factor 1").code == 0);
  REQUIRE(run_bipose(base + out.str("f6.bin") + " --guard-factor 6").code == 0);
  REQUIRE(run_bipose(base + out.str("default.bin")).code == 0);
  const HostModel m1 = load_model(out.str("f1.bin")), m6 = load_model(out.str("f6.bin")),
                  md = load_model(out.str("default.bin"));
  for (int a = 0; a < 2; ++a) {
    REQUIRE(m1.info.max_attractor_speed[a] > 0.0);
    REQUIRE(m1.info.max_attractor_rate[a] > 0.0);
    CHECK(m6.info.max_attractor_speed[a] == Approx(6.0 * m1.info.max_attractor_speed[a]).epsilon(1e-12));
    CHECK(m6.info.max_attractor_rate[a] == Approx(6.0 * m1.info.max_attractor_rate[a]).epsilon(1e-12));
    CHECK(md.info.max_attractor_speed[a] ==
          Approx(kDefaultGuardFactor * m1.info.max_attractor_speed[a]).epsilon(1e-12));
  }
  // Generic models have no attractor guard: the option is refused there, not dropped.
  const RunResult g = run_bipose("train --generic a.csv b.csv -o " + out.str("g.bin") + " --guard-factor 2");
  CHECK(g.code != 0);
  CHECK(g.err.find("--guard-factor") != std::string::npos);
}
