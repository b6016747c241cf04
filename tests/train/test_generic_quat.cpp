// Quaternion blocks of generic models (`bipose train --generic --quat W`): a
// single-arm pose task (t, position, unit quaternion) seen from the object and
// the world; docs/data-formats.md "Quaternion blocks".
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <string>

#include "bipose/core/quaternion.hpp"
#include "bipose/train/csv.hpp"
#include "bipose/train/generic.hpp"
#include "bipose/train/model_io.hpp"
#include "train_helpers.hpp"

using namespace bipose::train;
using namespace train_test;

namespace {


bipose::Quat<double> yaw(double a) { return bipose::Quat<double>(std::cos(a / 2), 0, 0, std::sin(a / 2)); }
bipose::Quat<double> roll(double a) { return bipose::Quat<double>(std::cos(a / 2), std::sin(a / 2), 0, 0); }

// Frame row for D = 8: A = blkdiag(1, R(q), E(q)), b = [0, p, 0].
std::string pose_frame_row(const std::string& keys, const bipose::Quat<double>& q, const Eigen::Vector3d& p,
                           double couple = 0.0) {
  Eigen::MatrixXd A = Eigen::MatrixXd::Identity(kPoseD, kPoseD);
  A.block<3, 3>(1, 1) = bipose::quat_to_rotation(q);
  A.block<4, 4>(kPoseQ, kPoseQ) = bipose::qmatrix(q);
  A(kPoseQ, 1) = couple;
  std::string s = keys;
  for (int r = 0; r < kPoseD; ++r)
    for (int c = 0; c < kPoseD; ++c) s += "," + fmt(A(r, c));
  s += ",0";
  for (int i = 0; i < 3; ++i) s += "," + fmt(p[i]);
  for (int i = 0; i < 4; ++i) s += ",0";
  return s + "\n";
}
bipose::Quat<double> object_q(int d) { return yaw(0.4 * d - 0.3); }
Eigen::Vector3d object_p(int d) { return Eigen::Vector3d(0.1 * d, -0.05 * d, 0.02); }

// Three demonstrations of one motion in each demo's object frame. `flip`: every
// third measured quaternion negated (the same orientations). `norm`: the scale of
// one sample's quaternion (1 = unit).
void write_task(const TempDir& dir, bool flip, double norm = 1.0, double couple = 0.0) {
  std::string s = "demo,t,px,py,pz,qw,qx,qy,qz\n";
  std::string f = frame_header(kPoseD, true);
  for (int d = 0; d < 3; ++d) {
    for (int n = 0; n < 40; ++n) {
      const double t = 0.05 * n;
      const Eigen::Vector3d pl(0.2 * std::cos(t), 0.2 * std::sin(t), 0.1 * t);
      const bipose::Quat<double> ql = bipose::qmul(yaw(0.5 * t + 0.01 * d), roll(0.2 * std::sin(t)));
      const Eigen::Vector3d p = bipose::quat_to_rotation(object_q(d)) * pl + object_p(d);
      bipose::Quat<double> q = bipose::qmul(object_q(d), ql);
      if (flip && n % 3 == 0) q = -q;
      if (d == 1 && n == 7) q = q * norm;
      s += std::to_string(d) + "," + fmt(t) + "," + fmt(p[0]) + "," + fmt(p[1]) + "," + fmt(p[2]);
      for (int c = 0; c < 4; ++c) s += "," + fmt(q[c]);
      s += "\n";
    }
    f += pose_frame_row(std::to_string(d) + ",-1,0", object_q(d), object_p(d), d == 2 ? couple : 0.0);
    f += pose_frame_row(std::to_string(d) + ",-1,1", bipose::quat_identity<double>(), Eigen::Vector3d::Zero());
  }
  write_text(dir.str("samples.csv"), s);
  write_text(dir.str("frames.csv"), f);
}

RunResult train(const TempDir& in, const TempDir& out, const std::string& model, const std::string& flags) {
  return run_bipose("train --generic " + in.str("samples.csv") + " " + in.str("frames.csv") + " -o " + out.str(model) +
                    " --states 3 --quiet " + flags);
}

// Regression at a new object pose; returns the largest |norm - 1| of the output quaternions.
double regress_quat_norm_error(const TempDir& out, const std::string& model, const std::string& frames_extra = "") {
  std::string in = "t\n";
  for (int n = 0; n < 40; ++n) in += fmt(0.05 * n) + "\n";
  write_text(out.str("repro_input.csv"), in);
  std::string f = frame_header(kPoseD, false);
  f += frames_extra.empty() ? pose_frame_row("-1,0", yaw(1.2), Eigen::Vector3d(0.3, 0.2, 0)) : frames_extra;
  f += pose_frame_row("-1,1", bipose::quat_identity<double>(), Eigen::Vector3d::Zero());
  write_text(out.str("repro_frames.csv"), f);
  const RunResult r = run_bipose("regress " + out.str(model) + " --input " + out.str("repro_input.csv") + " --frames " +
                                 out.str("repro_frames.csv") + " -o " + out.str("repro.csv"));
  INFO(r.err);
  if (r.code != 0) return -1.0;
  const CsvTable t = CsvTable::read(out.str("repro.csv"));
  double worst = 0.0;
  for (std::size_t n = 0; n < t.rows(); ++n) {
    double s2 = 0.0;
    for (int c = kPoseQ; c < kPoseQ + 4; ++c) s2 += t.number(n, c) * t.number(n, c);
    worst = std::max(worst, std::fabs(std::sqrt(s2) - 1.0));
  }
  return worst;
}

}  // namespace

TEST_CASE("generic --quat: a declared block is stored, hemisphere-consistent and normalised", "[train][generic][quat]") {
  TempDir in("gq"), flipped("gqf"), out("gqo");
  write_task(in, false);
  write_task(flipped, true);
  REQUIRE(train(in, out, "q.bin", "--quat qw").code == 0);
  REQUIRE(train(flipped, out, "qf.bin", "--quat qw").code == 0);
  REQUIRE(train(in, out, "plain.bin", "").code == 0);
  const HostModel m = load_model(out.str("q.bin"));
  REQUIRE(m.info.Q == 1);
  CHECK(m.info.quat_start[0] == kPoseQ);
  const bipose::Quat<double> ref(m.info.quat_ref[0][0], m.info.quat_ref[0][1], m.info.quat_ref[0][2],
                                 m.info.quat_ref[0][3]);
  CHECK(std::fabs(ref.norm() - 1.0) < 1e-12);
  CHECK(load_model(out.str("plain.bin")).info.Q == 0);
  // q and -q are one orientation: the model does not see the difference.
  CHECK(read_text(out.str("qf.bin")) == read_text(out.str("q.bin")));
  // Reproduction in a new object frame: unit quaternions with the block, not without.
  CHECK(regress_quat_norm_error(out, "q.bin") == Approx(0.0).margin(1e-12));
  CHECK(regress_quat_norm_error(out, "plain.bin") > 1e-6);
}

TEST_CASE("generic --quat: refusals name the file, row and column", "[train][generic][quat][bad]") {
  TempDir in("gqb"), out("gqbo");
  write_task(in, false);
  auto refused = [&](const std::string& flags, const std::string& needle) {
    const RunResult r = train(in, out, "m.bin", flags);
    INFO(flags << "\n" << r.err);
    CHECK(r.code == 2);
    CHECK(r.err.find(needle) != std::string::npos);
    CHECK_FALSE(fs::exists(out.str("m.bin")));
  };
  refused("--quat qx2", "--quat 'qx2': no such variable");
  refused("--quat t", "the first variable is the GMR input");
  refused("--quat qy", "only 2 from 'qy' on");
  refused("--quat qw,qw", "overlaps the block at 'qw'");
  refused("--quat qw,", "an empty variable name");
  const RunResult r = run_bipose("train " + in.str() + " --quat qw -o " + out.str("m.bin"));
  CHECK(r.code == 2);
  CHECK(r.err.find("--quat declares quaternion blocks of --generic data") != std::string::npos);
  // A sample that is not a unit quaternion: its line (header = 1; demo 1, row 7) and the qw column.
  write_task(in, false, 1.5);
  refused("--quat qw", in.str("samples.csv") + ":49:6: quaternion block 'qw' has norm 1.5");
  // A frame that mixes the block with a position.
  write_task(in, false, 1.0, 0.3);
  refused("--quat qw", in.str("frames.csv") + ":6:");
  refused("--quat qw", "does not rotate quaternion block 'qw' (variables 4..7) by itself");
  // regress checks the reproduction frames by the same rule.
  write_task(in, false);
  REQUIRE(train(in, out, "q.bin", "--quat qw").code == 0);
  CHECK(regress_quat_norm_error(out, "q.bin", pose_frame_row("-1,0", yaw(0.2), Eigen::Vector3d::Zero(), 0.5)) == -1.0);
}
