// Evaluation of a loaded Model at one input: the caller-owned Workspace, the
// bimanual fast path (block-orthogonal frames, frame 2 cached), and the
// generic path (any D <= D_MAX, any invertible A, A^-1 cached per frame).
#pragma once

#include <Eigen/LU>
#include <cstddef>
#include <cstdint>

#include "bipose/core/frames.hpp"
#include "bipose/runtime/bimanual_kernels.hpp"
#include "bipose/runtime/covariance.hpp"
#include "bipose/runtime/linalg.hpp"
#include "bipose/runtime/model.hpp"
#include "bipose/runtime/types.hpp"

namespace bipose {

/// Caller-owned mutable state of a reproduction: the static-frame cache, the
/// per-component products, scratch, and the fault history of tick(). One
/// Workspace per concurrent reproduction; reset() starts a new one.
template <class S, int D_MAX, int K_MAX, int P_MAX>
struct Workspace {
  static constexpr int kPacked = rt::packed_size(D_MAX);
  static constexpr std::size_t uD = std::size_t(D_MAX), uK = std::size_t(K_MAX), uP = std::size_t(P_MAX),
                               uPacked = std::size_t(kPacked);
  // Summed transformed precision / information vector of the cached frames.
  S static_lam[uK][uPacked];
  S static_eta[uK][uD];
  bool static_valid = false;
  Pose<S> static_object;  // bimanual key of the cache
  Quat<S> static_q[uK][2];  // the object frame's predictions of the two quaternion blocks (hemisphere rule)
  // Per-component product (product_then_gmr), conditioned on t in precision
  // form: y_k(t) = comp_a - comp_g t (= Lambda_yy^-1 (eta_y - Lambda_yt t)),
  // marginal of t: mean comp_mut, 1/Sigma_tt = comp_inv_s0, and
  // log(pi_k) - 1/2 log(2 pi Sigma_tt) = comp_lw0. (comp_a doubles as the
  // per-component GMR means of gmr_then_product.)
  S comp_a[uK][uD];
  S comp_g[uK][uD];
  S comp_mut[uK];
  S comp_lw0[uK];
  S comp_inv_s0[uK];
  bool comp_valid = false;
  S logw[uK];
  // Scratch (kept here so the stack stays small on a microcontroller).
  S M[uD * uD], T[uD * uD], X[uD * uD];
  S inv_diag[uD], x[uD], y[uD], m[uD], eta[uD];
  // Fault state of tick().
  bool have_hold = false;
  Vec3<S> hold_p[2];
  Quat<S> hold_q[2];
  bool have_t = false;
  S last_t = S(0);
  bool have_object = false;
  Pose<S> last_object;
  int settle = 0x7FFFFFFF;
  std::uint32_t ticks = 0;

  /// Forgets caches and fault history (a new reproduction, or a new model).
  void reset() noexcept {
    static_valid = false;
    comp_valid = false;
    have_hold = false;
    have_t = false;
    have_object = false;
    settle = 0x7FFFFFFF;
    ticks = 0;
  }
};

/// Workspace of the generic path: adds the per-frame cache of A, b, A^-1.
template <class S, int D_MAX, int K_MAX, int P_MAX>
struct GenericWorkspace : Workspace<S, D_MAX, K_MAX, P_MAX> {
  static constexpr std::size_t uP = std::size_t(P_MAX);
  MatN<S, D_MAX> A[uP], Ainv[uP];
  VecN<S, D_MAX> b[uP];
  bool frame_valid[uP] = {};
  void reset() noexcept {
    Workspace<S, D_MAX, K_MAX, P_MAX>::reset();
    for (int j = 0; j < P_MAX; ++j) frame_valid[j] = false;
  }
};

namespace rt {

/// Blocks of a bimanual A (frames.hpp): R, E of the pose used for the left-arm
/// variables (a) and of the one used for the right-arm variables (b), and b.
template <class S>
struct BimanualFrameBlocks {
  Mat3<S> Ra, Rb;
  Mat4<S> Ea, Eb;
  Vec3<S> pa, pb;
  void set(const Pose<S>& for_left, const Pose<S>& for_right) noexcept {
    Ra = quat_to_rotation(for_left.q);
    Ea = qmatrix(for_left.q);
    Rb = quat_to_rotation(for_right.q);
    Eb = qmatrix(for_right.q);
    pa = for_left.p;
    pb = for_right.p;
  }
  /// The frame with its left (bit 0) and/or right (bit 1) quaternion block
  /// negated (the hemisphere rule: E(-q) = -E(q), R(-q) = R(q)).
  void negate_quaternion_blocks(int flips) noexcept {
    if (flips & 1) Ea = -Ea;
    if (flips & 2) Eb = -Eb;
  }
  BlockRotations<S> rotations() const noexcept { return make_block_rotations(Ra.data(), Ea.data(), Rb.data(), Eb.data()); }
};

/// E mu of both arms' quaternion blocks for frame blocks f and a frame-local
/// mean mu (D = 15, time first): the frame's prediction of the quaternions.
template <class S>
inline void transformed_quaternion_means(const BimanualFrameBlocks<S>& f, const S* mu, Quat<S>* out) noexcept {
  out[0] = f.Ea * Eigen::Map<const Quat<S>>(mu + bimanual::kLeftQuat);
  out[1] = f.Eb * Eigen::Map<const Quat<S>>(mu + bimanual::kRightQuat);
}

/// The hemisphere rule (opposite_hemisphere) between two frames' predictions
/// of the two quaternion blocks (a[0], a[1] against b[0], b[1], each a
/// contiguous 4-vector): bit 0 set if the left blocks lie in opposite
/// hemispheres, bit 1 for the right. Symmetric in a and b.
template <class S>
inline int hemisphere_flips(const S* a_left, const S* a_right, const S* b_left, const S* b_right) noexcept {
  return (opposite_hemisphere(a_left, b_left) ? 1 : 0) | (opposite_hemisphere(a_right, b_right) ? 2 : 0);
}

/// Hemisphere rule of the generic path: for each of the model's quaternion
/// blocks (start s in D-space, s - shift in the vectors here) where frame j's
/// transformed mean tm lies opposite to frame 0's m0, the frame's precision
/// contribution Lt becomes F Lt F and its information vector F e (F = -1 on
/// the block): the product of the frame's Gaussian with the block negated.
template <class S, int D_MAX, int K_MAX, int P_MAX, class Mat, class Vec>
inline void align_frame_quaternion_blocks(const Model<S, D_MAX, K_MAX, P_MAX>& m, int shift, const S* m0, const S* tm,
                                          Mat& Lt, Vec& e) noexcept {
  for (int q = 0; q < m.Q; ++q) {
    const int o = m.quat_start[q] - shift;
    if (m.quat_start[q] == 0 || o < 0 || o + 4 > e.size()) continue;
    if (!opposite_hemisphere(tm + o, m0 + o)) continue;
    for (int c = 0; c < 4; ++c) e[o + c] = -e[o + c];
    Lt.middleRows(o, 4) = -Lt.middleRows(o, 4);
    Lt.middleCols(o, 4) = -Lt.middleCols(o, 4);
  }
}

/// Negates the left (bit 0) / right (bit 1) quaternion block of a 14-output vector.
template <class S>
inline void negate_quaternion_outputs(int flips, S* out) noexcept {
  for (int c = 0; c < 4; ++c) {
    if (flips & 1) out[bimanual::kLeftQuat - 1 + c] = -out[bimanual::kLeftQuat - 1 + c];
    if (flips & 2) out[bimanual::kRightQuat - 1 + c] = -out[bimanual::kRightQuat - 1 + c];
  }
}

/// M += A L A^T on the UPPER block triangle of the column-major 14 x 14 M,
/// for the block-diagonal orthogonal A = blkdiag(Ra, Ea, Rb, Eb) (the output
/// part of a bimanual frame; gmr_then_product). L is the full symmetric
/// frame-local covariance. Only blocks (i <= j) are formed:
/// sum_{i<=j} n_i n_j (n_i + n_j) multiply-adds (882, vs 2 N^3 dense).
template <class S>
inline void block_congruence_upper_acc(const BimanualFrameBlocks<S>& f, const S* Lp, S* Mp) noexcept {
  constexpr int N = 14;
  using MatNN = Eigen::Matrix<S, N, N>;
  Eigen::Map<const MatNN> L(Lp);
  Eigen::Map<MatNN> M(Mp);
  constexpr int o1 = 0, o2 = 3, o3 = 7, o4 = 10;
  const Mat3<S>&Ra = f.Ra, &Rb = f.Rb;
  const Mat4<S>&Ea = f.Ea, &Eb = f.Eb;
  M.template block<3, 3>(o1, o1).noalias() += Ra * (L.template block<3, 3>(o1, o1) * Ra.transpose());
  M.template block<3, 4>(o1, o2).noalias() += Ra * (L.template block<3, 4>(o1, o2) * Ea.transpose());
  M.template block<3, 3>(o1, o3).noalias() += Ra * (L.template block<3, 3>(o1, o3) * Rb.transpose());
  M.template block<3, 4>(o1, o4).noalias() += Ra * (L.template block<3, 4>(o1, o4) * Eb.transpose());
  M.template block<4, 4>(o2, o2).noalias() += Ea * (L.template block<4, 4>(o2, o2) * Ea.transpose());
  M.template block<4, 3>(o2, o3).noalias() += Ea * (L.template block<4, 3>(o2, o3) * Rb.transpose());
  M.template block<4, 4>(o2, o4).noalias() += Ea * (L.template block<4, 4>(o2, o4) * Eb.transpose());
  M.template block<3, 3>(o3, o3).noalias() += Rb * (L.template block<3, 3>(o3, o3) * Rb.transpose());
  M.template block<3, 4>(o3, o4).noalias() += Rb * (L.template block<3, 4>(o3, o4) * Eb.transpose());
  M.template block<4, 4>(o4, o4).noalias() += Eb * (L.template block<4, 4>(o4, o4) * Eb.transpose());
}

/// out = A v + b for the same block-diagonal A and b = [.., pa, 0, pb, 0].
template <int N, int O, class S>
inline void block_affine(const BimanualFrameBlocks<S>& f, const S* v, S* out) noexcept {
  using VecNN = Eigen::Matrix<S, N, 1>;
  Eigen::Map<const VecNN> vv(v);
  Eigen::Map<VecNN> o(out);
  if (O == 1) o[0] = vv[0];
  o.template segment<3>(O).noalias() = f.Ra * vv.template segment<3>(O) + f.pa;
  o.template segment<4>(O + 3).noalias() = f.Ea * vv.template segment<4>(O + 3);
  o.template segment<3>(O + 7).noalias() = f.Rb * vv.template segment<3>(O + 7) + f.pb;
  o.template segment<4>(O + 10).noalias() = f.Eb * vv.template segment<4>(O + 10);
}

/// Normalises the model's quaternion blocks of a GMR output (D-1 entries).
/// False if any output is non-finite or a block's norm is zero or overflows
/// (the caller then reports numerical_failure instead of a bogus "ok").
template <class S, int D_MAX, int K_MAX, int P_MAX>
inline bool normalise_quaternion_blocks(const Model<S, D_MAX, K_MAX, P_MAX>& m, S* out) noexcept {
  for (int i = 0; i < m.D - 1; ++i)
    if (!std::isfinite(out[i])) return false;
  for (int q = 0; q < m.Q; ++q) {
    if (m.quat_start[q] == 0) continue;
    S* b = out + (m.quat_start[q] - 1);
    const S n = std::sqrt(b[0] * b[0] + b[1] * b[1] + b[2] * b[2] + b[3] * b[3]);
    if (!(n > S(0)) || !std::isfinite(n)) return false;
    for (int c = 0; c < 4; ++c) b[c] /= n;
  }
  return true;
}

/// q or -q, whichever lies in ref's hemisphere; on the boundary (q . ref == 0)
/// the sign making the first non-zero component positive, so that q and -q
/// always give the same result.
template <class S>
inline Quat<S> align_to_reference(const Quat<S>& q, const Quat<S>& ref) noexcept {
  const S d = q.dot(ref);
  if (d < S(0)) return -q;
  if (d > S(0)) return q;
  for (int c = 0; c < 4; ++c) {
    if (q[c] < S(0)) return -q;
    if (q[c] > S(0)) return q;
  }
  return q;
}

/// Normalised mixture weights from ws.logw (log-sum-exp).
template <class S>
inline void normalise_weights(int K, S* logw) noexcept {
  S mx = logw[0];
  for (int k = 1; k < K; ++k) mx = logw[k] > mx ? logw[k] : mx;
  S sum = S(0);
  for (int k = 0; k < K; ++k) {
    logw[k] = std::exp(logw[k] - mx);
    sum += logw[k];
  }
  const S inv = S(1) / sum;
  for (int k = 0; k < K; ++k) logw[k] *= inv;
}

/// Generic path (any n): conditions component k's product on t, in precision
/// form, from the joint precision (upper triangle of the column-major n x n
/// ws.M, time first; the bimanual path uses bimanual_kernels.hpp) and
/// information vector ws.eta: Cholesky of Lambda_yy only (n-1), then
///   u = L^-1 Lambda_yt, v = L^-1 eta_y, 1/Sigma_tt = Lambda_tt - u.u,
///   mu_t = Sigma_tt (eta_t - u.v), y(t) = L^-T v - (L^-T u) t.
template <class S, int D_MAX, int K_MAX, int P_MAX>
inline bool finish_component(const Model<S, D_MAX, K_MAX, P_MAX>& m, Workspace<S, D_MAX, K_MAX, P_MAX>& ws, int k,
                             int n) noexcept {
  constexpr int NO = 0;  // run-time size
  const int o = n - 1;
  S* Lyy = ws.M + 1 + n;  // element (1, 1); row-major view a[i*n + j] = M(1+j, 1+i): the upper triangle
  if (!cholesky_inplace<NO>(Lyy, o, n, ws.inv_diag)) return false;
  S* u = ws.comp_g[k];
  S* v = ws.comp_a[k];
  for (int i = 0; i < o; ++i) {
    u[i] = ws.M[(1 + i) * n];  // M(0, 1+i)
    v[i] = ws.eta[1 + i];
  }
  cholesky_forward<NO>(Lyy, ws.inv_diag, o, n, u);
  cholesky_forward<NO>(Lyy, ws.inv_diag, o, n, v);
  S uu = S(0), uv = S(0);
  for (int i = 0; i < o; ++i) {
    uu += u[i] * u[i];
    uv += u[i] * v[i];
  }
  const S schur = ws.M[0] - uu;
  if (!(schur > S(0))) return false;
  cholesky_backward<NO>(Lyy, ws.inv_diag, o, n, u);
  cholesky_backward<NO>(Lyy, ws.inv_diag, o, n, v);
  ws.comp_inv_s0[k] = schur;
  ws.comp_mut[k] = (ws.eta[0] - uv) / schur;
  ws.comp_lw0[k] = m.log_prior[k] - S(0.5) * (kLog2Pi<S> - std::log(schur));
  return true;
}

/// GMR on t over the per-component products in ws (product_then_gmr); out[D-1].
/// time_slope: component means are a_k - g_k t (cached); else comp_a is y_k(t).
template <class S, int D_MAX, int K_MAX, int P_MAX>
inline void gmr_from_components(const Model<S, D_MAX, K_MAX, P_MAX>& m, Workspace<S, D_MAX, K_MAX, P_MAX>& ws,
                                S t, S* out, bool time_slope = true) noexcept {
  const int K = m.K, O = m.D - 1;
  for (int k = 0; k < K; ++k) {
    const S dt = t - ws.comp_mut[k];
    ws.logw[k] = ws.comp_lw0[k] - S(0.5) * dt * dt * ws.comp_inv_s0[k];
  }
  normalise_weights(K, ws.logw);
  for (int i = 0; i < O; ++i) out[i] = S(0);
  for (int k = 0; k < K; ++k) {
    const S w = ws.logw[k], wt = w * t;
    const S* a = ws.comp_a[k];
    const S* g = ws.comp_g[k];
    if (time_slope) {
      for (int i = 0; i < O; ++i) out[i] += w * a[i] - wt * g[i];
    } else {  // comp_a already holds y_k(t)
      for (int i = 0; i < O; ++i) out[i] += w * a[i];
    }
  }
}

/// GMR on t inside frame j (gmr_then_product): mean into ws.m, covariance
/// (+ reg I) into ws.X (full (D-1) x (D-1)), both frame-local.
template <int NC, class S, int D_MAX, int K_MAX, int P_MAX>
inline void gmr_in_frame(const Model<S, D_MAX, K_MAX, P_MAX>& m, Workspace<S, D_MAX, K_MAX, P_MAX>& ws, int j,
                         S t) noexcept {
  const int K = m.K;
  const int O = NC > 0 ? NC : m.D - 1;
  for (int k = 0; k < K; ++k) {
    const S dt = t - m.mu[j][k][0];
    ws.logw[k] = m.lw0[j][k] - S(0.5) * dt * dt * m.inv_stt[j][k];
  }
  normalise_weights(K, ws.logw);
  // Component means (ws.comp_a as scratch) and the mixture mean.
  for (int i = 0; i < O; ++i) ws.m[i] = S(0);
  for (int k = 0; k < K; ++k) {
    const S dt = t - m.mu[j][k][0];
    S* mk = ws.comp_a[k];
    for (int i = 0; i < O; ++i) {
      mk[i] = m.mu[j][k][i + 1] + m.gain_t[j][k][i] * dt;
      ws.m[i] += ws.logw[k] * mk[i];
    }
  }
  // Law of total covariance, centred: sum_k w_k (C_k + (m_k - m)(m_k - m)^T) + reg I.
  for (int i = 0; i < O * O; ++i) ws.X[i] = S(0);
  for (int k = 0; k < K; ++k) {
    const S w = ws.logw[k];
    const S* C = m.mat[j][k];
    S* d = ws.y;
    for (int i = 0; i < O; ++i) d[i] = ws.comp_a[k][i] - ws.m[i];
    int p = 0;
    for (int r = 0; r < O; ++r) {
      S* xr = ws.X + r * O;
      const S wdr = w * d[r];
      for (int c = r; c < O; ++c) xr[c] += w * C[p++] + wdr * d[c];
    }
  }
  for (int r = 0; r < O; ++r) {
    ws.X[r * O + r] += m.reg;
    for (int c = r + 1; c < O; ++c) ws.X[c * O + r] = ws.X[r * O + c];
  }
}

}  // namespace rt

/// Open-loop regression of a bimanual model for measured poses (hemisphere
/// alignment to the model references included): out[14] = [x^L, e^L, x^R, e^R]
/// of the attractors, quaternions unit. Frame 2 (object) is cached in ws until
/// the object pose changes (exact comparison). Returns numerical_failure if a
/// product is not SPD in working precision (out untouched), bad_schema for a
/// non-bimanual model, no_model if none is loaded. A t outside the model's
/// trained range (Model::input_range) is regressed at the nearest end of the
/// range and returns time_clamped, with valid outputs (docs/runtime.md). With
/// cov (opt-in) it also computes the attractors' covariance (covariance.hpp);
/// cov->valid says whether it did.
template <class S, int D_MAX, int K_MAX, int P_MAX>
inline Status regress_bimanual(const Model<S, D_MAX, K_MAX, P_MAX>& m, Workspace<S, D_MAX, K_MAX, P_MAX>& ws,
                               S t_in, const Pose<S>& left_in, const Pose<S>& right_in, const Pose<S>& object_in,
                               S* out, CovarianceWorkspace<S, K_MAX>* cov = nullptr) noexcept {
  static_assert(D_MAX >= bimanual::D, "bimanual models need D_MAX >= 15");
  constexpr int N = bimanual::D, O = N - 1;
  if (cov != nullptr) cov->valid = false;
  if (!m.loaded()) return Status::no_model;
  if (m.info.schema != Schema::bimanual) return Status::bad_schema;
  bool clamped = false;
  const S t = clamp_input(t_in, m.input_range, clamped);
  // Hemisphere alignment to the model's references (left block, right block, object).
  Pose<S> left = left_in, right = right_in, object = object_in;
  left.q = rt::align_to_reference(left.q, m.quat_ref[0]);
  right.q = rt::align_to_reference(right.q, m.quat_ref[1]);
  object.q = rt::align_to_reference(object.q, m.quat_ref[2]);
  rt::BimanualFrameBlocks<S> partner, obj;
  partner.set(right, left);  // left-arm variables seen from the right end-effector, and vice versa
  obj.set(object, object);
  const int K = m.K, P = m.P;
  bool has_partner = false;
  for (int j = 0; j < P; ++j) has_partner = has_partner || m.kind[j] == FrameKind::partner;

  if (m.order == ReproductionOrder::product_then_gmr) {
    // Packed lower storage throughout (bimanual_kernels.hpp): the cached
    // object-frame sum, the per-component product in ws.M, its factor.
    constexpr int kP = rt::packed_size(N);
    // Hemisphere rule (docs/runtime.md "Hemispheres"): per component, the
    // partner frame's quaternion blocks are negated where its prediction lies
    // opposite to the object frame's; the object frame's predictions are
    // cached with its sum. When the partner is frame 0 (the reference), the
    // rule negates the object frame instead: the same product with the
    // component's output quaternion negated.
    int jp = -1, jo = -1;
    for (int j = 0; j < P; ++j) {
      if (m.kind[j] == FrameKind::partner && jp < 0) jp = j;
      if (m.kind[j] == FrameKind::object && jo < 0) jo = j;
    }
    const bool same_object = ws.static_valid && ws.static_object.p == object.p && ws.static_object.q == object.q;
    if (!same_object) {
      const rt::BlockRotations<S> obj_b = obj.rotations();
      for (int k = 0; k < K; ++k) {
        for (int i = 0; i < kP; ++i) ws.static_lam[k][i] = S(0);
        for (int i = 0; i < N; ++i) ws.static_eta[k][i] = S(0);
        for (int j = 0; j < P; ++j) {
          if (m.kind[j] != FrameKind::object) continue;
          rt::packed_block_congruence_acc(obj_b, m.mat[j][k], ws.static_lam[k], ws.static_lam[k]);
          rt::packed_block_information_acc(obj_b, obj.pa, obj.pb, m.lam_mu[j][k], m.mat[j][k], ws.static_eta[k]);
        }
        if (jo >= 0) rt::transformed_quaternion_means(obj, m.mu[jo][k], ws.static_q[k]);
      }
      ws.static_valid = true;
      ws.static_object = object;
      ws.comp_valid = false;
    }
    // The covariance needs every component's factor: with cov the cached
    // components (no partner frame) are rebuilt.
    if (has_partner || !ws.comp_valid || cov != nullptr) {
      // With a partner frame every component changes every tick: condition it
      // and evaluate its mean at this t at once (one back substitution).
      // Without one, the products are cached as y_k(t) = a_k - g_k t.
      ws.comp_valid = false;
      rt::ConditionedComponent<S> cc;
      // The partner frame as the current component needs it (flips: the
      // negated quaternion blocks); rebuilt only when the flips change.
      rt::BimanualFrameBlocks<S> pf = partner;
      rt::BlockRotations<S> partner_b = pf.rotations();
      int cur_flips = 0;
      for (int k = 0; k < K; ++k) {
        int flips = 0;
        if (has_partner && jo >= 0) {
          Quat<S> qp[2];
          rt::transformed_quaternion_means(partner, m.mu[jp][k], qp);
          flips = rt::hemisphere_flips(qp[0].data(), qp[1].data(), ws.static_q[k][0].data(), ws.static_q[k][1].data());
        }
        if (flips != cur_flips) {
          pf = partner;
          pf.negate_quaternion_blocks(flips);
          partner_b = pf.rotations();
          cur_flips = flips;
        }
        // ws.M = cached object-frame sum + each partner frame's A L A^T: the
        // first congruence reads the cache directly (no copy), later ones add.
        const S* base = ws.static_lam[k];
        for (int i = 0; i < N; ++i) ws.eta[i] = ws.static_eta[k][i];
        for (int j = 0; j < P; ++j) {
          if (m.kind[j] != FrameKind::partner) continue;
          rt::packed_block_congruence_acc(partner_b, m.mat[j][k], base, ws.M);
          rt::packed_block_information_acc(partner_b, pf.pa, pf.pb, m.lam_mu[j][k], m.mat[j][k], ws.eta);
          base = ws.M;
        }
        if (base != ws.M)
          for (int i = 0; i < kP; ++i) ws.M[i] = base[i];
        if (!rt::packed_condition_on_time(ws.M, ws.eta, cc)) return Status::numerical_failure;
        if (cov != nullptr) rt::conditional_covariance_blocks(ws.M, cc.inv_diag, cov->Z, cov->comp[k]);
        // Time weights (docs/runtime.md): t is observed, so the weight of
        // component k is its marginal of t (frame 0's; the frames of a
        // bimanual model share t), not the product's, which would also weigh
        // how well the frames' outputs agree.
        ws.comp_inv_s0[k] = m.inv_stt[0][k];
        ws.comp_mut[k] = m.mu[0][k][0];
        ws.comp_lw0[k] = m.lw0[0][k];
        S* a = ws.comp_a[k];
        if (has_partner) {
          for (int i = 0; i < O; ++i) a[i] = cc.v[i] - cc.u[i] * t;
          rt::packed_back_substitute(ws.M, cc, a);
          if (jp == 0) rt::negate_quaternion_outputs(flips, a);
        } else {
          S* g = ws.comp_g[k];
          for (int i = 0; i < O; ++i) {
            a[i] = cc.v[i];
            g[i] = cc.u[i];
          }
          rt::packed_back_substitute(ws.M, cc, a);
          rt::packed_back_substitute(ws.M, cc, g);
        }
      }
      ws.comp_valid = !has_partner;
    }
    rt::gmr_from_components(m, ws, t, ws.x, /*time_slope=*/!has_partner);
    if (cov != nullptr)
      rt::mixture_covariance_blocks(K, ws.logw, ws.comp_a[0], std::size_t(D_MAX), ws.comp_g[0], !has_partner, t, ws.x,
                                    m.reg, *cov);
  } else {
    // Bimanual P <= 2: the product in covariance form, no inverse at all:
    //   P = 1: mu = A m + b;  P = 2: mu = mu_0 + S_0 (S_0 + S_1)^-1 (mu_1 - mu_0),
    // S_j = A_j Sigma_j A_j^T (upper block triangle), one Cholesky per tick.
    // Hemisphere rule (docs/runtime.md "Hemispheres"): frame 1's output
    // quaternion blocks are negated where they lie opposite to frame 0's.
    rt::BimanualFrameBlocks<S> flipped;
    for (int j = 0; j < P; ++j) {
      const rt::BimanualFrameBlocks<S>* f = m.kind[j] == FrameKind::partner ? &partner : &obj;
      rt::gmr_in_frame<O>(m, ws, j, t);
      S* Sj = j == 0 ? ws.T : ws.M;
      S* mw = j == 0 ? ws.x : ws.eta;
      rt::block_affine<O, 0>(*f, ws.m, mw);
      constexpr int qL = bimanual::kLeftQuat - 1, qR = bimanual::kRightQuat - 1;
      const int flips = j == 0 ? 0 : rt::hemisphere_flips(mw + qL, mw + qR, ws.x + qL, ws.x + qR);
      if (flips != 0) {
        flipped = *f;
        flipped.negate_quaternion_blocks(flips);
        f = &flipped;
        rt::negate_quaternion_outputs(flips, mw);
      }
      for (int i = 0; i < O * O; ++i) Sj[i] = S(0);
      rt::block_congruence_upper_acc(*f, ws.X, Sj);
    }
    if (P == 2) {
      for (int c = 0; c < O; ++c)
        for (int r = 0; r <= c; ++r) ws.M[r + c * O] += ws.T[r + c * O];
      if (!rt::cholesky_inplace<O>(ws.M, O, O, ws.inv_diag)) return Status::numerical_failure;
      for (int i = 0; i < O; ++i) ws.y[i] = ws.eta[i] - ws.x[i];
      rt::cholesky_solve<O>(ws.M, ws.inv_diag, O, O, ws.y);
      for (int r = 0; r < O; ++r) {  // x += S_0 y, S_0 from its upper triangle
        S acc = S(0);
        for (int c = 0; c < O; ++c) acc += (r <= c ? ws.T[r + c * O] : ws.T[c + r * O]) * ws.y[c];
        ws.x[r] += acc;
      }
    }
    if (cov != nullptr) rt::product_covariance_blocks(ws.T, P == 2 ? ws.M : nullptr, ws.inv_diag, *cov);
  }
  if (cov != nullptr && !rt::project_rotation_covariance(ws.x, *cov)) return Status::numerical_failure;
  if (!rt::normalise_quaternion_blocks(m, ws.x)) return Status::numerical_failure;
  for (int i = 0; i < O; ++i) out[i] = ws.x[i];
  if (cov != nullptr) cov->valid = true;
  return clamped ? Status::time_clamped : Status::ok;
}

/// Generic evaluation: the GMR mean (D-1 outputs, quaternion blocks
/// normalised) of a model for task frames (A_j, b_j), j < P, at input t.
/// A may be any invertible matrix; A^-1 is computed only when a frame changes
/// (exact comparison with the cached copy). product_then_gmr transforms each
/// component with A (precision A^-T Lambda A^-1); gmr_then_product regresses in
/// each frame on the frame-local input (t - b_0) / A_00 and transforms the
/// outputs with A[1:,1:], b[1:] (pbdlib-matlab v1.0; needs A_0c = A_c0 = 0).
/// Returns bad_argument for a singular or mis-sized A, numerical_failure when a
/// product is not SPD in working precision. With frames that leave the input
/// apart, an input outside the trained range (Model::input_range mapped by
/// frame 0's input row, t = A_00 t' + b_0) is evaluated at the nearest end of
/// it and returns time_clamped (docs/runtime.md).
template <class S, int D_MAX, int K_MAX, int P_MAX>
inline Status evaluate(const Model<S, D_MAX, K_MAX, P_MAX>& m, GenericWorkspace<S, D_MAX, K_MAX, P_MAX>& ws,
                       const TaskFrame<S, D_MAX>* frames, S t_in, S* out) noexcept {
  if (!m.loaded()) return Status::no_model;
  if (frames == nullptr || out == nullptr) return Status::bad_argument;
  const int D = m.D, K = m.K, P = m.P, O = D - 1;
  const bool gmr_first = m.order == ReproductionOrder::gmr_then_product;
  bool changed = false;
  for (int j = 0; j < P; ++j) {
    const TaskFrame<S, D_MAX>& f = frames[j];
    if (f.A.rows() != D || f.A.cols() != D || f.b.size() != D) return Status::bad_argument;
    if (!f.A.allFinite() || !f.b.allFinite()) return Status::non_finite_input;
    if (ws.frame_valid[j] && ws.A[j] == f.A && ws.b[j] == f.b) continue;
    ws.frame_valid[j] = false;
    changed = true;
    ws.A[j] = f.A;
    ws.b[j] = f.b;
    if (gmr_first) {
      // The input row and column must be decoupled from the outputs.
      for (int c = 1; c < D; ++c)
        if (f.A(0, c) != S(0) || f.A(c, 0) != S(0)) return Status::bad_argument;
      if (!(f.A(0, 0) != S(0))) return Status::bad_argument;
      Eigen::FullPivLU<MatN<S, D_MAX>> lu(f.A.bottomRightCorner(O, O));
      if (!lu.isInvertible()) return Status::bad_argument;
      ws.Ainv[j] = lu.inverse();
    } else {
      Eigen::FullPivLU<MatN<S, D_MAX>> lu(f.A);
      if (!lu.isInvertible()) return Status::bad_argument;
      ws.Ainv[j] = lu.inverse();
    }
    ws.frame_valid[j] = true;
  }
  using Map = Eigen::Map<Eigen::Matrix<S, Eigen::Dynamic, Eigen::Dynamic>>;
  // Time weights (docs/runtime.md): when every frame leaves the input apart
  // (A_0c = A_c0 = 0), the input is observed and each component's weight is
  // its marginal of the input in frame 0; otherwise the product's marginal.
  bool input_decoupled = true;
  for (int j = 0; j < P && input_decoupled; ++j) {
    input_decoupled = ws.A[j](0, 0) != S(0);
    for (int c = 1; c < D && input_decoupled; ++c) input_decoupled = ws.A[j](0, c) == S(0) && ws.A[j](c, 0) == S(0);
  }
  // The trained range in world units needs the same condition (a coupled
  // input has no range of its own): otherwise nothing is clamped.
  bool clamped = false;
  const S t = clamp_input(
      t_in, input_decoupled ? map_input_range(m.input_range, ws.A[0](0, 0), ws.b[0][0]) : InputRange<S>{}, clamped);
  if (!gmr_first) {
    if (changed || !ws.comp_valid) {
      ws.comp_valid = false;
      MatN<S, D_MAX> Lam(D, D), acc(D, D);
      VecN<S, D_MAX> eta(D), lm(D), mloc(D), tm(D), m0(D);
      for (int k = 0; k < K; ++k) {
        acc.setZero(D, D);
        eta.setZero(D);
        for (int j = 0; j < P; ++j) {
          rt::unpack_lower(m.mat[j][k], D, D, Lam.data());
          for (int i = 0; i < D; ++i) lm[i] = m.lam_mu[j][k][i];
          // Lambda' = A^-T Lambda A^-1; eta' = A^-T Lambda mu + Lambda' b.
          // Coefficient-based (lazy) products: no GEMM blocking buffers, no heap.
          const MatN<S, D_MAX> tmp = ws.Ainv[j].transpose().lazyProduct(Lam);
          MatN<S, D_MAX> Lt = tmp.lazyProduct(ws.Ainv[j]);
          VecN<S, D_MAX> ej = ws.Ainv[j].transpose().lazyProduct(lm);
          ej += Lt.lazyProduct(ws.b[j]);
          // Hemisphere rule on the transformed means A mu + b of the quaternion blocks.
          if (m.Q > 0) {
            for (int i = 0; i < D; ++i) mloc[i] = m.mu[j][k][i];
            VecN<S, D_MAX>& out_j = j == 0 ? m0 : tm;
            out_j = ws.A[j].lazyProduct(mloc);
            out_j += ws.b[j];
            if (j > 0) rt::align_frame_quaternion_blocks(m, 0, m0.data(), tm.data(), Lt, ej);
          }
          acc += Lt;
          eta += ej;
        }
        Map(ws.M, D, D) = S(0.5) * (acc + acc.transpose());
        for (int i = 0; i < D; ++i) ws.eta[i] = eta[i];
        if (!rt::finish_component(m, ws, k, D)) return Status::numerical_failure;
        if (input_decoupled) {  // time weights: frame 0's marginal of the input, in world units
          const S a00 = ws.A[0](0, 0);
          ws.comp_mut[k] = a00 * m.mu[0][k][0] + ws.b[0][0];
          ws.comp_inv_s0[k] = m.inv_stt[0][k] / (a00 * a00);
          ws.comp_lw0[k] = m.lw0[0][k] - std::log(std::fabs(a00));
        }
      }
      ws.comp_valid = true;
    }
    rt::gmr_from_components(m, ws, t, out);
  } else {
    MatN<S, D_MAX> acc = MatN<S, D_MAX>::Zero(O, O), Lam(O, O);
    VecN<S, D_MAX> eta = VecN<S, D_MAX>::Zero(O), mj(O), tm(O), m0(O);
    for (int j = 0; j < P; ++j) {
      rt::gmr_in_frame<0>(m, ws, j, (t - ws.b[j][0]) / ws.A[j](0, 0));  // frame-local input
      if (!rt::cholesky_inplace<0>(ws.X, O, O, ws.inv_diag)) return Status::numerical_failure;
      rt::cholesky_inverse<0>(ws.X, ws.inv_diag, O, O, Lam.data(), ws.y);
      for (int i = 0; i < O; ++i) mj[i] = ws.m[i];
      const MatN<S, D_MAX> tmp = ws.Ainv[j].transpose().lazyProduct(Lam);
      MatN<S, D_MAX> Lt = tmp.lazyProduct(ws.Ainv[j]);
      const VecN<S, D_MAX> lmj = Lam.lazyProduct(mj);
      const VecN<S, D_MAX> bo = ws.b[j].tail(O);
      VecN<S, D_MAX> ej = ws.Ainv[j].transpose().lazyProduct(lmj);
      ej += Lt.lazyProduct(bo);
      // Hemisphere rule on the transformed outputs A_o m + b_o of the quaternion blocks.
      if (m.Q > 0) {
        VecN<S, D_MAX>& out_j = j == 0 ? m0 : tm;
        out_j = ws.A[j].bottomRightCorner(O, O).lazyProduct(mj);
        out_j += bo;
        if (j > 0) rt::align_frame_quaternion_blocks(m, 1, m0.data(), tm.data(), Lt, ej);
      }
      acc += Lt;
      eta += ej;
    }
    Map(ws.M, O, O) = S(0.5) * (acc + acc.transpose());
    if (!rt::cholesky_inplace<0>(ws.M, O, O, ws.inv_diag)) return Status::numerical_failure;
    for (int i = 0; i < O; ++i) out[i] = eta[i];
    rt::cholesky_solve<0>(ws.M, ws.inv_diag, O, O, out);
  }
  if (!rt::normalise_quaternion_blocks(m, out)) return Status::numerical_failure;
  return clamped ? Status::time_clamped : Status::ok;
}

}  // namespace bipose
