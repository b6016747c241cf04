// Compiled only in the Cortex-M cross build: instantiates the core math in
// float (and double) under -fno-exceptions -fno-rtti, proving core/ is
// freestanding. Nothing here runs; the runtime's images do (port/cortex_m).
#include "bipose/core/attractor.hpp"
#include "bipose/core/frames.hpp"
#include "bipose/core/linalg.hpp"
#include "bipose/core/mixture.hpp"
#include "bipose/core/model_file.hpp"

namespace bipose_target {

template <typename S>
S exercise_core(const S* in) noexcept {
  using namespace bipose;
  const Quat<S> a = Quat<S>(in[0], in[1], in[2], in[3]).normalized();
  const Quat<S> b = qexp<S>(Vec3<S>(in[4], in[5], in[6]));
  S acc = qlog(qmul(a, qconj(b))).sum() + quat_angle(a, b) + slerp(a, b, in[7]).sum();
  acc += rotation_to_quat(quat_to_rotation(a)).sum();
  Pose<S> L, R, O;
  L.q = a;
  R.q = b;
  Frame<S, bimanual::D> f[2];
  bimanual_task_frames(2, L, R, O, f);
  // The product of the two frames' precisions A A^T, factored, solved and
  // conditioned on the input (la::), and the mixture weights.
  constexpr int n = bimanual::D;
  S lam[la::packed_size(n)], eta[n], inv_diag[n], u[n - 1], v[n - 1], schur = S(0);
  for (int r = 0; r < n; ++r) {
    eta[r] = in[r % 9];
    for (int c = 0; c <= r; ++c)
      lam[la::pidx(r, c)] = (f[0].A.row(r).dot(f[0].A.row(c)) + f[1].A.row(r).dot(f[1].A.row(c)));
  }
  S cond[la::packed_size(n)];
  for (int e = 0; e < la::packed_size(n); ++e) cond[e] = lam[e];
  la::condition_on_first<n - 1>(cond, eta, n - 1, inv_diag, u, v, schur, static_cast<S*>(nullptr));
  la::cholesky<n>(lam, n, inv_diag);
  la::solve<n>(lam, inv_diag, n, eta);
  S w[2] = {in[8], in[7]};
  normalise_log_weights(2, w);
  const InputRange<S> range = trained_input_range<S>(
      2, [&w](int k) { return w[k]; }, [&eta](int k) { return eta[k]; }, [&](int) { return schur; });
  bool clamped = false;
  acc += clamp_input(in[8], range, clamped) + la::log_det(lam, n);
  const ArmGains<S> g = paper_gains_left<S>();
  acc += orientation_command(g, orientation_attractor(g, a, Vec3<S>::Ones(), Vec3<S>::Zero()), b, Vec3<S>::Zero()).sum();
  acc += position_command(g, position_attractor(g, Vec3<S>::Ones(), Vec3<S>::Ones(), Vec3<S>::Ones()), Vec3<S>::Zero(),
                          Vec3<S>::Zero())
             .sum();
  return acc + eta[1] + v[0];
}

template float exercise_core<float>(const float*) noexcept;
template double exercise_core<double>(const double*) noexcept;

}  // namespace bipose_target
