// Steps 2-4: hemisphere consistency, derivatives, smoothing, attractors (eqs.
// 6, 8), task parameters and the bimanual model header.
#include <catch2/catch.hpp>

#include "bipose/core/attractor.hpp"
#include "bipose/train/bimanual.hpp"
#include "bipose/train/csv.hpp"
#include "property.hpp"
#include "train_helpers.hpp"

using namespace bipose::train;
using namespace train_test;
using bipose::Quat;
using bipose::Vec3;

namespace {
std::vector<BimanualDemo> synth_loaded(int n, const SynthOptions& o, const std::string& tag) {
  TempDir d(tag);
  write_synth_demos(d.str(), n, o);
  Warnings w;
  return load_bimanual_dir(d.str(), w);
}
}  // namespace

TEST_CASE("central differences inside, one-sided at the ends", "[train][preprocess]") {
  std::vector<double> t;
  std::vector<Vec3<double>> x;
  for (int n = 0; n < 20; ++n) {
    const double tt = 0.3 + 0.01 * n;
    t.push_back(tt);
    x.emplace_back(2.0 * tt * tt + tt, -tt, 3.0);
  }
  const auto v = differentiate(t, x);
  for (int n = 1; n < 19; ++n) CHECK(std::fabs(v[std::size_t(n)][0] - (4.0 * t[std::size_t(n)] + 1.0)) < 1e-10);
  CHECK(std::fabs(v[0][0] - (x[1][0] - x[0][0]) / 0.01) < 1e-10);
  CHECK(std::fabs(v[19][0] - (x[19][0] - x[18][0]) / 0.01) < 1e-10);
  for (const auto& vv : v) CHECK(std::fabs(vv[1] + 1.0) < 1e-10);
  for (const auto& vv : v) CHECK(vv[2] == 0.0);
}

TEST_CASE("angular velocity of a constant world-frame rotation rate is exact", "[train][preprocess][property]") {
  auto g = bipose_test::rng(301);
  std::normal_distribution<double> nd(0.0, 1.0);
  for (std::uint64_t c = 0; c < bipose_test::prop_count() / 10 + 1; ++c) {
    const Vec3<double> w(nd(g), nd(g), nd(g));
    Quat<double> q0(nd(g), nd(g), nd(g), nd(g));
    q0.normalize();
    std::vector<double> t;
    std::vector<Quat<double>> q;
    for (int n = 0; n < 50; ++n) {
      t.push_back(0.01 * n);
      q.push_back(bipose::qmul(bipose::qexp<double>(0.5 * w * t.back()), q0));  // de/dt = 1/2 [0, w] * e
    }
    const auto ww = angular_velocity(t, q);
    for (const auto& x : ww) CHECK((x - w).norm() < 1e-9);
    const auto wd = differentiate(t, ww);
    for (const auto& x : wd) CHECK(x.norm() < 1e-6);
  }
}

TEST_CASE("Savitzky-Golay keeps polynomials up to its order, also at the ends", "[train][preprocess]") {
  Eigen::MatrixXd x(40, 2);
  for (int n = 0; n < 40; ++n) {
    const double s = 0.1 * n;
    x(n, 0) = 1.0 - 2.0 * s + 0.5 * s * s;
    x(n, 1) = std::sin(3.0 * s);
  }
  const Eigen::MatrixXd y = savgol(x, 7, 2);
  CHECK((y.col(0) - x.col(0)).cwiseAbs().maxCoeff() < 1e-10);
  // Noise is reduced.
  std::mt19937_64 g(4);
  std::normal_distribution<double> nd(0.0, 0.05);
  Eigen::MatrixXd noisy = x;
  for (int n = 0; n < 40; ++n) noisy(n, 1) += nd(g);
  const Eigen::MatrixXd sm = savgol(noisy, 9, 2);
  CHECK((sm.col(1) - x.col(1)).norm() < (noisy.col(1) - x.col(1)).norm());
  CHECK_THROWS_WITH(savgol(x, 4, 2), Catch::Contains("odd"));
  CHECK_THROWS_WITH(savgol(x.topRows(5), 7, 2), Catch::Contains("exceeds"));
}

TEST_CASE("hemisphere consistency: sign flips give identical data and kept references", "[train][preprocess]") {
  auto a = synth_loaded(3, SynthOptions{2.0, 50.0, false}, "hemi_a");
  auto b = synth_loaded(3, SynthOptions{2.0, 50.0, true}, "hemi_b");
  Warnings w;
  const HemisphereRefs ra = make_hemisphere_consistent(a);
  const HemisphereRefs rb = make_hemisphere_consistent(b);
  for (const auto& x : w) WARN(x);
  CHECK(w.empty());
  CHECK(ra.left == rb.left);
  CHECK(ra.right == rb.right);
  CHECK(ra.object == rb.object);
  for (const Quat<double>* r : {&ra.left, &ra.right, &ra.object}) {
    CHECK((*r)[0] >= 0.0);
    CHECK(r->norm() == Approx(1.0));
  }
  for (std::size_t d = 0; d < a.size(); ++d)
    for (std::size_t n = 0; n < a[d].size(); ++n) {
      CHECK(a[d].left[n].q == b[d].left[n].q);
      CHECK(a[d].right[n].q == b[d].right[n].q);
      CHECK(a[d].object[n].q == b[d].object[n].q);
      CHECK(a[d].left[n].q.dot(ra.left) > 0.0);
      CHECK(a[d].right[n].q.dot(ra.right) > 0.0);
      if (n > 0) CHECK(a[d].left[n].q.dot(a[d].left[n - 1].q) > 0.0);
    }
  const TPData da = bimanual_tpdata(a, BimanualOptions{}, ra), db = bimanual_tpdata(b, BimanualOptions{}, rb);
  CHECK(da.X[0] == db.X[0]);
  CHECK(da.X[1] == db.X[1]);
}

TEST_CASE("a stream rotating by more than 360 degrees: no warning, frame-local data continuous", "[train][preprocess]") {
  auto demos = synth_loaded(2, SynthOptions{1.0, 50.0, false}, "hemi_c");
  for (auto& d : demos)
    for (std::size_t n = 0; n < d.size(); ++n)
      d.left[n].q = bipose::qexp<double>(Vec3<double>(0.0, 0.0, 0.5 * 8.0 * d.t[n]));  // 450 degrees
  Warnings w;
  HemisphereRefs refs;
  const TPData data = preprocess_bimanual(demos, BimanualOptions{}, refs, w);
  CHECK(w.empty());
  // The measured samples take the reference's hemisphere (the runtime's inputs
  // do), so the stream flips; the frame-local data do not.
  int flips = 0;
  for (std::size_t n = 1; n < demos[0].size(); ++n) flips += demos[0].left[n].q.dot(demos[0].left[n - 1].q) < 0.0;
  CHECK(flips > 0);
  const Eigen::Index N = static_cast<Eigen::Index>(demos[0].size());
  for (const Eigen::MatrixXd& X : data.X)
    for (const int s : {bipose::bimanual::kLeftQuat, bipose::bimanual::kRightQuat})
      for (Eigen::Index d = 0; d < 2; ++d)
        for (Eigen::Index n = 1; n < N; ++n) {
          const Eigen::Index c = d * N + n;
          CHECK(X.block<4, 1>(s, c).dot(X.block<4, 1>(s, c - 1)) > 0.5);
          // Whole demonstrations in the first one's sign at matched times.
          if (d == 1) CHECK(X.block<4, 1>(s, c).dot(X.block<4, 1>(s, n)) > 0.0);
        }
  // Smoothing filters the stream as one continuous path: across the flips the
  // smoothed orientations stay on the measured ones.
  auto smoothed = synth_loaded(1, SynthOptions{1.0, 50.0, false}, "hemi_s");
  for (std::size_t n = 0; n < smoothed[0].size(); ++n)
    smoothed[0].left[n].q = bipose::qexp<double>(Vec3<double>(0.0, 0.0, 0.5 * 8.0 * smoothed[0].t[n]));
  const std::vector<BimanualDemo> raw = smoothed;
  BimanualOptions so;
  so.smooth_window = 9;
  HemisphereRefs srefs;
  (void)preprocess_bimanual(smoothed, so, srefs, w);
  double worst = 0.0;
  for (std::size_t n = 0; n < raw[0].size(); ++n)
    worst = std::max(worst, bipose::quat_angle(smoothed[0].left[n].q, raw[0].left[n].q));
  CHECK(worst < 0.01);  // a quadratic fit of sinusoids; a filter across a flip would be ~pi off
}

TEST_CASE("attractors invert the dynamical systems (eqs. 5-8)", "[train][preprocess]") {
  auto demos = synth_loaded(1, SynthOptions{2.0, 100.0, false}, "att");
  Warnings w;
  const HemisphereRefs refs = make_hemisphere_consistent(demos);
  BimanualOptions opt;
  opt.right.kp = Vec3<double>(300, 200, 100);
  const Eigen::MatrixXd xi = attractor_samples(demos[0], opt, refs);
  const BimanualDemo& d = demos[0];
  std::vector<Vec3<double>> xl, xr;
  std::vector<Quat<double>> ql, qr;
  for (std::size_t n = 0; n < d.size(); ++n) {
    xl.push_back(d.left[n].p);
    xr.push_back(d.right[n].p);
    ql.push_back(d.left[n].q);
    qr.push_back(d.right[n].q);
  }
  const auto vl = differentiate(d.t, xl), al = differentiate(d.t, vl);
  const auto vr = differentiate(d.t, xr), ar = differentiate(d.t, vr);
  const auto wl = angular_velocity(d.t, ql), wdl = differentiate(d.t, wl);
  const auto wr = angular_velocity(d.t, qr), wdr = differentiate(d.t, wr);
  for (std::size_t n = 0; n < d.size(); ++n) {
    const Eigen::Index c = static_cast<Eigen::Index>(n);
    CHECK(xi(0, c) == d.t[n]);
    const Vec3<double> xhl = xi.block<3, 1>(1, c), xhr = xi.block<3, 1>(8, c);
    const Quat<double> ehl = xi.block<4, 1>(4, c), ehr = xi.block<4, 1>(11, c);
    CHECK((bipose::position_command(opt.left, xhl, xl[n], vl[n]) - al[n]).norm() < 1e-9 * (1 + al[n].norm()));
    CHECK((bipose::position_command(opt.right, xhr, xr[n], vr[n]) - ar[n]).norm() < 1e-9 * (1 + ar[n].norm()));
    CHECK((bipose::orientation_command(opt.left, ehl, ql[n], wl[n]) - wdl[n]).norm() < 1e-8 * (1 + wdl[n].norm()));
    CHECK((bipose::orientation_command(opt.right, ehr, qr[n], wr[n]) - wdr[n]).norm() < 1e-8 * (1 + wdr[n].norm()));
    CHECK(ehl.norm() == Approx(1.0).epsilon(1e-12));
    CHECK(ehl.dot(refs.left) > 0.0);
  }
}

TEST_CASE("task parameters: frames 1 and 2 of section V-A", "[train][preprocess]") {
  auto demos = synth_loaded(2, SynthOptions{1.0, 50.0, false}, "tp");
  Warnings w;
  const HemisphereRefs refs = make_hemisphere_consistent(demos);
  BimanualOptions o2, o1;
  o1.frames = 1;
  const TPData d2 = bimanual_tpdata(demos, o2, refs), d1 = bimanual_tpdata(demos, o1, refs);
  REQUIRE(d2.P() == 2);
  REQUIRE(d1.P() == 1);
  CHECK(d2.N() == 100);
  CHECK(d2.vars == bimanual_vars());
  CHECK(d1.X[0] == d2.X[1]);  // P = 1 is the object frame alone
  const Eigen::MatrixXd xi = attractor_samples(demos[1], o2, refs);
  for (int n = 0; n < 50; ++n) {
    const Eigen::Index c = 50 + n;
    const auto& L = demos[1].left[std::size_t(n)];
    const auto& R = demos[1].right[std::size_t(n)];
    const auto& O = demos[1].object[std::size_t(n)];
    // Partner frame: left attractor seen from the right end-effector, and vice versa.
    const Vec3<double> xl = xi.block<3, 1>(1, n), xr = xi.block<3, 1>(8, n);
    const Quat<double> el = xi.block<4, 1>(4, n), er = xi.block<4, 1>(11, n);
    CHECK((d2.X[0].block<3, 1>(1, c) - bipose::qrotate(bipose::qconj(R.q), Vec3<double>(xl - R.p))).norm() < 1e-13);
    CHECK((d2.X[0].block<4, 1>(4, c) - bipose::qmul(bipose::qconj(R.q), el)).norm() < 1e-13);
    CHECK((d2.X[0].block<3, 1>(8, c) - bipose::qrotate(bipose::qconj(L.q), Vec3<double>(xr - L.p))).norm() < 1e-13);
    CHECK((d2.X[0].block<4, 1>(11, c) - bipose::qmul(bipose::qconj(L.q), er)).norm() < 1e-13);
    // Object frame.
    CHECK((d2.X[1].block<3, 1>(1, c) - bipose::qrotate(bipose::qconj(O.q), Vec3<double>(xl - O.p))).norm() < 1e-13);
    CHECK((d2.X[1].block<4, 1>(11, c) - bipose::qmul(bipose::qconj(O.q), er)).norm() < 1e-13);
    CHECK(d2.X[0](0, c) == xi(0, n));
    CHECK(d2.input[c] == xi(0, n));
  }
}

TEST_CASE("bimanual model header: schema, references, frame kinds, gains", "[train][preprocess]") {
  HemisphereRefs refs;
  refs.left = Quat<double>(0, 1, 0, 0);
  BimanualOptions o;
  o.left.kw = Vec3<double>(1, 2, 3);
  const bipose::ModelInfo in = bimanual_info(o, refs);
  CHECK(in.schema == bipose::Schema::bimanual);
  CHECK(in.Q == 3);
  CHECK(in.quat_start[0] == 4);
  CHECK(in.quat_start[1] == 11);
  CHECK(in.quat_start[2] == 0);
  CHECK(in.quat_ref[0][1] == 1.0);
  CHECK(in.frame_kind[0] == bipose::FrameKind::partner);
  CHECK(in.frame_kind[1] == bipose::FrameKind::object);
  CHECK(in.gains[0][0][0] == 500.0);
  CHECK(in.gains[0][1][0] == 45.0);
  CHECK(in.gains[1][0][2] == 250.0);
  CHECK(in.gains[1][1][2] == 35.0);
  CHECK(in.gains[0][3][2] == 3.0);
  o.frames = 1;
  CHECK(bimanual_info(o, refs).frame_kind[0] == bipose::FrameKind::object);
}

TEST_CASE("smoothing keeps the pipeline valid", "[train][preprocess]") {
  auto demos = synth_loaded(2, SynthOptions{1.0, 100.0, false}, "smooth");
  BimanualOptions o;
  o.smooth_window = 9;
  Warnings w;
  HemisphereRefs refs;
  const TPData d = preprocess_bimanual(demos, o, refs, w);
  CHECK(d.N() == 200);
  CHECK(d.X[0].allFinite());
  for (const auto& dm : demos)
    for (const auto& p : dm.left) CHECK(p.q.norm() == Approx(1.0).epsilon(1e-14));
}
