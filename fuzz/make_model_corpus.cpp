// Writes the committed seed corpus of fuzz_model_file: small valid model files
// (bimanual P = 1, 2; generic D = 2..4, P = 1..3; float32 and float64
// payloads), deterministic for the fixed seed, in the writer's format version
// (the regression_*.bpm seeds stay in the version they were found in).
//   make_model_corpus OUT_DIR
#include <Eigen/Dense>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

#include "bipose/core/attractor.hpp"
#include "bipose/core/model_file.hpp"
#include "bipose/core/quaternion.hpp"
#include "bipose/testkit/model_factory.hpp"
#include "bipose/testkit/random_draws.hpp"

namespace {

using namespace bipose;

std::vector<std::uint8_t> make(std::mt19937_64& g, bool bim, int D, int K, int P, PayloadScalar scalar) {
  ModelInfo info;
  info.schema = bim ? Schema::bimanual : Schema::generic;
  info.scalar = scalar;
  info.D = static_cast<std::uint16_t>(D);
  info.K = static_cast<std::uint16_t>(K);
  info.P = static_cast<std::uint16_t>(P);
  std::normal_distribution<double> nd(0.0, 1.0);
  if (bim) {
    Quat<double> refs[3];
    for (Quat<double>& r : refs) {
      r = bipose_test::random_quat(g);
      if (r[0] < 0) r = -r;
    }
    const ArmGains<double> gains[2] = {paper_gains_left<double>(), paper_gains_right<double>()};
    set_bimanual_header(info, P, refs, gains);
    // The attractor guard (format 2): a bound per arm, so the fuzzer mutates live fields.
    for (int a = 0; a < 2; ++a) {
      info.max_attractor_speed[a] = 0.5 + 0.25 * a;
      info.max_attractor_rate[a] = 2.0 + a;
    }
  }
  info.iterations = 7;
  info.loglik = 1.5;
  info.bic = -20.0;
  info.reg = 1e-4;
  bipose_test::ModelArrays a(info);
  for (double& p : a.priors) p = 1.0 / K;
  for (int p = 0; p < P; ++p)
    for (int k = 0; k < K; ++k) {
      double* m = a.mean(p, k);
      m[0] = 8.0 * (k + 0.5) / K;
      for (int d = 1; d < D; ++d) m[d] = 0.3 * nd(g);
      if (bim) bipose_test::random_quaternion_blocks(g, m);
      Eigen::MatrixXd S = bipose_test::random_spd<Eigen::Dynamic>(g, D, 2e-3, 5e-2);
      S(0, 0) += 0.5;
      a.set_covariance(p, k, S);
    }
  return a.bytes();
}

bool save(const std::string& path, const std::vector<std::uint8_t>& b) {
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (!f) return false;
  const bool ok = std::fwrite(b.data(), 1, b.size(), f) == b.size();
  return std::fclose(f) == 0 && ok;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: make_model_corpus OUT_DIR\n");
    return 2;
  }
  const std::string dir = argv[1];
  std::mt19937_64 g(20150928);
  struct Spec {
    const char* name;
    bool bim;
    int D, K, P;
    PayloadScalar s;
  };
  const Spec specs[] = {
      {"bimanual_k1_p1_f64", true, 15, 1, 1, PayloadScalar::f64},
      {"bimanual_k2_p2_f64", true, 15, 2, 2, PayloadScalar::f64},
      {"bimanual_k3_p2_f32", true, 15, 3, 2, PayloadScalar::f32},
      {"bimanual_k2_p1_f32", true, 15, 2, 1, PayloadScalar::f32},
      {"generic_d2_k1_p1_f64", false, 2, 1, 1, PayloadScalar::f64},
      {"generic_d3_k2_p2_f64", false, 3, 2, 2, PayloadScalar::f64},
      {"generic_d4_k3_p3_f32", false, 4, 3, 3, PayloadScalar::f32},
  };
  int n = 0;
  for (const Spec& s : specs) {
    const std::vector<std::uint8_t> b = make(g, s.bim, s.D, s.K, s.P, s.s);
    if (b.empty() || !save(dir + "/" + s.name + ".bpm", b)) {
      std::fprintf(stderr, "make_model_corpus: cannot write %s\n", s.name);
      return 1;
    }
    ++n;
  }
  std::printf("%d model files in %s\n", n, dir.c_str());
  return 0;
}
