// Quaternion signs never matter: q and -q (samples, object streams) and E(q)
// and E(-q) (generic frames' quaternion blocks, training and reproduction
// frames) train byte-identical models and give identical reproductions; an
// orthogonal block that is not +-E(q) is refused. Small data, in process.
#include <catch2/catch.hpp>

#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "bipose/core/quaternion.hpp"
#include "bipose/train/csv.hpp"
#include "bipose/train/generic.hpp"
#include "bipose/train/model_io.hpp"
#include "bipose/train/reproduce.hpp"
#include "bipose/train/tpgmm.hpp"
#include "train_helpers.hpp"

using namespace bipose::train;
using namespace train_test;

namespace {


bipose::Quat<double> axis_angle(double x, double y, double z, double a) {
  const Eigen::Vector3d u = Eigen::Vector3d(x, y, z).normalized() * std::sin(a / 2);
  return bipose::Quat<double>(std::cos(a / 2), u[0], u[1], u[2]);
}

// "A.., b.." of a pose frame; `sign` -1 writes the block as E(-q); `right` the right-product matrix.
std::string frame_fields(const bipose::Quat<double>& q, const Eigen::Vector3d& p, double sign, bool right = false) {
  Eigen::MatrixXd A = Eigen::MatrixXd::Identity(kPoseD, kPoseD);
  A.block<3, 3>(1, 1) = bipose::quat_to_rotation(q);
  Eigen::Matrix4d E = bipose::qmatrix(q);
  if (right)
    for (int i = 0; i < 4; ++i) E.col(i) = bipose::qmul(bipose::Quat<double>(Eigen::Vector4d::Unit(i)), q);
  A.block<4, 4>(kPoseQ, kPoseQ) = sign * E;
  std::string s;
  for (int r = 0; r < kPoseD; ++r)
    for (int c = 0; c < kPoseD; ++c) s += "," + fmt(A(r, c));
  s += ",0," + fmt(p[0]) + "," + fmt(p[1]) + "," + fmt(p[2]) + ",0,0,0,0";
  return s;
}

// Three demos of 24 rows: frame 0 static at an object pose whose w is near 0
// (where a w >= 0 rule would split similar frames), frame 1 moving per step.
// `flip(i)` says whether the i-th quaternion written is negated.
template <typename Flip>
void write_generic(const TempDir& dir, Flip flip, bool right = false) {
  std::string s = "demo,t,px,py,pz,qw,qx,qy,qz\n", f = frame_header(kPoseD, true);
  for (int d = 0; d < 3; ++d) {
    const bipose::Quat<double> oq = axis_angle(1, 0.2 * d, 0, 3.1 + 0.1 * d);  // w about 0, either side
    const Eigen::Vector3d op(0.1 * d, 0.05, 0.0);
    f += std::to_string(d) + ",-1,0" + frame_fields(oq, op, flip() ? -1.0 : 1.0, right && d == 1) + "\n";
    for (int n = 0; n < 24; ++n) {
      const double t = 0.1 * n;
      const bipose::Quat<double> mq = axis_angle(0, 0, 1, 0.05 * n + 0.02 * d);
      f += std::to_string(d) + "," + std::to_string(n) + ",1" +
           frame_fields(mq, Eigen::Vector3d(0, 0.01 * n, 0), flip() ? -1.0 : 1.0) + "\n";
      const bipose::Quat<double> q = bipose::qmul(oq, axis_angle(0, 1, 0, 0.5 * std::sin(t) + 0.03 * d));
      const Eigen::Vector3d p = op + Eigen::Vector3d(0.2 * std::cos(t), 0.1 * t, 0.02 * d);
      const double sg = flip() ? -1.0 : 1.0;
      s += std::to_string(d) + "," + fmt(t) + "," + fmt(p[0]) + "," + fmt(p[1]) + "," + fmt(p[2]);
      for (int c = 0; c < 4; ++c) s += "," + fmt(sg * q[c]);
      s += "\n";
    }
  }
  write_text(dir.str("samples.csv"), s);
  write_text(dir.str("frames.csv"), f);
}

// The model bytes of 3 states, as bipose train writes them.
std::vector<std::uint8_t> model_of(const TPData& data, bipose::ModelInfo info) {
  EMOptions em;
  em.K = 3;
  const EMResult r = train_tpgmm(data, em);
  info.iterations = static_cast<std::uint32_t>(r.iterations);
  info.loglik = r.loglik;
  return model_bytes(r.model, info);
}
std::vector<std::uint8_t> train_generic(const TempDir& dir) {
  const GenericData g = load_generic(dir.str("samples.csv"), dir.str("frames.csv"), {"qw"});
  bipose::ModelInfo info;
  info.Q = 1;
  info.quat_start[0] = static_cast<std::uint16_t>(g.quats[0].start);
  for (int c = 0; c < 4; ++c) info.quat_ref[0][c] = g.quats[0].ref[c];
  return model_of(generic_tpdata(g), info);
}
std::vector<std::uint8_t> train_bimanual(const std::string& dir) {
  Warnings w;
  std::vector<BimanualDemo> demos = load_bimanual_dir(dir, w);
  HemisphereRefs refs;
  const BimanualOptions bo;
  const TPData data = preprocess_bimanual(demos, bo, refs, w);
  return model_of(data, bimanual_info(bo, refs));
}

// Text negation of a field ("0.5" <-> "-0.5"): exact, as a sign flip must be.
std::string negate(const std::string& v) { return v[0] == '-' ? v.substr(1) : "-" + v; }

}  // namespace

TEST_CASE("signs: any subset of sample and frame signs trains a byte-identical generic model", "[train][signs]") {
  TempDir ref("sg"), out("sgf");
  write_generic(ref, [] { return false; });
  const std::vector<std::uint8_t> r0 = train_generic(ref);
  std::mt19937 rng(7);
  for (int trial = 0; trial < 4; ++trial) {
    write_generic(out, [&rng] { return (rng() & 1u) != 0; });
    INFO("trial " << trial);
    CHECK(train_generic(out) == r0);
  }
  // Reproduction frames: E(q) or E(-q), static or per step, the same outputs.
  const HostModel m = parse_model("m", r0);
  std::string in = "t\n";
  for (int n = 0; n < 10; ++n) in += fmt(0.2 * n) + "\n";
  write_text(out.str("in.csv"), in);
  std::vector<std::vector<double>> first;
  for (int trial = 0; trial < 3; ++trial) {
    std::string f = frame_header(kPoseD, false);
    f += "-1,0" + frame_fields(axis_angle(1, 0.1, 0, 3.0), Eigen::Vector3d(0.2, 0, 0), trial == 1 ? -1.0 : 1.0) + "\n";
    for (int n = 0; n < 10; ++n)
      f += std::to_string(n) + ",1" +
           frame_fields(axis_angle(0, 0, 1, 0.1 * n), Eigen::Vector3d::Zero(), (trial + n) % 2 ? -1.0 : 1.0) + "\n";
    write_text(out.str("fr.csv"), f);
    const ReproInput ri = load_repro(out.str("in.csv"), out.str("fr.csv"), kPoseD, 2, {kPoseQ});
    for (int n = 0; n < 10; ++n)
      for (auto order : {bipose::ReproductionOrder::product_then_gmr, bipose::ReproductionOrder::gmr_then_product}) {
        const Reproduction rep = reproduce(m.gmm, ri.input[std::size_t(n)], ri.frames[std::size_t(n)], order, {kPoseQ});
        std::vector<double> v(rep.mu.data(), rep.mu.data() + rep.mu.size());
        if (trial == 0)
          first.push_back(v);
        else
          CHECK(v == first[std::size_t(n * 2 + (order == bipose::ReproductionOrder::gmr_then_product))]);
      }
  }
}

TEST_CASE("signs: a right-product block is refused with its place and the product expected", "[train][signs][bad]") {
  TempDir dir("sgr");
  write_generic(dir, [] { return false; }, true);
  try {
    (void)load_generic(dir.str("samples.csv"), dir.str("frames.csv"), {"qw"});
    FAIL("accepted");
  } catch (const InputError& e) {
    const std::string m = e.what();
    INFO(m);
    // demo 1's static frame: line 2 + 25 rows of demo 0; column of A44 (3 keys + 4 * 8 + 4 + 1).
    CHECK(m.find("frames.csv:27:40: ") != std::string::npos);
    CHECK(m.find("right-product matrix") != std::string::npos);
    CHECK(m.find("left-product matrix E(q)") != std::string::npos);
  }
}

TEST_CASE("signs: any subset of l_q, r_q, o_q signs trains a byte-identical bimanual model", "[train][signs]") {
  SynthOptions so;
  so.duration = 1.5;
  so.rate = 40.0;
  TempDir ref("sb"), out("sbf");
  write_synth_demos(ref.str(), 3, so);
  const std::vector<std::uint8_t> r0 = train_bimanual(ref.str());
  std::mt19937 rng(11);
  for (int trial = 0; trial < 3; ++trial) {
    for (int d = 0; d < 3; ++d) {
      const std::string name = "/demo" + std::to_string(d) + ".csv";
      std::istringstream is(read_text(ref.str() + name));
      std::string line, text, header;
      std::getline(is, header);
      text = header + "\n";
      std::vector<std::string> names;
      {
        std::stringstream hs(header);
        for (std::string h; std::getline(hs, h, ',');) names.push_back(h);
      }
      while (std::getline(is, line)) {
        std::vector<std::string> v;
        std::stringstream ls(line);
        for (std::string x; std::getline(ls, x, ',');) v.push_back(x);
        for (const char* q : {"l_q", "r_q", "o_q"}) {
          if ((rng() & 1u) == 0) continue;
          for (std::size_t c = 0; c < names.size(); ++c)
            if (names[c].rfind(q, 0) == 0) v[c] = negate(v[c]);
        }
        for (std::size_t c = 0; c < v.size(); ++c) text += (c ? "," : "") + v[c];
        text += "\n";
      }
      write_text(out.str() + name, text);
    }
    INFO("trial " << trial);
    const std::vector<std::uint8_t> b = train_bimanual(out.str());
    std::size_t first_diff = 0;
    while (first_diff < b.size() && first_diff < r0.size() && b[first_diff] == r0[first_diff]) ++first_diff;
    INFO("first differing byte " << first_diff << " of " << r0.size());
    CHECK(b.size() == r0.size());
    CHECK(first_diff == r0.size());
  }
}
