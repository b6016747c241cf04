// Real kinesthetic recordings (../shared/data/real-wiping/rim, skipped when
// absent): `bipose train-poses` then `bipose evaluate` with every default
// (--align dtw), and the leave-one-out errors under bounds of 1.5 x the figures
// measured when dtw became the default (docs/real-data.md): product-then-gmr
// 0.162 m / 25.9 deg, gmr-then-product 0.154 m / 23.3 deg (mean over the 5
// held-out demonstrations). 1.5 x leaves room for a change of EM's start or of
// the float rounding, and stays below what a broken alignment or frame gives
// (--align none: 0.211 m / 36.0 deg; the world frame only: 77 deg).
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
  CHECK(t.err.find("alignment dtw") != std::string::npos);
  const RunResult e = run_bipose("evaluate " + dir + " --json");
  INFO(e.err);
  REQUIRE(e.code == 0);
  double pos[2], ori[2];
  mean_pair(e.out, "pos_rmse_m", pos);
  mean_pair(e.out, "ori_rmse_deg", ori);
  CHECK(pos[0] < 1.5 * 0.162);
  CHECK(ori[0] < 1.5 * 25.9);
  CHECK(pos[1] < 1.5 * 0.154);
  CHECK(ori[1] < 1.5 * 23.3);
}
