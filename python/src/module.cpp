// The `bipose._bipose` extension (docs/python.md): models, the runtime's
// reproducers (double, float, fixed point) over numpy arrays, the schema and
// `bipose train` in process. Everything numeric is the C++ code the tools and
// the firmware run; this file only converts between numpy and those types.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <cstdint>
#include <cstdio>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "bipose/core/columns.hpp"
#include "bipose/core/order.hpp"
#include "bipose/core/status.hpp"
#include "bipose/runtime/fixed/reproducer_q.hpp"
#include "bipose/runtime/reproducer.hpp"
#include "bipose/train/files.hpp"
#include "bipose/train/model_io.hpp"
#include "bipose/train/relevance.hpp"
#include "bipose/train/reproduce.hpp"
#include "cli.hpp"
#include "schema_json.hpp"

namespace py = pybind11;
namespace tr = bipose::train;

namespace {

// Capacities: every model the trainer writes (K <= kHostKMax), bimanual (P <= 2).
constexpr int kK = tr::kHostKMax;
constexpr int kP = 2;
constexpr int kOut = bipose::columns::kAttractorCount - 1;  // attractor columns after t
constexpr int kAcc = bipose::columns::kAccelerationCount;
constexpr int kIn = bipose::columns::kDemoCount;
constexpr int kVel = 12;  // l_v, l_w, r_v, r_w: the measured rates, in kAcceleration's order

py::object json_loads(const std::string& s) { return py::module_::import("json").attr("loads")(s); }

struct PyModel {
  std::string name;
  std::vector<std::uint8_t> bytes;
  tr::HostModel m;

  static PyModel parse(const std::string& name, std::vector<std::uint8_t> b) {
    PyModel r;
    r.name = name;
    r.m = tr::parse_model(name, b);  // the one validity rule every tool applies
    r.bytes = std::move(b);
    if (r.m.float_status != bipose::Status::ok) tr::warn_float(stderr, "bipose", name, r.m);
    return r;
  }
};

bipose::ReproductionOrder order_of(const std::string& s) {
  std::string n = s;
  for (char& c : n)
    if (c == '_') c = '-';
  return tr::parse_order(n);
}

// One reproducer of a chosen precision; the batch and the single tick share tick_row.
class PyReproducer {
 public:
  PyReproducer(const PyModel& model, const std::string& precision, const py::object& order_arg) {
    if (precision == "double")
      d_ = std::make_unique<bipose::Reproducer<double, kK, kP>>();
    else if (precision == "float")
      f_ = std::make_unique<bipose::Reproducer<float, kK, kP>>();
    else if (precision == "fixed")
      q_ = std::make_unique<bipose::fx::ReproducerQ<kK, kP>>();
    else
      throw py::value_error("precision must be double, float or fixed, got '" + precision + "'");
    precision_ = precision;
    // The runtime's default order for each precision (fixed point has only gmr-then-product).
    order_ = order_arg.is_none() ? (q_ ? bipose::ReproductionOrder::gmr_then_product
                                       : bipose::ReproductionOrder::product_then_gmr)
                                 : order_of(order_arg.cast<std::string>());
    bipose::Status st;
    if (d_) st = d_->load(model.bytes.data(), model.bytes.size(), order_);
    else if (f_) st = f_->load(model.bytes.data(), model.bytes.size(), order_);
    else st = q_->load<double>(model.bytes.data(), model.bytes.size(), order_);
    if (st != bipose::Status::ok)
      throw std::runtime_error(model.name + ": the " + precision + " runtime refuses the model (" +
                               bipose::status_name(st) + "; capacities K <= " + std::to_string(kK) + ", P <= " +
                               std::to_string(kP) + ", bimanual; " + bipose::order_name(order_) + ")");
  }

  void reset() {
    if (d_) d_->reset();
    if (f_) f_->reset();
    if (q_) q_->reset();
  }

  // row: kIn values in kDemo order; vel: kVel values or null; out: kOut attractors, kAcc accelerations.
  bipose::Status tick_row(const double* row, const double* vel, double* att, double* acc) noexcept {
    if (d_) return tick_as(*d_, row, vel, att, acc);
    if (f_) return tick_as<float>(*f_, row, vel, att, acc);
    return tick_as<double>(*q_, row, vel, att, acc);
  }

  std::string precision() const { return precision_; }
  std::string order() const { return bipose::order_name(order_); }

 private:
  template <class S = double, class R>
  static bipose::Status tick_as(R& rt, const double* row, const double* vel, double* att, double* acc) noexcept {
    bipose::TickInput<S> in;
    in.t = S(row[0]);
    bipose::ArmMeasurement<S>* arm[2] = {&in.left, &in.right};
    for (int a = 0; a < 2; ++a) {
      const double* p = row + 1 + 7 * a;
      for (int i = 0; i < 3; ++i) arm[a]->p[i] = S(p[i]);
      for (int i = 0; i < 4; ++i) arm[a]->q[i] = S(p[3 + i]);
      for (int i = 0; i < 3; ++i) {
        arm[a]->v[i] = vel ? S(vel[6 * a + i]) : S(0);
        arm[a]->w[i] = vel ? S(vel[6 * a + 3 + i]) : S(0);
      }
    }
    for (int i = 0; i < 3; ++i) in.object.p[i] = S(row[15 + i]);
    for (int i = 0; i < 4; ++i) in.object.q[i] = S(row[18 + i]);
    bipose::TickOutput<S> out;
    const bipose::Status st = rt.tick(in, out);
    const bipose::ArmOutput<S>* o[2] = {&out.left, &out.right};
    for (int a = 0; a < 2; ++a) {
      for (int i = 0; i < 3; ++i) att[7 * a + i] = double(o[a]->attractor_p[i]);
      for (int i = 0; i < 4; ++i) att[7 * a + 3 + i] = double(o[a]->attractor_q[i]);
      for (int i = 0; i < 3; ++i) acc[6 * a + i] = double(o[a]->acc_lin[i]);
      for (int i = 0; i < 3; ++i) acc[6 * a + 3 + i] = double(o[a]->acc_ang[i]);
    }
    return st;
  }

  std::string precision_;
  bipose::ReproductionOrder order_ = bipose::ReproductionOrder::product_then_gmr;
  std::unique_ptr<bipose::Reproducer<double, kK, kP>> d_;
  std::unique_ptr<bipose::Reproducer<float, kK, kP>> f_;
  std::unique_ptr<bipose::fx::ReproducerQ<kK, kP>> q_;
};

using InArray = py::array_t<double, py::array::c_style | py::array::forcecast>;

void need_shape(const InArray& a, py::ssize_t cols, const char* what) {
  if (a.ndim() != 2 || a.shape(1) != cols)
    throw py::value_error(std::string(what) + ": expected an array of shape (N, " + std::to_string(cols) + ")");
}

// Whole trace: rows of the demonstration columns (core/columns.hpp kDemo), optional measured rates.
py::tuple reproduce(PyReproducer& r, const InArray& poses, const py::object& velocities) {
  need_shape(poses, kIn, "poses");
  const py::ssize_t n = poses.shape(0);
  InArray vel;
  if (!velocities.is_none()) {
    vel = velocities.cast<InArray>();
    need_shape(vel, kVel, "velocities");
    if (vel.shape(0) != n) throw py::value_error("velocities: need as many rows as poses");
  }
  py::array_t<double> att({n, py::ssize_t(kOut)}), acc({n, py::ssize_t(kAcc)});
  py::array_t<std::uint8_t> status(n);
  const double* in = poses.data();
  const double* v = velocities.is_none() ? nullptr : vel.data();
  double* pa = att.mutable_data();
  double* pc = acc.mutable_data();
  std::uint8_t* ps = status.mutable_data();
  {
    py::gil_scoped_release nogil;
    r.reset();  // a batch is one new reproduction
    for (py::ssize_t i = 0; i < n; ++i)
      ps[i] = std::uint8_t(r.tick_row(in + i * kIn, v ? v + i * kVel : nullptr, pa + i * kOut, pc + i * kAcc));
  }
  return py::make_tuple(att, acc, status);
}

py::tuple tick(PyReproducer& r, double t, const InArray& left, const InArray& right, const InArray& object) {
  double row[kIn], vel[kVel] = {};
  row[0] = t;
  const InArray* arms[2] = {&left, &right};
  bool rates = false;
  for (int a = 0; a < 2; ++a) {
    const py::ssize_t len = arms[a]->size();
    if (len != 7 && len != 13)
      throw py::value_error(std::string(a ? "right" : "left") + ": 7 values (p, q) or 13 (p, q, v, w)");
    const double* p = arms[a]->data();
    for (int i = 0; i < 7; ++i) row[1 + 7 * a + i] = p[i];
    if (len == 13) {
      rates = true;
      for (int i = 0; i < 6; ++i) vel[6 * a + i] = p[7 + i];
    }
  }
  if (object.size() != 7) throw py::value_error("object: 7 values (p, q)");
  for (int i = 0; i < 7; ++i) row[15 + i] = object.data()[i];
  py::array_t<double> att(kOut), acc(kAcc);
  const bipose::Status st = r.tick_row(row, rates ? vel : nullptr, att.mutable_data(), acc.mutable_data());
  return py::make_tuple(bipose::status_name(st), att, acc);
}

// `bipose train ARGS` in process (tools/cmd_train.cpp, compiled into the module):
// the CLI's options, defaults, refusals and messages.
int run_subcommand(const std::string& name, const std::vector<std::string>& args) {
  for (const auto& s : bipose::cli::subcommands()) {
    if (name != s.name) continue;
    // The message the command line prints (tools/main.cpp): "bipose NAME: reason".
    const std::string who = "bipose " + name + ": ";
    try {
      return s.run(args);
    } catch (const bipose::cli::UsageError& e) {
      throw bipose::cli::UsageError(who + e.what());
    } catch (const std::exception& e) {
      throw std::runtime_error(who + e.what());
    }
  }
  throw std::runtime_error("bipose: unknown subcommand '" + name + "'");
}

}  // namespace

PYBIND11_MODULE(_bipose, m) {
  m.doc() = "bipose: TP-GMM bimanual poses; the C++ runtime over numpy arrays (docs/python.md)";
  static py::exception<std::runtime_error> error(m, "Error", PyExc_RuntimeError);
  static py::exception<bipose::cli::UsageError> usage(m, "UsageError", error.ptr());
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const py::builtin_exception&) {
      throw;  // ValueError and the like: pybind11's own translation
    } catch (const bipose::cli::UsageError& e) {
      usage(e.what());
    } catch (const std::runtime_error& e) {
      error(e.what());
    }
  });

  m.def("schema_json", &bipose::cli::schema_json, "the text `bipose schema --json` prints");
  m.def("status_name", [](int s) {
    if (s < 0 || s >= bipose::kStatusCount) throw py::value_error("no status " + std::to_string(s));
    return std::string(bipose::status_name(bipose::Status(s)));
  });
  m.def("_run", &run_subcommand, py::arg("subcommand"), py::arg("args"),
        "runs a subcommand compiled into the module (train) with command-line arguments; returns its exit code");

  py::class_<PyModel>(m, "Model")
      .def_static("load",
                  [](const std::string& path) { return PyModel::parse(path, tr::read_model_bytes(path)); },
                  py::arg("path"), "reads and validates a model file (the reader every tool applies)")
      .def_static("from_bytes",
                  [](const py::bytes& b, const std::string& name) {
                    const std::string s = b;
                    return PyModel::parse(name, std::vector<std::uint8_t>(s.begin(), s.end()));
                  },
                  py::arg("data"), py::arg("name") = "(bytes)")
      .def("bytes", [](const PyModel& pm) {
        return py::bytes(reinterpret_cast<const char*>(pm.bytes.data()), pm.bytes.size());
      })
      .def("save", [](const PyModel& pm, const std::string& path) { tr::write_file_atomic(path, pm.bytes); },
           py::arg("path"), "atomic write (temporary file, then rename), as every tool writes")
      .def("info", [](const PyModel& pm) { return json_loads(tr::model_json(pm.m)); },
           "the dictionary `bipose inspect MODEL --json` prints")
      .def("frame_relevance",
           [](const PyModel& pm, double step) {
             const tr::ProfileTimes times = tr::profile_times(pm.m.gmm, step);
             return json_loads(tr::relevance_json(tr::frame_relevance(pm.m.gmm, pm.m.info, times.t)));
           },
           py::arg("step") = tr::kDefaultProfileStep,
           "what `bipose inspect MODEL --frame-relevance json --step STEP` prints")
      .def_property_readonly("name", [](const PyModel& pm) { return pm.name; })
      .def_property_readonly("D", [](const PyModel& pm) { return pm.m.gmm.D; })
      .def_property_readonly("K", [](const PyModel& pm) { return pm.m.gmm.K; })
      .def_property_readonly("P", [](const PyModel& pm) { return pm.m.gmm.P; })
      .def("__repr__", [](const PyModel& pm) {
        return "<bipose.Model " + pm.name + " D=" + std::to_string(pm.m.gmm.D) + " K=" + std::to_string(pm.m.gmm.K) +
               " P=" + std::to_string(pm.m.gmm.P) + ">";
      });

  py::class_<PyReproducer>(m, "Reproducer")
      .def(py::init<const PyModel&, const std::string&, const py::object&>(), py::arg("model"),
           py::arg("precision") = "double", py::arg("order") = py::none())
      .def("reset", &PyReproducer::reset, "a new reproduction: time restarts")
      .def("tick", &tick, py::arg("t"), py::arg("left"), py::arg("right"), py::arg("object"),
           "one control tick: (status name, attractors[14], accelerations[12])")
      .def("reproduce", &reproduce, py::arg("poses"), py::arg("velocities") = py::none(),
           "a whole trace from a reset: (attractors[N, 14], accelerations[N, 12], status codes[N])")
      .def_property_readonly("precision", &PyReproducer::precision)
      .def_property_readonly("order", &PyReproducer::order);
}
