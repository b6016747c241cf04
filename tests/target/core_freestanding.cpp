// Compiled only in the Cortex-M cross build: instantiates the core math in
// float (and double) under -fno-exceptions -fno-rtti, proving core/ is
// freestanding. Nothing here runs; the runtime's images do (port/cortex_m).
#include "bipose/core/attractor.hpp"
#include "bipose/core/frames.hpp"
#include "bipose/core/gaussian.hpp"
#include "bipose/core/gmr.hpp"
#include "bipose/core/model_file.hpp"

namespace bipose_target {

template <typename S>
S exercise_core(const S* in) noexcept {
  using namespace bipose;
  constexpr int DM = 15;
  const Quat<S> a = Quat<S>(in[0], in[1], in[2], in[3]).normalized();
  const Quat<S> b = qexp<S>(Vec3<S>(in[4], in[5], in[6]));
  S acc = qlog(qmul(a, qconj(b))).sum() + quat_angle(a, b) + slerp(a, b, in[7]).sum();
  acc += rotation_to_quat(quat_to_rotation(a)).sum();
  Pose<S> L, R, O;
  L.q = a;
  R.q = b;
  Frame<S, bimanual::D> f[2];
  bimanual_task_frames(2, L, R, O, f);
  VecN<S, DM> mus[2] = {VecN<S, DM>::Ones(DM), VecN<S, DM>::Zero(DM)};
  MatN<S, DM> precs[2] = {f[0].A * f[0].A.transpose(), f[1].A * f[1].A.transpose()};
  VecN<S, DM> mu, out;
  MatN<S, DM> sig, lam, cov;
  gaussian_product<S, DM>(2, mus, precs, mu, sig, lam);
  S pri[2] = {S(0.5), S(0.5)}, w[2];
  gmr_on_first<S, DM>(2, pri, mus, precs, in[8], S(1e-4), out, cov, w);
  const ArmGains<S> g = paper_gains_left<S>();
  acc += orientation_command(g, orientation_attractor(g, a, Vec3<S>::Ones(), Vec3<S>::Zero()), b, Vec3<S>::Zero()).sum();
  acc += position_command(g, position_attractor(g, Vec3<S>::Ones(), Vec3<S>::Ones(), Vec3<S>::Ones()), Vec3<S>::Zero(),
                          Vec3<S>::Zero())
             .sum();
  return acc + out.sum();
}

template float exercise_core<float>(const float*) noexcept;
template double exercise_core<double>(const double*) noexcept;

}  // namespace bipose_target
