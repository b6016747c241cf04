// Pose recordings (train/src/align.cpp, train/src/poses.cpp): DTW and phase
// alignment on recordings with a known time warp, rotation-matrix columns, and
// every refusal of the pose reader and options, each naming FILE:LINE:COLUMN.
#include <catch2/catch.hpp>

#include <cmath>
#include <functional>
#include <string>
#include <vector>

#include "bipose/core/quaternion.hpp"
#include "bipose/train/align.hpp"
#include "bipose/train/csv.hpp"
#include "bipose/train/poses.hpp"
#include "train_helpers.hpp"

// Everything in a named namespace: the test units are built in unity batches.
namespace align_test {

using namespace train_test;
namespace bt = bipose::train;

namespace {

// The task at progress s in [0, 1]: a planar loop and a turn about z of 1 rad.
Eigen::Vector3d task_p(double s) {
  return {0.3 * std::cos(2.0 * M_PI * s), 0.2 * std::sin(4.0 * M_PI * s), 0.5 + 0.1 * s};
}
bipose::Quat<double> task_q(double s) { return {std::cos(0.5 * s), 0.0, 0.0, std::sin(0.5 * s)}; }
int task_phase(double s) { return s < 0.3 ? 1 : s < 0.8 ? 2 : 3; }

// A recording of T seconds at 100 Hz whose progress is (t / T)^power; `phases`
// overrides the phase of each progress; `matrix` writes r11..r33 instead of a quaternion.
std::string recording(double T, double power, const std::function<int(double)>& phases = task_phase,
                      bool matrix = false, double flip_every = 0.0) {
  std::string s = matrix ? "t,px,py,pz,r11,r12,r13,r21,r22,r23,r31,r32,r33,phase\n" : "t,px,py,pz,qx,qy,qz,qw,phase\n";
  const int n = int(T * 100.0);
  for (int k = 0; k <= n; ++k) {
    const double t = double(k) / 100.0, u = std::pow(t / T, power);
    const Eigen::Vector3d p = task_p(u);
    bipose::Quat<double> q = task_q(u);
    if (flip_every > 0.0 && int(t / flip_every) % 2) q = -q;  // a sign convention that flips
    char buf[400];
    if (matrix) {
      const bipose::Mat3<double> R = bipose::quat_to_rotation(q);
      std::snprintf(buf, sizeof buf, "%.6f,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%d\n", t, p[0],
                    p[1], p[2], R(0, 0), R(0, 1), R(0, 2), R(1, 0), R(1, 1), R(1, 2), R(2, 0), R(2, 1), R(2, 2),
                    phases(u));
    } else {
      std::snprintf(buf, sizeof buf, "%.6f,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%d\n", t, p[0], p[1], p[2], q[1], q[2],
                    q[3], q[0], phases(u));
    }
    s += buf;
  }
  return s;
}

// Three recordings of one task at different speeds and warps; the 3 s one (linear) is the median.
struct WarpedSet {
  TempDir dir{"align"};
  std::vector<bt::PoseRecording> recs;
  explicit WarpedSet(const std::string& phase_column = "") {
    write_text(dir.str("a.csv"), recording(2.0, 1.6));
    write_text(dir.str("b.csv"), recording(3.0, 1.0));
    write_text(dir.str("c.csv"), recording(4.0, 0.6));
    bt::PoseOptions po;
    po.phase_column = phase_column;
    recs = bt::load_pose_dir(dir.str(), po);
  }
  std::vector<const bt::PoseRecording*> all() const { return {&recs[0], &recs[1], &recs[2]}; }
  bt::AlignmentReport report(bt::TimeAlign a) const {
    bt::PoseOptions po;
    po.align = a;
    bt::AlignmentReport r;
    bt::pose_generic_data(all(), po, nullptr, &r);
    return r;
  }
};

std::string refusal(const std::function<void()>& f) {
  try {
    f();
  } catch (const bt::InputError& e) {
    return e.what();
  }
  return "";
}

bt::PoseRecording load(const TempDir& d, const std::string& name, const std::string& text, bt::PoseOptions po = {}) {
  write_text(d.str(name), text);
  return bt::load_pose_csv(d.str(name), po);
}

}  // namespace

TEST_CASE("dtw: identical sequences follow the diagonal at zero cost, and the slope is at most 2", "[train][align]") {
  const std::vector<double> a = {0, 1, 2, 3, 4, 5};
  const bt::DtwPath p = bt::dtw(6, 6, [&](int i, int j) { return std::fabs(a[std::size_t(i)] - a[std::size_t(j)]); }, "x");
  REQUIRE(p.cells.size() == 6);
  for (int k = 0; k < 6; ++k) CHECK(p.cells[std::size_t(k)] == std::make_pair(k, k));
  CHECK(p.cost == 0.0);
  // A sequence twice as long: every step advances the reference, none stands still for two steps.
  const bt::DtwPath q = bt::dtw(11, 6, [&](int i, int j) { return std::fabs(0.5 * i - a[std::size_t(j)]); }, "x");
  CHECK(q.cells.front() == std::make_pair(0, 0));
  CHECK(q.cells.back() == std::make_pair(10, 5));
  for (std::size_t k = 1; k < q.cells.size(); ++k) {  // unit steps, every reference sample matched
    const int di = q.cells[k].first - q.cells[k - 1].first, dj = q.cells[k].second - q.cells[k - 1].second;
    CHECK(di >= 0);
    CHECK(dj >= 0);
    CHECK(di + dj >= 1);
    CHECK(di <= 1);
    CHECK(dj <= 1);
  }
  CHECK(q.cost < 0.5);  // the odd samples lie half way between two of the reference's
}

TEST_CASE("dtw refuses lengths more than 2 times apart and tables above kMaxDtwCells", "[train][align]") {
  const auto zero = [](int, int) { return 0.0; };
  CHECK(refusal([&] { bt::dtw(10, 30, zero, "f.csv against g.csv"); }).find("f.csv against g.csv: 10 against 30 samples") == 0);
  CHECK(refusal([&] { bt::dtw(30, 10, zero, "x"); }).find("more than 2 times apart") != std::string::npos);
  // The whole table up to kMaxDtwCells, then a band down to 1/kDtwMinBandFraction; refused before anything is allocated.
  CHECK(bt::dtw_band(1 << 13, 1 << 13, "x") == 1 << 13);
  const int r = bt::dtw_band(12000, 12000, "x");
  CHECK(r >= 12000 / bt::kDtwMinBandFraction);
  CHECK(std::size_t(12000) * std::size_t(2 * r + 1) <= bt::kMaxDtwCells);
  const std::string big = refusal([&] { bt::dtw(1 << 15, 1 << 15, zero, "x"); });
  CHECK(big.find("x: dynamic time warping of 32768 against 32768 samples needs a band of at least +-1/8 of the length") == 0);
  // A banded path (a table of 400 x 101 cells for 400 x 400, the narrowest allowed) is the
  // whole table's when the optimum lies inside the band: a warp of at most 30 samples.
  const auto warp = [](int i) { return double(i) + 30.0 * std::sin(M_PI * double(i) / 399.0); };
  const auto wave = [&](int i, int j) { return std::fabs(std::sin(0.05 * warp(i)) - std::sin(0.05 * double(j))); };
  const bt::DtwPath full = bt::dtw(400, 400, wave, "x");
  const bt::DtwPath band = bt::dtw(400, 400, wave, "x", 400 * 101);
  CHECK(bt::dtw_band(400, 400, "x", 400 * 101) == 50);
  CHECK(band.cells == full.cells);
  CHECK(band.cost == full.cost);
  CHECK(refusal([&] { bt::dtw(400, 400, wave, "x", 400 * 99); })
            .find("x: dynamic time warping of 400 against 400 samples needs a band of at least +-1/8 of the length, "
                  "but only +-49 samples fit in 39600 cells") == 0);
}

TEST_CASE("dtw and phase alignment undo a time warp that scale cannot", "[train][align]") {
  const WarpedSet set("phase");
  CHECK(bt::median_duration_index(set.all()) == 1);
  const bt::AlignmentReport scale = set.report(bt::TimeAlign::scale);
  const bt::AlignmentReport dtw = set.report(bt::TimeAlign::dtw);
  const bt::AlignmentReport phase = set.report(bt::TimeAlign::phase);
  INFO(scale.text() << "\n" << dtw.text() << "\n" << phase.text());
  CHECK(dtw.text().find("alignment dtw") == 0);
  CHECK(dtw.reference == set.recs[1].file);
  CHECK(dtw.duration == Approx(3.0));
  CHECK(dtw.residual_pos < 0.2 * scale.residual_pos);
  CHECK(dtw.residual_deg < 0.2 * scale.residual_deg);
  CHECK(phase.residual_pos < scale.residual_pos);
  CHECK(phase.phases == 3);
  // Phase boundaries land on the mean boundary times: the pose there is the task's at s = 0.3.
  const bt::AlignTarget target = bt::align_target(set.all(), bt::TimeAlign::phase, 50.0);
  REQUIRE(target.phase_means.size() == 3);
  CHECK(target.duration == Approx(3.0).epsilon(0.02));
  for (const bt::PoseRecording& r : set.recs) {
    const bt::Resampled s = bt::align_recording(r, target);
    const std::size_t k = std::size_t(std::lround(target.phase_means[0] * 50.0));
    CHECK((s.p[k] - task_p(0.3)).norm() < 0.03);
  }
}

TEST_CASE("dtw aligns durations more than 2 times apart: each recording is scaled onto the reference first",
          "[train][align]") {
  TempDir d("align_ratio");
  write_text(d.str("a.csv"), recording(1.0, 1.3));
  write_text(d.str("b.csv"), recording(3.0, 1.0));
  write_text(d.str("c.csv"), recording(7.0, 0.8));
  const std::vector<bt::PoseRecording> recs = bt::load_pose_dir(d.str(), {});
  const bt::AlignTarget target = bt::align_target({&recs[0], &recs[1], &recs[2]}, bt::TimeAlign::dtw, 50.0);
  CHECK(target.reference_file == recs[1].file);
  for (const bt::PoseRecording& r : recs) {
    const bt::Resampled s = bt::align_recording(r, target);
    REQUIRE(s.t.size() == target.reference.t.size());
    CHECK((s.p.back() - r.p.back()).norm() < 0.01);  // the ends meet the ends (within a sample's motion)
    CHECK((s.p.front() - r.p.front()).norm() < 0.01);
  }
}

TEST_CASE("phase alignment refuses phases out of order, missing, extra or not integer, at FILE:LINE:COLUMN",
          "[train][align]") {
  TempDir d("phase_bad");
  bt::PoseOptions po;
  po.phase_column = "phase";
  const bt::PoseRecording good = load(d, "good.csv", recording(2.0, 1.0), po);
  const auto order = [&](const std::function<int(double)>& ph) {
    const bt::PoseRecording bad = load(d, "bad.csv", recording(2.0, 1.0, ph), po);
    return refusal([&] { bt::align_target({&good, &bad}, bt::TimeAlign::phase, 50.0); });
  };
  // 1, 3, 2: the first 3 is at data row 1 + 0.3 * 200 (line = row + 2, column 9).
  const std::string swapped = order([](double s) { return s < 0.3 ? 1 : s < 0.8 ? 3 : 2; });
  CHECK(swapped.find(d.str("bad.csv") + ":62:9: phase 3 where phase 2 is expected") == 0);
  CHECK(swapped.find("has phases 1, 2, 3 in that order") != std::string::npos);
  const std::string missing = order([](double s) { return s < 0.3 ? 1 : 2; });
  CHECK(missing.find(d.str("bad.csv") + ":202:9: phase 3 is missing") == 0);
  CHECK(order([](double s) { return s < 0.9 ? task_phase(s) : 4; }).find("phase 4 after the last phase") !=
        std::string::npos);
  // A held-out recording is checked against its training set's order too.
  const bt::AlignTarget target = bt::align_target({&good}, bt::TimeAlign::phase, 50.0);
  const bt::PoseRecording two = load(d, "two.csv", recording(2.0, 1.0, [](double s) { return s < 0.5 ? 1 : 2; }), po);
  CHECK(refusal([&] { bt::align_recording(two, target); }).find("phase 3 is missing") != std::string::npos);
  // A label that is not an integer; a missing column.
  std::string text = recording(2.0, 1.0);
  text.replace(text.find(",1\n", text.find('\n', text.find('\n') + 1)), 3, ",1.5\n");
  CHECK(refusal([&] { load(d, "frac.csv", text, po); }).find(d.str("frac.csv") + ":3:9: phase label 1.5 is not an integer") == 0);
  po.phase_column = "segment";
  CHECK(refusal([&] { load(d, "nocol.csv", recording(2.0, 1.0), po); }).find(d.str("nocol.csv") + ":1: missing column 'segment'") == 0);
}

TEST_CASE("rotation-matrix columns read as unit quaternions, sign-continuous", "[train][align]") {
  TempDir d("rotm");
  // The same recording as quaternions (with signs that flip every 0.3 s) and as matrices.
  const bt::PoseRecording q = load(d, "q.csv", recording(2.0, 1.0, task_phase, false, 0.3));
  const bt::PoseRecording m = load(d, "m.csv", recording(2.0, 1.0, task_phase, true));
  REQUIRE(m.q.size() == q.q.size());
  for (std::size_t k = 0; k < m.q.size(); ++k) {
    CHECK(bipose::quat_angle(m.q[k], q.q[k]) < 1e-6);
    CHECK(std::fabs(m.q[k].norm() - 1.0) < 1e-12);
    if (k > 0) CHECK(m.q[k].dot(m.q[k - 1]) > 0.0);
  }
  // A quaternion that is the rotation by pi about x flips the representative's sign inside: still continuous.
  std::string text = "t,px,py,pz,r11,r12,r13,r21,r22,r23,r31,r32,r33\n";
  for (int k = 0; k <= 20; ++k) {
    const double a = M_PI * (0.9 + 0.01 * k);  // through 180 degrees about x
    char buf[200];
    std::snprintf(buf, sizeof buf, "%.2f,0,0,0,1,0,0,0,%.12g,%.12g,0,%.12g,%.12g\n", 0.01 * k, std::cos(a), -std::sin(a),
                  std::sin(a), std::cos(a));
    text += buf;
  }
  const bt::PoseRecording half = load(d, "half.csv", text);
  for (std::size_t k = 1; k < half.q.size(); ++k) CHECK(half.q[k].dot(half.q[k - 1]) > 0.0);
}

TEST_CASE("rotation matrices that are not rotations are refused at FILE:LINE:COLUMN", "[train][align]") {
  TempDir d("rotm_bad");
  const std::string head = "t,px,py,pz,r11,r12,r13,r21,r22,r23,r31,r32,r33\n";
  const std::string row0 = "0,0,0,0,1,0,0,0,1,0,0,0,1\n", row1 = "0.01,0,0,0,1,0,0,0,1,0,0,0,1\n";
  const auto refused = [&](const std::string& bad) {
    return refusal([&] { load(d, "r.csv", head + row0 + row1 + bad); });
  };
  const std::string scaled = refused("0.02,0,0,0,1.01,0,0,0,1,0,0,0,1\n");
  CHECK(scaled.find(d.str("r.csv") + ":4:5: r11..r33 is not a rotation matrix: max |R^T R - I| = 0.0201") == 0);
  const std::string mirror = refused("0.02,0,0,0,-1,0,0,0,1,0,0,0,1\n");
  CHECK(mirror.find(":4:5: r11..r33 is not a rotation matrix") != std::string::npos);
  CHECK(mirror.find("det = -1") != std::string::npos);
  CHECK(mirror.find("reflection") != std::string::npos);
  // Within the tolerance: accepted.
  CHECK(refused("0.02,0,0,0,1.0001,0,0,0,1,0,0,0,1\n").empty());
  CHECK(refusal([&] { load(d, "p.csv", "t,px,py,pz,r11,r12,r13,r21,r22,r23,r31,r32\n0,0,0,0,1,0,0,0,1,0,0,0\n"); })
            .find(":1: missing column 'r33'") != std::string::npos);
  bt::PoseOptions po;
  po.quat_order = bt::QuatOrder::wxyz;
  CHECK(refusal([&] { load(d, "o.csv", head + row0 + row1 + row1, po); }).find(":1:5: the orientation is a rotation matrix") !=
        std::string::npos);
}

TEST_CASE("pose reader refusals: quaternion order, time column and rate", "[train][align]") {
  TempDir d("pose_bad");
  const std::string rows = "0,0,0,0,1,0,0,0\n0.01,0,0,0,1,0,0,0\n0.02,0,0,0,1,0,0,0\n";
  bt::PoseOptions po;
  // q0..q3 do not say where the scalar is.
  CHECK(refusal([&] { load(d, "a.csv", "t,px,py,pz,q0,q1,q2,q3\n" + rows, po); })
            .find(":1:5: columns q0..q3 do not say which component is the scalar") != std::string::npos);
  po.quat_order = bt::QuatOrder::wxyz;
  CHECK(refusal([&] { load(d, "a.csv", "t,px,py,pz,q0,q1,q2,q3\n" + rows, po); }).empty());
  // The names say scalar last; the option says first.
  CHECK(refusal([&] { load(d, "b.csv", "t,px,py,pz,qx,qy,qz,qw\n" + rows, po); })
            .find(":1:8: --quat-order wxyz but the header names the scalar 'qw' last") != std::string::npos);
  po.quat_order = bt::QuatOrder::by_names;
  CHECK(refusal([&] { load(d, "c.csv", "t,px,py,pz,qw,qx,qy\n0,0,0,0,1,0,0\n"); }).find(":1: missing column 'qz'") !=
        std::string::npos);
  // A time column and --rate; neither.
  po.rate = 100.0;
  CHECK(refusal([&] { load(d, "e.csv", "t,px,py,pz,qw,qx,qy,qz\n" + rows, po); })
            .find(":1:1: the file has a time column 't'; --rate is for recordings without one") != std::string::npos);
  po.rate = 0.0;
  CHECK(refusal([&] { load(d, "f.csv", "px,py,pz,qw,qx,qy,qz\n0,0,0,1,0,0,0\n0,0,0,1,0,0,0\n0,0,0,1,0,0,0\n", po); })
            .find(":1: missing column 't' (seconds); for a recording without times give its rate, --rate HZ") !=
        std::string::npos);
}

TEST_CASE("pose options: refusals of train-poses and evaluate", "[train][align][cli]") {
  const WarpedSet set;
  const std::string dir = set.dir.str();
  const struct {
    const char* args;
    const char* message;
  } cases[] = {
      {"--quat-order wzyx", "--quat-order must be wxyz (scalar first) or xyzw (scalar last), got 'wzyx'"},
      {"--rate 0", "--rate"},
      {"--rate 20000", "--rate"},
      {"--rate fast", "--rate"},
      {"--resample 0", "--resample"},
      {"--align warp", "--align must be scale, none or dtw, got 'warp'"},
      {"--align dtw --phase-column phase", "--phase-column aligns piecewise between the phases; it replaces --align dtw"},
      {"--phase-column ''", "--phase-column: empty column name"},
  };
  for (const auto& c : cases) {
    for (const char* cmd : {"evaluate ", "train-poses -o /dev/null "}) {
      const RunResult r = run_bipose(std::string(cmd) + dir + " " + c.args);
      INFO(cmd << c.args << ": " << r.err);
      CHECK(r.code == 2);
      CHECK(r.err.find(c.message) != std::string::npos);
    }
  }
  const RunResult h = run_bipose("evaluate " + dir + " --held-out future");
  CHECK(h.code == 2);
  CHECK(h.err.find("--held-out must be aligned or linear, got 'future'") != std::string::npos);
  // dtw and phase through the command line, with the alignment in the summary.
  TempDir out("align_out");
  const RunResult t = run_bipose("train-poses " + dir + " -o " + out.str("m.bpm") + " --align dtw --states 3");
  INFO(t.err);
  CHECK(t.code == 0);
  CHECK(t.err.find("alignment dtw:") != std::string::npos);
  const RunResult p = run_bipose("evaluate " + dir + " --phase-column phase --states 3 --json --reproductions " +
                                  out.str("reps"));
  INFO(p.err);
  CHECK(p.code == 0);
  CHECK(p.out.find("\"mean\"") != std::string::npos);
  // One reproduction file per held-out recording, named like it and named in the JSON.
  std::size_t files = 0;
  for (const auto& e : fs::directory_iterator(dir)) {
    if (e.path().extension() != ".csv") continue;
    ++files;
    const std::string rep = out.str("reps/" + e.path().filename().string());
    CHECK(fs::exists(rep));
    CHECK(p.out.find(rep) != std::string::npos);
  }
  CHECK(files >= 3);
  // The input folder as --reproductions: refused before any work, the recordings untouched.
  std::vector<std::pair<std::string, std::string>> before;
  for (const auto& e : fs::directory_iterator(dir)) before.emplace_back(e.path().string(), read_text(e.path().string()));
  const RunResult in = run_bipose("evaluate " + dir + " --states 3 --reproductions " + dir);
  INFO(in.err);
  CHECK(in.code == 2);
  CHECK(in.err.find("(--reproductions) is the input file") != std::string::npos);
  CHECK(in.err.find("refusing to overwrite it") != std::string::npos);
  for (const auto& b : before) CHECK(read_text(b.first) == b.second);
}

}  // namespace align_test
