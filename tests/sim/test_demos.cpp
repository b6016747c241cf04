// The generated demonstrations: valid bimanual CSVs (finite, unit quaternions,
// uniform t), smooth, a fixed function of time in the object frame,
// deterministic for a seed.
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

TEST_CASE("default demonstrations: 4 x 8 s at 100 Hz, valid and smooth", "[sim][demos]") {
  const auto& demos = default_demos();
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

TEST_CASE("demonstrations are one motion in the object frame, with a consistent coordination", "[sim][demos]") {
  const auto& demos = default_demos();
  double max_w = 0, max_obj = 0, max_rel = 0, max_rel_ang = 0, sweep = 0;
  for (size_t i = 0; i < demos[0].samples.size(); ++i) {
    const Pose<double> inv0 = inverse(demos[0].object);
    const Pose<double> l0 = compose(inv0, demos[0].samples[i].left);
    const Pose<double> rel0 = compose(inverse(demos[0].samples[i].right), demos[0].samples[i].left);
    sweep = std::max(sweep, (l0.p - compose(inv0, demos[0].samples[0].left).p).norm());
    for (size_t k = 1; k < demos.size(); ++k) {
      const DemoSample& s = demos[k].samples[i];
      max_w = std::max(max_w, (s.left.p - demos[0].samples[i].left.p).norm());
      const Pose<double> lk = compose(inverse(demos[k].object), s.left);
      max_obj = std::max(max_obj, (lk.p - l0.p).norm());
      const Pose<double> rel = compose(inverse(s.right), s.left);
      max_rel = std::max(max_rel, (rel.p - rel0.p).norm());
      max_rel_ang = std::max(max_rel_ang, quat_angle(rel.q, rel0.q));
    }
  }
  WARN("left hand: demos differ by up to " << max_w * 100 << " cm in W but " << max_obj * 100
                                           << " cm in the object frame; relative pose within " << max_rel * 100
                                           << " cm, " << max_rel_ang << " rad; sweep reach " << sweep * 100 << " cm");
  CHECK(max_w > 0.05);     // the frames matter
  CHECK(max_obj < 0.015);  // the task is fixed in the object frame (up to human variability)
  CHECK(max_rel < 0.02);
  CHECK(max_rel_ang < 0.05);
  CHECK(sweep > 0.05);  // and it does sweep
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
  const auto& demos = default_demos();
  for (size_t k = 0; k < demos.size(); ++k) {
    std::ofstream f(dir + "/demo_0" + std::to_string(k + 1) + ".csv");
    write_demo_csv(f, demos[k]);
  }
  bipose_train::Warnings w;
  const auto loaded = bipose_train::load_bimanual_dir(dir, w);
  CHECK(loaded.size() == 4);
}
#endif
