// Frame relevance (bipose/train/relevance.hpp): the precision-trace weights
// against hand-computed cases, the mixing over time, and the output formats.
#include <catch2/catch.hpp>

#include "bipose/train/relevance.hpp"

using namespace bipose::train;

namespace {
// Two states at t = 1 and t = 3, outputs a1, a2 (block "a") and b1 (block "b").
TPGMM two_state_model(double var_a0, double var_a1) {
  TPGMM m = TPGMM::zeros(4, 2, 2);
  m.vars = {"t", "a1", "a2", "b1"};
  m.priors = {0.5, 0.5};
  m.reg = 1e-3;
  for (int j = 0; j < 2; ++j)
    for (int k = 0; k < 2; ++k) {
      m.m(j, k)[0] = 1.0 + 2.0 * k;
      m.s(j, k) = Eigen::MatrixXd::Identity(4, 4) * 1e-3;
      m.s(j, k)(0, 0) = 0.25;
    }
  // State 0: block a is 4x more precise in frame 0 along both outputs.
  m.s(0, 0)(1, 1) = m.s(0, 0)(2, 2) = var_a0;
  m.s(1, 0)(1, 1) = m.s(1, 0)(2, 2) = var_a1;
  return m;
}
}  // namespace

TEST_CASE("frame relevance: precision-trace weights, mixed by the GMR weights", "[train][relevance]") {
  TPGMM m = two_state_model(1e-3, 4e-3);
  bipose::ModelInfo info;
  info.frame_kind[0] = bipose::FrameKind::partner;
  info.frame_kind[1] = bipose::FrameKind::object;
  const auto blocks = output_blocks(m);
  REQUIRE(blocks.size() == 2);
  CHECK(blocks[0].name == "a");
  CHECK(blocks[0].first == 1);
  CHECK(blocks[0].size == 2);
  CHECK(blocks[1].name == "b");
  const FrameRelevance r = frame_relevance(m, info, {1.0, 2.0, 3.0});
  REQUIRE(r.frames == std::vector<std::string>{"partner", "object"});
  // At t = 1 state 0 dominates: 1000 / (1000 + 250) = 0.8 (both outputs).
  CHECK(r.weight[0][0][0] == Approx(0.8).epsilon(1e-3));
  CHECK(r.weight[0][0][1] == Approx(0.2).epsilon(1e-2));
  // Midway both states weigh the same: (0.8 + 0.5) / 2.
  CHECK(r.weight[1][0][0] == Approx(0.65).epsilon(1e-9));
  // At t = 3 only state 1, equal frames.
  CHECK(r.weight[2][0][0] == Approx(0.5).epsilon(1e-3));
  for (const auto& wt : r.weight)
    for (const auto& wb : wt) CHECK(wb[0] + wb[1] == Approx(1.0));
  // Block b: equal in both frames at every time; all of it is reg.
  CHECK(r.weight[0][1][0] == Approx(0.5));
  CHECK(r.reg_share[1][1][0] == Approx(1.0));
  CHECK(r.reg_share[0][0][1] == Approx(0.25).epsilon(1e-2));

  SECTION("the part of a block explained by t is no variability") {
    // Frame 1's block a is wide, but all of it along t: conditioned on t it is as tight as frame 0.
    TPGMM c = two_state_model(1e-3, 1e-3);
    Eigen::MatrixXd& S = c.s(1, 0);
    S(1, 1) = 1e-3 + 0.25 * 0.04;  // a1 = 0.2 t + noise
    S(0, 1) = S(1, 0) = 0.25 * 0.2;
    const FrameRelevance rc = frame_relevance(c, info, {1.0});
    CHECK(rc.weight[0][0][0] == Approx(0.5).epsilon(1e-3));
  }
  SECTION("block names are unique: a stem seen before gets its first variable's index") {
    TPGMM c = two_state_model(1e-3, 1e-3);
    c.vars = {"t", "a1", "b1", "a2"};
    const auto bl = output_blocks(c);
    REQUIRE(bl.size() == 3);
    CHECK(bl[0].name == "a");
    CHECK(bl[1].name == "b");
    CHECK(bl[2].name == "a_3");
    CHECK(bl[2].first == 3);
  }
  SECTION("formats") {
    const std::string csv = relevance_csv(r);
    CHECK(csv.rfind("t,w_a_partner,w_a_object,w_b_partner,w_b_object\n1,0.79", 0) == 0);
    const std::string json = relevance_json(r);
    CHECK(json.find("\"frames\": [\"partner\", \"object\"]") != std::string::npos);
    CHECK(json.find("\"a\": {\"partner\": [0.79") != std::string::npos);
  }
  SECTION("times and errors") {
    // Trained range: mean 2, variance 0.25 + 1, so 2 -+ sqrt(3.75) = [0.064, 3.936];
    // the multiples of the step inside it.
    const auto t = relevance_times(m, 0.5);
    CHECK(t == std::vector<double>{0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 3.5});
    CHECK_THROWS_WITH(relevance_times(m, 0.0), Catch::Contains("time step"));
    m.s(0, 1)(3, 3) = -1.0;
    CHECK_THROWS_WITH(frame_relevance(m, info, {1.0}), Catch::Contains("block b in frame 0, state 1"));
  }
}
