#include "runtime_runs.hpp"

#include "bipose/runtime/fixed/reproducer_q.hpp"
#include "bipose/runtime/generic.hpp"
#include "bipose/runtime/reproducer.hpp"

namespace train_test {

namespace {
constexpr int kK = 16, kP = 2, kD = 8;

template <class S, class Rep>
RuntimeRun bimanual_ticks(Rep& rep, const std::vector<PoseStep>& steps) {
  RuntimeRun r;
  r.load = bipose::Status::ok;
  for (const PoseStep& s : steps) {
    bipose::TickInput<S> in;
    in.t = S(s.t);
    in.left.p = s.left.p.cast<S>();
    in.left.q = s.left.q.cast<S>();
    in.right.p = s.right.p.cast<S>();
    in.right.q = s.right.q.cast<S>();
    in.object.p = s.object.p.cast<S>();
    in.object.q = s.object.q.cast<S>();
    bipose::TickOutput<S> out;
    r.status.push_back(rep.tick(in, out));
    r.q[0].push_back(out.left.attractor_q.template cast<double>());
    r.q[1].push_back(out.right.attractor_q.template cast<double>());
    r.p[0].push_back(out.left.attractor_p.template cast<double>());
    r.p[1].push_back(out.right.attractor_p.template cast<double>());
  }
  return r;
}

template <class S>
RuntimeRun bimanual_float(const std::vector<std::uint8_t>& model, bipose::ReproductionOrder order,
                          const std::vector<PoseStep>& steps) {
  auto rep = std::make_unique<bipose::Reproducer<S, kK, kP>>();
  RuntimeRun r;
  r.load = rep->load(model.data(), model.size(), order);
  return r.load == bipose::Status::ok ? bimanual_ticks<S>(*rep, steps) : r;
}

template <class S>
RuntimeRun generic_float(const std::vector<std::uint8_t>& model, bipose::ReproductionOrder order,
                         const std::vector<double>& input, const std::vector<bipose::TaskFrame<double>>& frames,
                         int quat_start) {
  auto m = std::make_unique<bipose::Model<S, kD, kK, kP>>();
  auto ws = std::make_unique<bipose::GenericWorkspace<S, kD, kK, kP>>();
  RuntimeRun r;
  r.load = m->load(model.data(), model.size(), order);
  if (r.load != bipose::Status::ok) return r;
  if (frames.size() > std::size_t(kP)) {
    r.load = bipose::Status::bad_argument;
    return r;
  }
  bipose::TaskFrame<S, kD> f[kP];
  for (std::size_t j = 0; j < frames.size(); ++j) {
    f[j].A = frames[j].A.cast<S>();
    f[j].b = frames[j].b.cast<S>();
  }
  for (const double t : input) {
    S out[kD];
    r.status.push_back(bipose::evaluate(*m, *ws, f, S(t), out));
    const int o = quat_start - 1;
    r.q[0].push_back(bipose::Quat<double>(double(out[o]), double(out[o + 1]), double(out[o + 2]), double(out[o + 3])));
  }
  return r;
}
}  // namespace

const char* precision_name(Precision p) {
  return p == Precision::f64 ? "double" : p == Precision::f32 ? "float" : "fixed";
}

RuntimeRun run_bimanual_runtime(const std::vector<std::uint8_t>& model, bipose::ReproductionOrder order,
                                Precision precision, const std::vector<PoseStep>& steps) {
  if (precision == Precision::f64) return bimanual_float<double>(model, order, steps);
  if (precision == Precision::f32) return bimanual_float<float>(model, order, steps);
  auto rep = std::make_unique<bipose::fx::ReproducerQ<kK, kP>>();
  RuntimeRun r;
  r.load = rep->load<double>(model.data(), model.size(), order);
  return r.load == bipose::Status::ok ? bimanual_ticks<double>(*rep, steps) : r;
}

RuntimeRun run_generic_runtime(const std::vector<std::uint8_t>& model, bipose::ReproductionOrder order,
                               Precision precision, const std::vector<double>& input,
                               const std::vector<bipose::TaskFrame<double>>& frames, int quat_start) {
  if (precision == Precision::f32) return generic_float<float>(model, order, input, frames, quat_start);
  if (precision == Precision::fixed) {
    RuntimeRun r;
    r.load = bipose::Status::unsupported_order;  // no fixed-point generic runtime
    return r;
  }
  return generic_float<double>(model, order, input, frames, quat_start);
}

}  // namespace train_test
