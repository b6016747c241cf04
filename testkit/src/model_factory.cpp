// The random model-file factory (model_factory.hpp), compiled once: host only.
#include "bipose/testkit/model_factory.hpp"

namespace bipose_test {

std::vector<std::uint8_t> make_model_file(std::mt19937_64& g, const FactoryOptions& o, bool bimanual, int D_generic) {
  using namespace bipose;
  ModelInfo info;
  info.schema = Schema::generic;
  info.scalar = o.scalar;
  info.D = static_cast<std::uint16_t>(D_generic);
  info.K = static_cast<std::uint16_t>(o.K);
  info.P = static_cast<std::uint16_t>(o.P);
  if (bimanual) {
    Quat<double> refs[3];
    for (Quat<double>& r : refs) r = canonical_sign(random_quat(g));  // the reader requires the trainer's sign
    const ArmGains<double> gains[2] = {paper_gains_left<double>(), paper_gains_right<double>()};
    set_bimanual_header(info, o.P, refs, gains);
  }
  const int D = info.D, K = o.K, P = o.P;
  info.iterations = 42;
  info.loglik = 12.5;
  info.bic = -300.0;
  info.reg = o.reg;
  ModelArrays a(info);
  std::uniform_real_distribution<double> u(0.5, 1.5), pos(-0.4, 0.4);
  double psum = 0.0;
  for (double& p : a.priors) psum += p = u(g);
  for (double& p : a.priors) p /= psum;
  const double bin = o.duration / K;
  for (int p = 0; p < P; ++p)
    for (int k = 0; k < K; ++k) {
      double* m = a.mean(p, k);
      m[0] = (k + 0.5) * bin;
      for (int d = 1; d < D; ++d) m[d] = pos(g);
      if (bimanual) random_quaternion_blocks(g, m);
      a.set_covariance(p, k, with_time_variance(random_spd<Eigen::Dynamic>(g, D, o.eig_lo, o.eig_hi), 0.3 * bin * bin));
    }
  return a.bytes();
}

}  // namespace bipose_test
