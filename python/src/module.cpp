// The `bipose._bipose` extension (docs/python.md): models, the runtime's
// reproducers (double, float, fixed point) over numpy arrays, the schema and
// `bipose train` in process. Everything numeric is the C++ code the tools and
// the firmware run; this file only converts between numpy and those types.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <limits>
#include <memory>
#include <type_traits>
#include <stdexcept>
#include <string>
#include <vector>

#include <unistd.h>

#include "bipose/core/columns.hpp"
#include "bipose/core/order.hpp"
#include "bipose/core/status.hpp"
#include "bipose/runtime/covariance.hpp"
#include "bipose/runtime/fixed/reproducer_q.hpp"
#include "bipose/runtime/reproducer.hpp"
#include "bipose/train/csv.hpp"
#include "bipose/train/files.hpp"
#include "bipose/train/gain_profile.hpp"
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
constexpr int kCovArm = 9 + 16 + 9;  // one arm's covariance blocks: pos 3x3, quat 4x4, rot 3x3
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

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

  // row: kIn values in kDemo order; vel: kVel values or null; out: kOut attractors, kAcc accelerations;
  // cov: kCov values (the covariance blocks, cov_layout) or null.
  bipose::Status tick_row(const double* row, const double* vel, double* att, double* acc, double* cov) noexcept {
    if (d_) return tick_as<double>(*d_, row, vel, att, acc, cov, cd_.get());
    if (f_) return tick_as<float>(*f_, row, vel, att, acc, cov, cf_.get());
    return tick_as<double>(*q_, row, vel, att, acc, nullptr, static_cast<bipose::CovarianceWorkspace<double, kK>*>(nullptr));
  }

  bool has_covariance() const { return !q_; }
  // Allocated on first use: the workspace is K_MAX components of blocks.
  void want_covariance() {
    if (q_) throw py::value_error("the fixed-point runtime has no covariance output (precision double or float)");
    if (d_ && !cd_) cd_ = std::make_unique<bipose::CovarianceWorkspace<double, kK>>();
    if (f_ && !cf_) cf_ = std::make_unique<bipose::CovarianceWorkspace<float, kK>>();
  }

  // The runtime's tick alone over prepared inputs (the inputs converted before,
  // outputs kept as the runtime's type): the native rate a batch is compared with.
  // Returns the seconds of `repeats` runs of the whole trace, each from a reset.
  std::vector<double> native_seconds(const double* rows, const double* vel, py::ssize_t n, int repeats) {
    if (d_) return native_as<double>(*d_, rows, vel, n, repeats);
    if (f_) return native_as<float>(*f_, rows, vel, n, repeats);
    return native_as<double>(*q_, rows, vel, n, repeats);
  }

  std::string precision() const { return precision_; }
  std::string order() const { return bipose::order_name(order_); }

 private:
  template <class S>
  static void fill_input(const double* row, const double* vel, bipose::TickInput<S>& in) noexcept {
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
  }

  template <class S, class R, class CW>
  static bipose::Status tick_as(R& rt, const double* row, const double* vel, double* att, double* acc, double* cov,
                                CW* cw) noexcept {
    bipose::TickInput<S> in;
    fill_input(row, vel, in);
    bipose::TickOutput<S> out;
    bipose::Status st;
    if constexpr (std::is_same_v<R, bipose::fx::ReproducerQ<kK, kP>>) {
      st = rt.tick(in, out);
    } else {
      if (cov && cw) {
        st = rt.tick(in, out, *cw);
        write_covariance(*cw, cov);
      } else {
        st = rt.tick(in, out);
      }
    }
    const bipose::ArmOutput<S>* o[2] = {&out.left, &out.right};
    for (int a = 0; a < 2; ++a) {
      for (int i = 0; i < 3; ++i) att[7 * a + i] = double(o[a]->attractor_p[i]);
      for (int i = 0; i < 4; ++i) att[7 * a + 3 + i] = double(o[a]->attractor_q[i]);
      for (int i = 0; i < 3; ++i) acc[6 * a + i] = double(o[a]->acc_lin[i]);
      for (int i = 0; i < 3; ++i) acc[6 * a + 3 + i] = double(o[a]->acc_ang[i]);
    }
    return st;
  }

  // cov_layout: per arm (left, right) pos 3x3, quat 4x4, rot 3x3, row-major; NaN where not valid.
  template <class S>
  static void write_covariance(const bipose::CovarianceWorkspace<S, kK>& cw, double* cov) noexcept {
    for (int a = 0; a < 2; ++a) {
      double* c = cov + a * kCovArm;
      const auto& arm = cw.arm[a];
      for (int r = 0; r < 3; ++r)
        for (int k = 0; k < 3; ++k) c[r * 3 + k] = cw.valid ? double(arm.pos(r, k)) : kNaN;
      for (int r = 0; r < 4; ++r)
        for (int k = 0; k < 4; ++k) c[9 + r * 4 + k] = cw.valid ? double(arm.quat(r, k)) : kNaN;
      for (int r = 0; r < 3; ++r)
        for (int k = 0; k < 3; ++k) c[25 + r * 3 + k] = cw.valid ? double(arm.rot(r, k)) : kNaN;
    }
  }

  template <class S, class R>
  static std::vector<double> native_as(R& rt, const double* rows, const double* vel, py::ssize_t n, int repeats) {
    std::vector<bipose::TickInput<S>> in(static_cast<std::size_t>(n));
    std::vector<bipose::TickOutput<S>> out(static_cast<std::size_t>(n));
    for (py::ssize_t i = 0; i < n; ++i) fill_input(rows + i * kIn, vel ? vel + i * kVel : nullptr, in[std::size_t(i)]);
    std::vector<double> secs;
    for (int r = 0; r < repeats; ++r) {
      timespec t0{}, t1{};
      clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t0);  // CPU time: the machine is shared (time.thread_time)
      rt.reset();
      for (std::size_t i = 0; i < in.size(); ++i) rt.tick(in[i], out[i]);
      clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t1);
      secs.push_back(double(t1.tv_sec - t0.tv_sec) + double(t1.tv_nsec - t0.tv_nsec) * 1e-9);
    }
    return secs;
  }

  std::string precision_;
  bipose::ReproductionOrder order_ = bipose::ReproductionOrder::product_then_gmr;
  std::unique_ptr<bipose::Reproducer<double, kK, kP>> d_;
  std::unique_ptr<bipose::Reproducer<float, kK, kP>> f_;
  std::unique_ptr<bipose::fx::ReproducerQ<kK, kP>> q_;
  std::unique_ptr<bipose::CovarianceWorkspace<double, kK>> cd_;
  std::unique_ptr<bipose::CovarianceWorkspace<float, kK>> cf_;
};

using InArray = py::array_t<double, py::array::c_style | py::array::forcecast>;

void need_shape(const InArray& a, py::ssize_t cols, const char* what) {
  if (a.ndim() != 2 || a.shape(1) != cols)
    throw py::value_error(std::string(what) + ": expected an array of shape (N, " + std::to_string(cols) + ")");
}

bool is_float64(const Py_buffer& v) {
  const char* f = v.format ? v.format : "B";
  if (*f == '<' || *f == '=' || *f == '@') ++f;
  return v.itemsize == 8 && f[0] == 'd' && f[1] == '\0';
}

// A numpy array's data in place when it is C-contiguous, aligned, native float64 (and
// writable if asked): read from the array object's fields, no call into numpy (numpy's
// buffer export is several times slower). Null otherwise.
double* numpy_doubles(py::handle h, bool writable, py::ssize_t& size) {
  namespace d = py::detail;
  if (!py::array::check_(h)) return nullptr;
  const d::PyArray_Proxy* a = d::array_proxy(h.ptr());
  const d::PyArrayDescr_Proxy* t = d::array_descriptor_proxy(a->descr);
  const int need = d::npy_api::NPY_ARRAY_C_CONTIGUOUS_ | d::npy_api::NPY_ARRAY_ALIGNED_ |
                   (writable ? int(d::npy_api::NPY_ARRAY_WRITEABLE_) : 0);
  if (t->type_num != d::npy_api::NPY_DOUBLE_ || (a->flags & need) != need || t->byteorder == '>') return nullptr;
  size = 1;
  for (int i = 0; i < a->nd; ++i) size *= a->dimensions[i];
  return reinterpret_cast<double*>(a->data);
}

// A read-only run of doubles from any Python object: a float64 numpy array in place
// (numpy_doubles), another C-contiguous float64 buffer (array.array('d'), memoryview)
// in place through the buffer protocol; anything else (lists, other dtypes) converted once.
class Doubles {
 public:
  explicit Doubles(py::handle h) {
    if ((data_ = numpy_doubles(h, false, size_)) != nullptr) return;
    if (PyObject_GetBuffer(h.ptr(), &view_, PyBUF_C_CONTIGUOUS | PyBUF_FORMAT) == 0) {
      if (is_float64(view_)) {
        data_ = static_cast<const double*>(view_.buf);
        size_ = view_.len / 8;
        held_ = true;
        return;
      }
      PyBuffer_Release(&view_);
    } else {
      PyErr_Clear();
    }
    InArray a = py::reinterpret_borrow<py::object>(h).cast<InArray>();
    data_ = a.data();
    size_ = a.size();
    copy_ = std::move(a);
  }
  Doubles(const Doubles&) = delete;
  Doubles& operator=(const Doubles&) = delete;
  ~Doubles() {
    if (held_) PyBuffer_Release(&view_);
  }
  const double* data() const { return data_; }
  py::ssize_t size() const { return size_; }

 private:
  Py_buffer view_{};
  bool held_ = false;
  py::object copy_;  // not an InArray member: its default constructor allocates an array
  const double* data_ = nullptr;
  py::ssize_t size_ = 0;
};

// A caller's output array: C-contiguous, writable float64 of exactly `size` values.
class OutDoubles {
 public:
  OutDoubles(py::handle h, py::ssize_t size, const char* what) {
    py::ssize_t n = 0;
    if ((data_ = numpy_doubles(h, true, n)) != nullptr && n == size) return;
    if (PyObject_GetBuffer(h.ptr(), &view_, PyBUF_C_CONTIGUOUS | PyBUF_FORMAT | PyBUF_WRITABLE) != 0) {
      PyErr_Clear();
      throw py::value_error(std::string(what) + ": a writable C-contiguous float64 array of " + std::to_string(size) +
                            " values");
    }
    if (!is_float64(view_) || view_.len != size * 8) {
      PyBuffer_Release(&view_);
      throw py::value_error(std::string(what) + ": a writable C-contiguous float64 array of " + std::to_string(size) +
                            " values");
    }
    held_ = true;
    data_ = static_cast<double*>(view_.buf);
  }
  OutDoubles(const OutDoubles&) = delete;
  OutDoubles& operator=(const OutDoubles&) = delete;
  ~OutDoubles() {
    if (held_) PyBuffer_Release(&view_);
  }
  double* data() const { return data_; }

 private:
  Py_buffer view_{};
  bool held_ = false;
  double* data_ = nullptr;
};

// The status names as Python strings, made once: a tick returns one without allocating.
const py::str& status_str(bipose::Status st) {
  static const std::vector<py::str> names = [] {
    std::vector<py::str> v;
    for (int i = 0; i < bipose::kStatusCount; ++i) v.emplace_back(bipose::status_name(bipose::Status(i)));
    return v;
  }();
  return names[std::size_t(st)];
}

py::dict covariance_dict(py::array_t<double> cov) {
  // Views of one (..., 2, 34) array: pos (..., 2, 3, 3), quat (..., 2, 4, 4), rot (..., 2, 3, 3).
  py::dict d;
  const py::ssize_t lead = cov.ndim() - 2;
  std::vector<py::ssize_t> shape(cov.shape(), cov.shape() + cov.ndim());
  std::vector<py::ssize_t> strides(cov.strides(), cov.strides() + cov.ndim());
  const char* base = reinterpret_cast<const char*>(cov.data());
  auto view = [&](const char* key, py::ssize_t offset, py::ssize_t m) {
    std::vector<py::ssize_t> sh(shape.begin(), shape.begin() + lead + 1), st(strides.begin(), strides.begin() + lead + 1);
    sh.push_back(m);
    sh.push_back(m);
    st.push_back(m * 8);
    st.push_back(8);
    d[key] = py::array(py::dtype::of<double>(), sh, st, base + offset * 8, cov);
  };
  view("pos", 0, 3);
  view("quat", 9, 4);
  view("rot", 25, 3);
  return d;
}

// Whole trace: rows of the demonstration columns (core/columns.hpp kDemo), optional measured rates.
py::tuple reproduce(PyReproducer& r, const InArray& poses, const py::object& velocities, bool covariance) {
  need_shape(poses, kIn, "poses");
  const py::ssize_t n = poses.shape(0);
  InArray vel;
  if (!velocities.is_none()) {
    vel = velocities.cast<InArray>();
    need_shape(vel, kVel, "velocities");
    if (vel.shape(0) != n) throw py::value_error("velocities: need as many rows as poses");
  }
  if (covariance) r.want_covariance();
  py::array_t<double> att({n, py::ssize_t(kOut)}), acc({n, py::ssize_t(kAcc)});
  py::array_t<double> cov(covariance ? std::vector<py::ssize_t>{n, 2, kCovArm} : std::vector<py::ssize_t>{0, 2, kCovArm});
  py::array_t<std::uint8_t> status(n);
  const double* in = poses.data();
  const double* v = velocities.is_none() ? nullptr : vel.data();
  double* pa = att.mutable_data();
  double* pc = acc.mutable_data();
  double* pv = covariance ? cov.mutable_data() : nullptr;
  std::uint8_t* ps = status.mutable_data();
  {
    py::gil_scoped_release nogil;
    r.reset();  // a batch is one new reproduction
    for (py::ssize_t i = 0; i < n; ++i)
      ps[i] = std::uint8_t(r.tick_row(in + i * kIn, v ? v + i * kVel : nullptr, pa + i * kOut, pc + i * kAcc,
                                      pv ? pv + i * 2 * kCovArm : nullptr));
  }
  if (covariance) return py::make_tuple(att, acc, status, covariance_dict(cov));
  return py::make_tuple(att, acc, status);
}

// One tick. No numpy call on the fast path (float64 buffers in, `out` arrays given):
// the arguments are read in place, the status string is cached, the outputs written
// into the caller's arrays. The GIL is kept: releasing it costs more than the tick.
py::tuple tick(PyReproducer& r, double t, py::handle left, py::handle right, py::handle object, py::handle out,
               bool covariance) {
  double row[kIn], vel[kVel] = {};
  row[0] = t;
  bool rates = false;
  {
    const Doubles l(left), rr(right), o(object);
    const Doubles* arms[2] = {&l, &rr};
    for (int a = 0; a < 2; ++a) {
      const py::ssize_t len = arms[a]->size();
      if (len != 7 && len != 13)
        throw py::value_error(std::string(a ? "right" : "left") + ": 7 values (p, q) or 13 (p, q, v, w)");
      const double* p = arms[a]->data();
      std::memcpy(row + 1 + 7 * a, p, 7 * sizeof(double));
      if (len == 13) {
        rates = true;
        std::memcpy(vel + 6 * a, p + 7, 6 * sizeof(double));
      }
    }
    if (o.size() != 7) throw py::value_error("object: 7 values (p, q)");
    std::memcpy(row + 15, o.data(), 7 * sizeof(double));
  }
  if (covariance) r.want_covariance();
  py::object att, acc, cov;
  double *pa, *pc, *pv = nullptr;
  if (out.is_none()) {
    py::array_t<double> a(kOut), c(kAcc);
    pa = a.mutable_data();
    pc = c.mutable_data();
    att = std::move(a);
    acc = std::move(c);
  } else {
    const py::tuple o = py::reinterpret_borrow<py::object>(out).cast<py::tuple>();
    if (o.size() != std::size_t(covariance ? 3 : 2))
      throw py::value_error(covariance ? "out: (attractors[14], accelerations[12], covariance[2, 34])"
                                       : "out: (attractors[14], accelerations[12])");
    const OutDoubles oa(o[0], kOut, "out[0]"), oc(o[1], kAcc, "out[1]");
    pa = oa.data();
    pc = oc.data();
    att = o[0];
    acc = o[1];
    if (covariance) {
      const OutDoubles ov(o[2], 2 * kCovArm, "out[2]");
      pv = ov.data();
      cov = o[2];
    }
  }
  if (covariance && !pv) {
    py::array_t<double> c({py::ssize_t(2), py::ssize_t(kCovArm)});
    pv = c.mutable_data();
    cov = std::move(c);
  }
  const bipose::Status st = r.tick_row(row, rates ? vel : nullptr, pa, pc, pv);
  if (covariance) return py::make_tuple(status_str(st), att, acc, cov);
  return py::make_tuple(status_str(st), att, acc);
}

// A subcommand of the bipose_commands OBJECT library (tools/CMakeLists.txt: cmd_train.cpp,
// cmd_train_poses.cpp, cmd_evaluate.cpp, cmd_regress.cpp, the same objects the tool links) run in
// process: the CLI's options, defaults, refusals and messages.
// With capture, what it writes to stdout (file descriptor 1) is returned instead.
class StdoutCapture {
 public:
  StdoutCapture() {
    std::fflush(stdout);
    file_ = std::tmpfile();
    saved_ = dup(1);
    if (!file_ || saved_ < 0 || dup2(fileno(file_), 1) < 0) {
      restore();
      throw std::runtime_error("bipose: cannot capture the standard output");
    }
  }
  StdoutCapture(const StdoutCapture&) = delete;
  StdoutCapture& operator=(const StdoutCapture&) = delete;
  ~StdoutCapture() { restore(); }
  std::string text() {
    std::fflush(stdout);
    std::string s;
    std::rewind(file_);
    char buf[4096];
    std::size_t n;
    while ((n = std::fread(buf, 1, sizeof buf, file_)) > 0) s.append(buf, n);
    return s;
  }

 private:
  void restore() {
    std::fflush(stdout);
    if (saved_ >= 0) {
      dup2(saved_, 1);
      close(saved_);
      saved_ = -1;
    }
    if (file_) {
      std::fclose(file_);
      file_ = nullptr;
    }
  }
  std::FILE* file_ = nullptr;
  int saved_ = -1;
};

py::object run_subcommand(const std::string& name, const std::vector<std::string>& args, bool capture) {
  for (const auto& s : bipose::cli::subcommands()) {
    if (name != s.name) continue;
    // The message the command line prints (tools/main.cpp): "bipose NAME: reason".
    const std::string who = "bipose " + name + ": ";
    try {
      if (!capture) return py::int_(s.run(args));
      StdoutCapture out;
      const int code = s.run(args);
      return py::make_tuple(code, out.text());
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
  m.def("read_csv",
        [](const std::string& path) {
          // The reader every tool applies (train/csv.hpp): a column whose every field is a
          // number within the input range is float64, any other (status names) text.
          const tr::CsvTable tab = tr::CsvTable::read(path);
          const py::ssize_t n = py::ssize_t(tab.rows());
          py::dict d;
          for (std::size_t c = 0; c < tab.header().size(); ++c) {
            const int col = int(c);
            if (tab.find(tab.header()[c]) != col) throw std::runtime_error(tab.where(0, col) + "duplicate column name");
            py::array_t<double> a(n);
            double* p = a.mutable_data();
            bool numbers = true;
            for (py::ssize_t i = 0; i < n && numbers; ++i) {
              try {
                p[i] = tab.number(std::size_t(i), col);
              } catch (const tr::InputError&) {
                numbers = false;
              }
            }
            if (numbers) {
              d[py::str(tab.header()[c])] = a;
            } else {
              py::list words;
              for (py::ssize_t i = 0; i < n; ++i) words.append(tab.field(std::size_t(i), col));
              d[py::str(tab.header()[c])] = py::module_::import("numpy").attr("array")(words, "str");
            }
          }
          return d;
        },
        py::arg("path"),
        "a CSV file by column (header order): float64 arrays, or numpy str arrays for word columns;\n"
        "read by the reader every tool applies (errors FILE:LINE:COL)");
  m.def("status_name", [](int s) {
    if (s < 0 || s >= bipose::kStatusCount) throw py::value_error("no status " + std::to_string(s));
    return std::string(bipose::status_name(bipose::Status(s)));
  });
  m.def("_run", &run_subcommand, py::arg("subcommand"), py::arg("args"), py::arg("capture") = false,
        "runs a subcommand linked into the module (train, train-poses, evaluate, regress) with command-line arguments;\n"
        "returns its exit code, or (exit code, its standard output) with capture");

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
      .def("gain_profile",
           [](const PyModel& pm, double step) {
             const tr::ProfileTimes times = tr::profile_times(pm.m.gmm, step);
             const tr::GainProfile g = tr::gain_profile(pm.bytes, pm.name, times);
             const py::ssize_t n = py::ssize_t(g.t.size());
             py::array_t<double> t(n), k({n, py::ssize_t(12)});
             std::copy(g.t.begin(), g.t.end(), t.mutable_data());
             for (py::ssize_t i = 0; i < n; ++i)
               std::copy(g.stiffness[std::size_t(i)].begin(), g.stiffness[std::size_t(i)].end(), k.mutable_data(i, 0));
             py::list names, source;
             for (int c = 0; c < 12; ++c) names.append(bipose::columns::kStiffness[c]);
             for (const auto s : g.source) source.append(bipose::gain_source_name(s));
             py::dict d;
             d["t"] = t;
             d["step"] = times.step;  // wider than asked when the range would give too many rows
             d["columns"] = names;
             d["stiffness"] = k;
             d["source"] = source;
             return d;
           },
           py::arg("step") = tr::kDefaultProfileStep,
           "the variable-gain policy's stiffness eigenvalues [1/s^2] over the trained range, as\n"
           "`bipose inspect MODEL --gain-profile csv --step STEP` computes them (bipose/train/gain_profile.hpp):\n"
           "{'t': [N], 'step', 'columns': 12 names, 'stiffness': [N, 12], 'source': N gain-source names}")
      .def("gain_profile_csv",
           [](const PyModel& pm, double step) {
             return tr::gain_profile_csv(tr::gain_profile(pm.bytes, pm.name, tr::profile_times(pm.m.gmm, step)));
           },
           py::arg("step") = tr::kDefaultProfileStep, "the text `bipose inspect MODEL --gain-profile csv --step STEP` prints")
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
           py::arg("out") = py::none(), py::arg("covariance") = false,
           "one control tick: (status name, attractors[14], accelerations[12]); with covariance=True also\n"
           "covariance[2, 34] (per arm: pos 3x3, quat 4x4, rot 3x3, row-major; NaN unless the tick formed it).\n"
           "out: preallocated float64 arrays (attractors, accelerations[, covariance]) written in place.")
      .def("reproduce", &reproduce, py::arg("poses"), py::arg("velocities") = py::none(),
           py::arg("covariance") = false,
           "a whole trace from a reset: (attractors[N, 14], accelerations[N, 12], status codes[N]);\n"
           "with covariance=True also {'pos': [N, 2, 3, 3], 'quat': [N, 2, 4, 4], 'rot': [N, 2, 3, 3]}")
      .def("_native_seconds",
           [](PyReproducer& r, const InArray& poses, const py::object& velocities, int repeats) {
             need_shape(poses, kIn, "poses");
             InArray vel;
             if (!velocities.is_none()) {
               vel = velocities.cast<InArray>();
               need_shape(vel, kVel, "velocities");
               if (vel.shape(0) != poses.shape(0)) throw py::value_error("velocities: need as many rows as poses");
             }
             py::gil_scoped_release nogil;
             return r.native_seconds(poses.data(), velocities.is_none() ? nullptr : vel.data(), poses.shape(0), repeats);
           },
           py::arg("poses"), py::arg("velocities") = py::none(), py::arg("repeats") = 1,
           "benchmark reference (bench/bench_python.py): seconds of each of `repeats` runs of the runtime's tick\n"
           "alone over the trace, its inputs prepared beforehand; leaves the reproducer after the last run")
      .def_property_readonly("precision", &PyReproducer::precision)
      .def_property_readonly("order", &PyReproducer::order);
}
