// Real kinesthetic recordings (../shared/data/real-wiping/rim, skipped when
// absent): `bipose train-poses` then `bipose evaluate` with every default, and
// the leave-one-out errors under bounds of 1.5 x the figures measured when the
// defaults were chosen (docs/real-data.md): product-then-gmr 0.182 m / 30.8 deg,
// gmr-then-product 0.156 m / 22.5 deg (mean over the 5 held-out demonstrations).
#include <catch2/catch.hpp>

#include <cstdlib>
#include <string>

#include "train_helpers.hpp"

using namespace train_test;

namespace {
// The two numbers of "KEY": [a, b] inside the "mean" object of evaluate --json.
void mean_pair(const std::string& json, const std::string& key, double v[2]) {
  const std::size_t m = json.find("\"mean\"");
  REQUIRE(m != std::string::npos);
  const std::size_t k = json.find("\"" + key + "\": [", m);
  REQUIRE(k != std::string::npos);
  const char* p = json.c_str() + k + key.size() + 5;
  char* end = nullptr;
  v[0] = std::strtod(p, &end);
  v[1] = std::strtod(end + 1, nullptr);
}
}  // namespace

TEST_CASE("real data: rim recordings train and generalise with every default", "[train][real]") {
  const std::string dir = shared_dir() + "/data/real-wiping/rim";
  if (!fs::is_directory(dir)) {
    WARN("skipped: " << dir << " is absent");
    return;
  }
  TempDir out("real");
  const RunResult t = run_bipose("train-poses " + dir + " -o " + out.str("rim.bpm"));
  INFO(t.err);
  REQUIRE(t.code == 0);
  CHECK(t.err.find("alignment scale") != std::string::npos);
  const RunResult e = run_bipose("evaluate " + dir + " --json");
  INFO(e.err);
  REQUIRE(e.code == 0);
  double pos[2], ori[2];
  mean_pair(e.out, "pos_rmse_m", pos);
  mean_pair(e.out, "ori_rmse_deg", ori);
  CHECK(pos[0] < 1.5 * 0.182);
  CHECK(ori[0] < 1.5 * 30.8);
  CHECK(pos[1] < 1.5 * 0.156);
  CHECK(ori[1] < 1.5 * 22.5);
}
