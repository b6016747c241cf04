#include "bipose/testkit/reference.hpp"

#include <stdexcept>

#include "bipose/testkit/straightforward.hpp"

namespace bipose_test {

struct DenseReference::Impl {
  std::vector<std::uint8_t> bytes;
  DenseModel<double> model;
};

namespace {
Reference to_reference(DenseResult<double>&& r) {
  Reference out;
  out.x = std::move(r.x);
  out.raw = std::move(r.raw);
  out.cov = std::move(r.cov);
  out.clamped = r.clamped;
  return out;
}
}  // namespace

DenseReference::DenseReference(const std::vector<std::uint8_t>& bytes) : impl_(new Impl) {
  impl_->bytes = bytes;
  bipose::ModelView v;
  // The reader checks SPD in stack arrays sized by D's capacity: the format's
  // largest D; any K (the reference is dense on the heap).
  if (bipose::read_model<bipose::la::kMaxKernelN, 0xFFFF, bipose::kMaxFramesInFile>(impl_->bytes.data(), impl_->bytes.size(), v) !=
      bipose::Status::ok)
    throw std::runtime_error("dense reference: the model file does not read");
  impl_->model = dense_model<double>(v);
}

DenseReference::~DenseReference() = default;

Reference DenseReference::bimanual(bipose::ReproductionOrder order, double t, const bipose::Pose<double>& left,
                                   const bipose::Pose<double>& right, const bipose::Pose<double>& object,
                                   bool cov) const {
  std::vector<Eigen::MatrixXd> A;
  std::vector<Eigen::VectorXd> b;
  straightforward_frames<double>(impl_->model, left, right, object, A, b);
  return eval(order, A, b, t, cov);
}

Reference DenseReference::eval(bipose::ReproductionOrder order, const std::vector<Eigen::MatrixXd>& A,
                               const std::vector<Eigen::VectorXd>& b, double t, bool cov,
                               bool product_marginal) const {
  return to_reference(straightforward_full<double>(impl_->model, order == bipose::ReproductionOrder::gmr_then_product,
                                                   A, b, t, cov, product_marginal));
}

}  // namespace bipose_test
