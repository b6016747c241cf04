#include "bipose/train/reproduce.hpp"

#include <Eigen/Cholesky>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "bipose/core/linalg.hpp"
#include "bipose/core/mixture.hpp"

namespace bipose::train {

namespace {
Eigen::MatrixXd spd_inverse(const Eigen::MatrixXd& S, const char* what) {
  Eigen::LLT<Eigen::MatrixXd> llt(S);
  if (llt.info() != Eigen::Success) throw std::runtime_error(std::string(what) + ": covariance is not positive definite");
  return llt.solve(Eigen::MatrixXd::Identity(S.rows(), S.cols()));
}

// prod_j N(mu_j, Lambda_j^-1) -> (mu, S), from the precisions.
void product_prec(const std::vector<Eigen::VectorXd>& mus, const std::vector<Eigen::MatrixXd>& prec, Eigen::VectorXd& mu,
                  Eigen::MatrixXd& S) {
  const Eigen::Index n = mus[0].size();
  Eigen::MatrixXd lam = Eigen::MatrixXd::Zero(n, n);
  Eigen::VectorXd eta = Eigen::VectorXd::Zero(n);
  for (std::size_t j = 0; j < mus.size(); ++j) {
    lam += prec[j];
    eta += prec[j] * mus[j];
  }
  S = spd_inverse(lam, "product of Gaussians");
  mu = S * eta;
}

// prod_j N(mu_j, S_j) -> (mu, S).
void product(const std::vector<Eigen::VectorXd>& mus, const std::vector<Eigen::MatrixXd>& sig, Eigen::VectorXd& mu,
             Eigen::MatrixXd& S) {
  std::vector<Eigen::MatrixXd> prec(sig.size());
  for (std::size_t j = 0; j < sig.size(); ++j) prec[j] = spd_inverse(sig[j], "product of Gaussians");
  product_prec(mus, prec, mu, S);
}

bool is_orthogonal(const Eigen::MatrixXd& A) {
  return (A.transpose() * A - Eigen::MatrixXd::Identity(A.rows(), A.cols())).cwiseAbs().maxCoeff() < 1e-12;
}

// The hemisphere rule (bipose::opposite_hemisphere): frame j's transformed
// Gaussian (mean m, covariance or precision C, variables offset by `shift`
// from the D-space block starts) is negated on each quaternion block that lies
// opposite to frame 0's mean m0: m_b -> -m_b, C -> F C F (F = -1 on the block).
void align_frame_blocks(const std::vector<int>& quat_blocks, int shift, const Eigen::VectorXd& m0,
                        Eigen::VectorXd& m, Eigen::MatrixXd& C) {
  for (int s : quat_blocks) {
    const Eigen::Index o = s - shift;
    if (o < 0 || o + 4 > m.size()) continue;
    if (!bipose::opposite_hemisphere(m.data() + o, m0.data() + o)) continue;
    m.segment(o, 4) = -m.segment(o, 4);
    C.middleRows(o, 4) = -C.middleRows(o, 4);
    C.middleCols(o, 4) = -C.middleCols(o, 4);
  }
}

void normalise_blocks(Eigen::VectorXd& out, const std::vector<int>& quat_blocks) {
  for (int s : quat_blocks) {
    const Eigen::Index o = s - 1;
    if (o < 0 || o + 4 > out.size()) continue;
    const double n = out.segment(o, 4).norm();
    if (n > 0.0) out.segment(o, 4) /= n;
  }
}
}  // namespace

bipose::ReproductionOrder parse_order(const std::string& s) {
  bipose::ReproductionOrder o{};
  if (!bipose::order_from_name(s.c_str(), o))
    throw std::runtime_error("--order must be product-then-gmr or gmr-then-product, got '" + s + "'");
  return o;
}

void product_of_frames(const TPGMM& model, const std::vector<TaskFrame>& frames, std::vector<Eigen::VectorXd>& mu,
                       std::vector<Eigen::MatrixXd>& sigma, const std::vector<int>& quat_blocks) {
  if (static_cast<int>(frames.size()) != model.P) throw std::runtime_error("reproduce: wrong number of task frames");
  mu.resize(std::size_t(model.K));
  sigma.resize(std::size_t(model.K));
  std::vector<Eigen::VectorXd> mj(std::size_t(model.P));
  std::vector<Eigen::MatrixXd> lj(std::size_t(model.P));
  std::vector<bool> orth(std::size_t(model.P));
  for (int j = 0; j < model.P; ++j) orth[std::size_t(j)] = is_orthogonal(frames[std::size_t(j)].A);
  for (int k = 0; k < model.K; ++k) {
    for (int j = 0; j < model.P; ++j) {
      const TaskFrame& f = frames[std::size_t(j)];
      mj[std::size_t(j)] = f.A * model.m(j, k) + f.b;
      // Orthogonal A (every bimanual frame): (A S A^T)^-1 = A S^-1 A^T, as the runtime computes it.
      lj[std::size_t(j)] = orth[std::size_t(j)]
                               ? Eigen::MatrixXd(f.A * spd_inverse(model.s(j, k), "frame covariance") * f.A.transpose())
                               : spd_inverse(f.A * model.s(j, k) * f.A.transpose(), "transformed covariance");
      if (j > 0) align_frame_blocks(quat_blocks, 0, mj[0], mj[std::size_t(j)], lj[std::size_t(j)]);
    }
    product_prec(mj, lj, mu[std::size_t(k)], sigma[std::size_t(k)]);
  }
}

namespace {
// The conditional of one joint Gaussian on its first variable at t: mean and
// covariance of the others, and log N(t | mu_0, Sigma_00). False when
// Sigma_00 is not positive.
bool condition_on_input(const Eigen::VectorXd& mu, const Eigen::MatrixXd& sigma, double t, Eigen::VectorXd& mu_out,
                        Eigen::MatrixXd& sigma_out, double& log_input_density) {
  const Eigen::Index O = mu.size() - 1;
  const double stt = sigma(0, 0);
  if (!(stt > 0.0)) return false;
  const double dt = t - mu(0);
  mu_out = mu.tail(O) + sigma.col(0).tail(O) * (dt / stt);
  sigma_out = sigma.bottomRightCorner(O, O) - sigma.col(0).tail(O) * sigma.row(0).tail(O) / stt;
  log_input_density = -0.5 * (bipose::la::kLog2Pi<double> + std::log(stt) + dt * dt / stt);
  return true;
}
}  // namespace

Reproduction gmr(const std::vector<double>& priors, const std::vector<Eigen::VectorXd>& mu,
                 const std::vector<Eigen::MatrixXd>& sigma, double input, double reg) {
  const int K = static_cast<int>(priors.size());
  if (K <= 0) throw std::runtime_error("GMR: a state has a non-positive input variance");
  const Eigen::Index O = mu[0].size() - 1;
  std::vector<double> w(static_cast<std::size_t>(K));
  Eigen::VectorXd mk;
  Eigen::MatrixXd sk;
  for (int k = 0; k < K; ++k) {
    double lin = 0.0;
    if (!condition_on_input(mu[std::size_t(k)], sigma[std::size_t(k)], input, mk, sk, lin))
      throw std::runtime_error("GMR: a state has a non-positive input variance");
    w[std::size_t(k)] = std::log(priors[std::size_t(k)]) + lin;
  }
  // The host keeps every weight (no floor).
  bipose::normalise_log_weights(K, w.data(), bipose::kNoLogWeightFloor<double>);
  // Mean and covariance by the law of total covariance, plus reg I.
  Reproduction r;
  r.mu = Eigen::VectorXd::Zero(O);
  r.sigma = Eigen::MatrixXd::Zero(O, O);
  for (int k = 0; k < K; ++k) {
    double lin = 0.0;
    condition_on_input(mu[std::size_t(k)], sigma[std::size_t(k)], input, mk, sk, lin);
    r.mu.noalias() += w[std::size_t(k)] * mk;
    r.sigma.noalias() += w[std::size_t(k)] * (sk + mk * mk.transpose());
  }
  r.sigma.noalias() -= r.mu * r.mu.transpose();
  r.sigma += reg * Eigen::MatrixXd::Identity(O, O);
  return r;
}

bipose::InputRange<double> trained_range(const TPGMM& model) {
  return bipose::trained_input_range<double>(
      model.K, [&model](int k) { return model.priors[std::size_t(k)]; },
      [&model](int k) { return model.m(0, k)[0]; }, [&model](int k) { return model.s(0, k)(0, 0); });
}

Reproduction reproduce(const TPGMM& model, double input_in, const std::vector<TaskFrame>& frames, bipose::ReproductionOrder order,
                       const std::vector<int>& quat_blocks, TimeWeights weights, bool normalise) {
  if (static_cast<int>(frames.size()) != model.P) throw std::runtime_error("reproduce: wrong number of task frames");
  bool decoupled = true;
  for (const TaskFrame& f : frames) {
    decoupled = decoupled && f.A(0, 0) != 0.0;
    for (Eigen::Index c = 1; c < model.D; ++c) decoupled = decoupled && f.A(0, c) == 0.0 && f.A(c, 0) == 0.0;
  }
  // Clamped into the trained range as the runtime does (only an input the
  // frames leave apart has a world range).
  bool clamped = false;
  const double input = bipose::clamp_input(
      input_in,
      decoupled ? bipose::map_input_range(trained_range(model), frames[0].A(0, 0), frames[0].b[0])
                : bipose::InputRange<double>{},
      clamped);
  Reproduction r;
  if (order == bipose::ReproductionOrder::product_then_gmr) {
    std::vector<Eigen::VectorXd> mu;
    std::vector<Eigen::MatrixXd> sigma;
    product_of_frames(model, frames, mu, sigma, quat_blocks);
    if (weights == TimeWeights::input_marginal && decoupled) {
      // Keep each product's conditional of the outputs on the input, and give
      // it frame 0's marginal of the input (mapped by A_00, b_0).
      const Eigen::Index O = model.D - 1;
      const double a00 = frames[0].A(0, 0), b0 = frames[0].b[0];
      for (int k = 0; k < model.K; ++k) {
        Eigen::VectorXd& m = mu[std::size_t(k)];
        Eigen::MatrixXd& S = sigma[std::size_t(k)];
        const double m0 = a00 * model.m(0, k)[0] + b0, s0 = a00 * a00 * model.s(0, k)(0, 0);
        const Eigen::VectorXd g = S.col(0).tail(O) / S(0, 0);
        const Eigen::MatrixXd cond = S.bottomRightCorner(O, O) - g * S.row(0).tail(O);
        m.tail(O) += g * (m0 - m[0]);
        m[0] = m0;
        S.bottomRightCorner(O, O) = cond + s0 * g * g.transpose();
        S.col(0).tail(O) = s0 * g;
        S.row(0).tail(O) = s0 * g.transpose();
        S(0, 0) = s0;
      }
    }
    r = gmr(model.priors, mu, sigma, input, model.reg);
  } else {
    const Eigen::Index O = model.D - 1;
    std::vector<Eigen::VectorXd> mo(std::size_t(model.P));
    std::vector<Eigen::MatrixXd> so(std::size_t(model.P));
    std::vector<Eigen::VectorXd> mk(std::size_t(model.K));
    std::vector<Eigen::MatrixXd> sk(std::size_t(model.K));
    for (int j = 0; j < model.P; ++j) {
      const TaskFrame& f = frames[std::size_t(j)];
      for (Eigen::Index c = 1; c < model.D; ++c)
        if (f.A(0, c) != 0.0 || f.A(c, 0) != 0.0)
          throw std::runtime_error("gmr-then-product needs frames whose input row and column are decoupled (A0c = Ac0 = 0)");
      if (f.A(0, 0) == 0.0) throw std::runtime_error("gmr-then-product: frame with A00 = 0");
      const double local = (input - f.b[0]) / f.A(0, 0);
      for (int k = 0; k < model.K; ++k) {
        mk[std::size_t(k)] = model.m(j, k);
        sk[std::size_t(k)] = model.s(j, k);
      }
      const Reproduction g = gmr(model.priors, mk, sk, local, model.reg);
      const Eigen::MatrixXd Ao = f.A.bottomRightCorner(O, O);
      mo[std::size_t(j)] = Ao * g.mu + f.b.tail(O);
      so[std::size_t(j)] = Ao * g.sigma * Ao.transpose();
      if (j > 0) align_frame_blocks(quat_blocks, 1, mo[0], mo[std::size_t(j)], so[std::size_t(j)]);
    }
    product(mo, so, r.mu, r.sigma);
  }
  if (normalise) normalise_blocks(r.mu, quat_blocks);
  r.input_clamped = clamped;
  return r;
}

std::vector<TaskFrame> bimanual_frames(const bipose::ModelInfo& info, const bipose::Pose<double>& left_in,
                                       const bipose::Pose<double>& right_in, const bipose::Pose<double>& object_in) {
  using bipose::Quat;
  auto ref = [&](int q) { return Quat<double>(info.quat_ref[q][0], info.quat_ref[q][1], info.quat_ref[q][2], info.quat_ref[q][3]); };
  bipose::Pose<double> left = left_in, right = right_in, object = object_in;
  left.q = bipose::align_hemisphere(left.q, ref(0));
  right.q = bipose::align_hemisphere(right.q, ref(1));
  object.q = bipose::align_hemisphere(object.q, ref(2));
  std::vector<TaskFrame> frames;
  if (info.P < 1 || info.P > 2) throw std::runtime_error("bimanual model header: P must be 1 or 2");
  for (int j = 0; j < info.P; ++j) {
    bipose::Frame<double, bipose::bimanual::D> f;
    if (info.frame_kind[j] == bipose::FrameKind::partner)
      f = bipose::partner_frame(left, right);
    else if (info.frame_kind[j] == bipose::FrameKind::object)
      f = bipose::object_frame(object);
    else
      throw std::runtime_error("bimanual model with a generic frame kind");
    frames.push_back(TaskFrame{f.A, f.b});
  }
  return frames;
}

Reproduction reproduce_bimanual(const TPGMM& model, const bipose::ModelInfo& info, double t,
                                const bipose::Pose<double>& left, const bipose::Pose<double>& right,
                                const bipose::Pose<double>& object, bipose::ReproductionOrder order, TimeWeights weights) {
  if (model.D != bipose::bimanual::D) throw std::runtime_error("reproduce_bimanual: model is not bimanual (D != 15)");
  return reproduce(model, t, bimanual_frames(info, left, right, object), order,
                   {bipose::bimanual::kLeftQuat, bipose::bimanual::kRightQuat}, weights);
}

}  // namespace bipose::train
