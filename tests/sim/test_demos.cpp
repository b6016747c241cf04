// The generated demonstrations: valid bimanual CSVs (finite, unit quaternions,
// uniform t), smooth, strokes that vary in the object frame between common
// marks with a rigid grip, time aligned, deterministic for a seed.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <sys/stat.h>

#include "bipose/sim/demos.hpp"
#ifdef BIPOSE_HAVE_TRAIN
#include "bipose/train/bimanual.hpp"
#endif

using namespace bipose;
using namespace bipose::sim;

namespace {
const std::vector<Demo>& default_demos() {
  static const std::vector<Demo> d = generate_demos(DemoConfig{});
  return d;
}
double yaw_of(const Quat<double>& q) { return 2.0 * std::atan2(q[3], q[0]); }
}  // namespace

// One test case (sections share the generated demonstrations within the process).
TEST_CASE("default demonstrations", "[sim][demos]") {
  const auto& demos = default_demos();
  SECTION("4 x 8 s at 100 Hz, valid and smooth") {
  REQUIRE(demos.size() == 4);
  for (const Demo& d : demos) {
    REQUIRE(d.samples.size() == 801);
    CHECK(d.samples.front().t == 0.0);
    CHECK(std::abs(d.samples.back().t - 8.0) < 1e-9);
    CHECK(d.max_constraint_error < 1e-6);
    CHECK(d.max_tracking_error < 5e-3);
    CHECK(is_unit_quat<double>(d.object.q, 1e-12));
    double max_acc = 0;
    for (size_t i = 0; i < d.samples.size(); ++i) {
      const DemoSample& s = d.samples[i];
      for (const Pose<double>* p : {&s.left, &s.right}) {
        CHECK(p->p.allFinite());
        CHECK(is_unit_quat<double>(p->q, 1e-9));
      }
      if (i > 0) {
        CHECK(std::abs(s.t - d.samples[i - 1].t - 0.01) < 1e-9);
        CHECK(s.left.q.dot(d.samples[i - 1].left.q) > 0.99);  // no sign flips, small steps
        CHECK(s.right.q.dot(d.samples[i - 1].right.q) > 0.99);
      }
      if (i > 0 && i + 1 < d.samples.size()) {
        const double a = ((d.samples[i + 1].left.p - 2 * s.left.p + d.samples[i - 1].left.p) / 1e-4).norm();
        max_acc = std::max(max_acc, a);
      }
    }
    CHECK(max_acc < 5.0);  // m/s^2: a hand-guided sweep, no kinks
    // Starts and ends at rest.
    CHECK((d.samples[1].left.p - d.samples[0].left.p).norm() < 1e-4);
    CHECK((d.samples[800].left.p - d.samples[799].left.p).norm() < 1e-4);
  }
  // The object frames differ (a few cm, 10+ degrees of yaw apart).
  const double span = yaw_of(demos.back().object.q) - yaw_of(demos.front().object.q);
  CHECK(span > 20.0 * M_PI / 180.0);
  CHECK(span < 40.0 * M_PI / 180.0);
  }
  SECTION("strokes that differ in the object frame, a rigid grip, common marks") {
  double max_w = 0, max_obj = 0, max_obj_marks = 0, max_rel = 0, max_rel_ang = 0, sweep = 0;
  const size_t n = demos[0].samples.size();
  for (size_t i = 0; i < n; ++i) {
    const Pose<double> inv0 = inverse(demos[0].object);
    const Pose<double> l0 = compose(inv0, demos[0].samples[i].left);
    const Pose<double> rel0 = compose(inverse(demos[0].samples[0].right), demos[0].samples[0].left);
    sweep = std::max(sweep, (l0.p - compose(inv0, demos[0].samples[0].left).p).norm());
    for (size_t k = 0; k < demos.size(); ++k) {
      const DemoSample& s = demos[k].samples[i];
      max_w = std::max(max_w, (s.left.p - demos[0].samples[i].left.p).norm());
      const Pose<double> lk = compose(inverse(demos[k].object), s.left);
      max_obj = std::max(max_obj, (lk.p - l0.p).norm());
      // The start and end marks: the first and last 0.2 s.
      if (i < 20 || i + 20 >= n) max_obj_marks = std::max(max_obj_marks, (lk.p - l0.p).norm());
      const Pose<double> rel = compose(inverse(s.right), s.left);
      max_rel = std::max(max_rel, (rel.p - rel0.p).norm());
      max_rel_ang = std::max(max_rel_ang, quat_angle(rel.q, rel0.q));
    }
  }
  WARN("left hand: demos differ by up to " << max_w * 100 << " cm in W, " << max_obj * 100
                                           << " cm in the object frame (" << max_obj_marks * 100
                                           << " cm at the marks); relative pose within " << max_rel * 1000
                                           << " mm, " << max_rel_ang << " rad; sweep reach " << sweep * 100 << " cm");
  CHECK(max_w > 0.05);          // the frames matter
  CHECK(max_obj > 0.08);        // the strokes differ in the object frame
  CHECK(max_obj_marks < 0.01);  // but start and end at the marks
  CHECK(max_rel < 0.002);       // the grip is rigid
  CHECK(max_rel_ang < 0.01);
  CHECK(sweep > 0.05);  // and it does sweep
  }
  SECTION("the variations span their ranges") {
    const auto v = demo_variations(DemoConfig{});
    double lo = 1e9, hi = -1e9, tlo = 1e9, thi = -1e9;
    for (const auto& x : v) {
      lo = std::min(lo, x.centre);
      hi = std::max(hi, x.centre);
      tlo = std::min(tlo, x.time_scale);
      thi = std::max(thi, x.time_scale);
      CHECK(x.offset[1] / DemoConfig{}.placement == Approx(x.centre / (DemoConfig{}.stroke_centre * M_PI / 180)));
    }
    CHECK(hi == Approx(DemoConfig{}.stroke_centre * M_PI / 180));
    CHECK(lo == Approx(-DemoConfig{}.stroke_centre * M_PI / 180));
    CHECK(thi == Approx(1 + DemoConfig{}.duration_var));
    CHECK(tlo == Approx(1 - DemoConfig{}.duration_var));
  }
}

TEST_CASE("without time alignment a demonstration keeps its real duration", "[sim][demos]") {
  DemoConfig c;
  c.count = 2;
  c.plant.geometry.duration = 1.0;
  c.plant.geometry.ramp = 0.3;
  c.plant.geometry.mark_ramp = 0.3;
  c.time_align = false;
  const auto d = generate_demos(c);
  for (const Demo& x : d) {
    CHECK(std::abs(x.samples.back().t - std::floor(100 * x.variation.time_scale + 1e-9) / 100) < 1e-9);
    CHECK(std::abs(x.samples[1].t - 0.01) < 1e-12);
  }
  CHECK(d[0].samples.size() != d[1].samples.size());  // +-10 %: 91 and 111 samples
  c.time_align = true;
  const auto a = generate_demos(c);
  CHECK(a[0].samples.size() == 101);
  CHECK(a[1].samples.size() == 101);
  // The aligned recording of the slower demonstration is its real recording resampled.
  const size_t slow = d[0].variation.time_scale > 1 ? 0 : 1;
  const double s = a[slow].variation.time_scale;
  const size_t i = 50;  // phase 0.5 s = real 0.5 s; between real samples j and j + 1
  const double treal = 0.5 * s;
  const size_t j = size_t(std::floor(treal / 0.01));
  const double alpha = (treal - 0.01 * double(j)) / 0.01;
  const Vec3<double> p = (1 - alpha) * d[slow].samples[j].left.p + alpha * d[slow].samples[j + 1].left.p;
  CHECK((a[slow].samples[i].left.p - p).norm() < 2e-4);
}

TEST_CASE("demonstrations are deterministic for a seed", "[sim][demos]") {
  DemoConfig c;
  c.count = 2;
  c.plant.geometry.duration = 0.5;
  c.noise = 1e-4;
  c.seed = 7;
  const auto a = generate_demos(c), b = generate_demos(c);
  std::ostringstream sa, sb;
  write_demo_csv(sa, a[1]);
  write_demo_csv(sb, b[1]);
  CHECK(sa.str() == sb.str());
  c.seed = 8;
  std::ostringstream sc;
  write_demo_csv(sc, generate_demos(c)[1]);
  CHECK(sa.str() != sc.str());
  CHECK(sa.str().rfind(demo_csv_header(), 0) == 0);
}

#ifdef BIPOSE_HAVE_TRAIN
TEST_CASE("the trainer loads the generated demonstrations", "[sim][demos]") {
  const std::string dir = std::string(BIPOSE_BINARY_DIR) + "/test_sim_demos";
  ::mkdir(dir.c_str(), 0755);
  DemoConfig c;  // the default format, shorter (the full ones are checked above)
  c.plant.geometry.duration = 2.0;
  const auto demos = generate_demos(c);
  for (size_t k = 0; k < demos.size(); ++k) {
    std::ofstream f(dir + "/demo_0" + std::to_string(k + 1) + ".csv");
    write_demo_csv(f, demos[k]);
  }
  bipose::train::Warnings w;
  const auto loaded = bipose::train::load_bimanual_dir(dir, w);
  CHECK(loaded.size() == 4);
}
#endif

#if defined(BIPOSE_HAVE_TRAIN) && defined(BIPOSE_HAVE_PORT_SIM)
#include <chrono>

#include "bipose/port/sim_reproduction.hpp"
#include "bipose/train/model_io.hpp"
#include "bipose/train/tpgmm.hpp"

// The strokes differ, so the reproduction in demonstration 1's area is held
// against the demonstrations' mean in the object frame.
TEST_CASE("closed loop: a model trained on the demos reproduces their mean in the plant", "[sim][closed_loop]") {
  const std::string dir = std::string(BIPOSE_BINARY_DIR) + "/test_sim_demos_cl";
  ::mkdir(dir.c_str(), 0755);
  const auto& demos = default_demos();
  for (size_t k = 0; k < demos.size(); ++k) {
    std::ofstream f(dir + "/demo_0" + std::to_string(k + 1) + ".csv");
    write_demo_csv(f, demos[k]);
  }
  bipose::train::Warnings w;
  auto loaded = bipose::train::load_bimanual_dir(dir, w);
  bipose::train::BimanualOptions opt;
  bipose::train::HemisphereRefs refs;
  const auto data = bipose::train::preprocess_bimanual(loaded, opt, refs, w);
  const bipose::train::EMOptions em;  // every default (K = 10, the paper's)
  const auto trained = bipose::train::train_tpgmm(data, em);
  const auto bytes = bipose::train::model_bytes(trained.model, bipose::train::bimanual_info(opt, refs));

  bipose::port::SimRunConfig cfg;
  cfg.object = demos[0].object;
  cfg.log_every = 10;  // 100 Hz, aligned with the demonstration
  cfg.record_arm_points = true;
  const auto res = bipose::port::run_sim_reproduction(bytes.data(), bytes.size(), cfg);
  REQUIRE(res.load_status == Status::ok);
  CHECK(res.start_reached);
  REQUIRE(res.rows.size() == demos[0].samples.size());
  // The drawn arms (arm_points): each chain ends at the logged end-effector,
  // starts at its fixed base, and its links keep their lengths.
  REQUIRE(res.arm_points.size() == res.rows.size());
  double tip_err = 0, base_move = 0, stretch = 0;
  const auto& first = res.arm_points.front();
  for (size_t i = 0; i < res.rows.size(); ++i) {
    const auto& pts = res.arm_points[i];
    const Vec3<double> tips[2] = {res.rows[i].left.p, res.rows[i].right.p};
    for (size_t a = 0; a < 2; ++a) {
      const auto &arm = pts[a], &arm0 = first[a];
      tip_err = std::max(tip_err, (arm.back() - tips[a]).norm());
      base_move = std::max(base_move, (arm.front() - arm0.front()).norm());
      for (size_t k = 1; k < arm.size(); ++k)
        stretch = std::max(stretch, std::abs((arm[k] - arm[k - 1]).norm() - (arm0[k] - arm0[k - 1]).norm()));
    }
  }
  CHECK(tip_err < 1e-9);
  CHECK(base_move == 0.0);
  CHECK(stretch < 1e-9);
  double se[2] = {0, 0}, ang[2] = {0, 0};
  const Pose<double> inv = inverse(demos[0].object);
  for (size_t i = 0; i < res.rows.size(); ++i) {
    const auto& r = res.rows[i];
    REQUIRE(std::abs(r.t - demos[0].samples[i].t) < 1e-9);
    const Pose<double> sim_l = compose(inv, r.left), sim_r = compose(inv, r.right);
    Vec3<double> mean_l = Vec3<double>::Zero(), mean_r = Vec3<double>::Zero();
    for (const Demo& d : demos) {
      mean_l += compose(inverse(d.object), d.samples[i].left).p / double(demos.size());
      mean_r += compose(inverse(d.object), d.samples[i].right).p / double(demos.size());
    }
    se[0] += (sim_l.p - mean_l).squaredNorm();
    se[1] += (sim_r.p - mean_r).squaredNorm();
    const auto& d = demos[0].samples[i];
    ang[0] = std::max(ang[0], quat_angle(sim_l.q, compose(inv, d.left).q));
    ang[1] = std::max(ang[1], quat_angle(sim_r.q, compose(inv, d.right).q));
  }
  const double n = double(res.rows.size());
  const double rmse_l = std::sqrt(se[0] / n), rmse_r = std::sqrt(se[1] / n);
  WARN("closed loop (P = 2, K = 10, every trainer default, product-then-gmr): RMSE to the demonstrations' mean, left " << rmse_l * 1e3 << " mm, right "
                                                                              << rmse_r * 1e3 << " mm; max angle to demonstration 1 "
                                                                              << ang[0] * 57.3 << " / " << ang[1] * 57.3
                                                                              << " deg; " << res.sim_seconds << " s in "
                                                                              << res.wall_seconds << " s wall ("
                                                                              << res.sim_seconds / res.wall_seconds
                                                                              << "x real time); runtime faults "
                                                                              << res.stats.runtime_faults
                                                                              << ", max grip error " << res.max_grip_error);
  CHECK(rmse_l < 0.01);  // the demonstrations' spread is 7 cm (left), 2.6 cm (right)
  CHECK(rmse_r < 0.01);
  CHECK(res.max_grip_error < 1e-6);
  CHECK(res.stats.runtime_faults < 20);  // only the runtime's object-settle ticks at the start
}
#endif
