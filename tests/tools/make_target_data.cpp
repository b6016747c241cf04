// The inputs of the committed target data that scripts/gen-target-data.sh
// cannot get from `bipose` itself:
//   make_target_data trace DEMO.csv --rows N -o TABLE.csv
//     the first N rows of a demonstration as the runtime's input, in the
//     columns of testkit/include/bipose/testkit/trace.hpp: poses as stored
//     (quaternions made sign-continuous, not renormalised), twists by the
//     trainer's differentiate / angular_velocity (train/bimanual.hpp) over the
//     whole file; every number "%.17g" (tools/scripts/trace_to_cpp.py turns
//     the table into testkit/data/trace.cpp).
//   make_target_data factory-model -o MODEL.bpm
//     the float32 K = 10, P = 2 factory model of tests/target/runtime
//     (testkit/include/bipose/testkit/model_factory.hpp, seed 20150928).
// Exit 2 with a one-line reason on bad arguments or input.
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "bipose/core/columns.hpp"
#include "bipose/core/quaternion.hpp"
#include "bipose/testkit/model_factory.hpp"
#include "bipose/testkit/trace.hpp"
#include "bipose/train/bimanual.hpp"
#include "bipose/train/csv.hpp"
#include "bipose/train/files.hpp"

namespace {

using bipose::Quat;
using bipose::Vec3;

constexpr const char* kUsage =
    "usage: make_target_data trace DEMO.csv --rows N -o TABLE.csv | make_target_data factory-model -o MODEL.bpm";

struct Usage : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// One arm's or the object's stored stream; the trace keeps it as read.
struct Stream {
  std::vector<Vec3<double>> p;
  std::vector<Quat<double>> q;
};

std::string trace_table(const std::string& path, std::size_t rows) {
  const bipose::train::CsvTable tab = bipose::train::CsvTable::read(path);
  int col[bipose::columns::kDemoCount];
  for (int c = 0; c < bipose::columns::kDemoCount; ++c) col[c] = tab.require(bipose::columns::kDemo[c]);
  const std::size_t n = tab.rows();
  if (n < 2 || n < rows)
    throw bipose::train::InputError(path + ": " + std::to_string(n) + " rows, the trace needs " +
                                    std::to_string(rows < 2 ? 2 : rows));
  std::vector<double> t(n);
  Stream s[3];  // left, right, object: the order of columns::kDemo
  for (std::size_t r = 0; r < n; ++r) {
    t[r] = tab.number(r, col[0]) - tab.number(0, col[0]);
    if (r > 0 && !(t[r] > t[r - 1])) throw bipose::train::InputError(tab.where(r, col[0]) + "t is not increasing");
    for (int a = 0; a < 3; ++a) {
      const int b = 1 + 7 * a;
      s[a].p.emplace_back(tab.number(r, col[b]), tab.number(r, col[b + 1]), tab.number(r, col[b + 2]));
      Quat<double> q(tab.number(r, col[b + 3]), tab.number(r, col[b + 4]), tab.number(r, col[b + 5]),
                     tab.number(r, col[b + 6]));
      // The arms' quaternions sign-continuous before differencing; the object's as stored.
      if (a < 2 && r > 0) q = bipose::align_hemisphere(q, s[a].q[r - 1]);
      s[a].q.push_back(q);
    }
  }
  std::vector<Vec3<double>> v[2], w[2];
  for (int a = 0; a < 2; ++a) {
    v[a] = bipose::train::differentiate(t, s[a].p);
    w[a] = bipose::train::angular_velocity(t, s[a].q);
  }
  std::string out;
  for (std::size_t r = 0; r < rows; ++r) {
    double row[bipose_target::kTraceCols];
    row[bipose_target::kTraceTime] = t[r];
    const int arm_at[2] = {bipose_target::kTraceLeft, bipose_target::kTraceRight};
    for (int a = 0; a < 2; ++a) {
      double* x = row + arm_at[a];  // p(3), q(4), v(3), w(3)
      for (int c = 0; c < 3; ++c) x[c] = s[a].p[r][c];
      for (int c = 0; c < 4; ++c) x[3 + c] = s[a].q[r][c];
      for (int c = 0; c < 3; ++c) x[7 + c] = v[a][r][c];
      for (int c = 0; c < 3; ++c) x[10 + c] = w[a][r][c];
    }
    double* o = row + bipose_target::kTraceObject;
    for (int c = 0; c < 3; ++c) o[c] = s[2].p[r][c];
    for (int c = 0; c < 4; ++c) o[3 + c] = s[2].q[r][c];
    for (int c = 0; c < bipose_target::kTraceCols; ++c) out += (c ? "," : "") + bipose::train::format_double(row[c]);
    out += "\n";
  }
  return out;
}

std::string factory_model() {
  std::mt19937_64 g(20150928);
  bipose_test::FactoryOptions o;
  o.K = 10;
  o.P = 2;
  o.scalar = bipose::PayloadScalar::f32;
  const std::vector<std::uint8_t> b = bipose_test::make_model_file(g, o);
  if (b.empty()) throw std::runtime_error("the factory model was refused by write_model");
  return std::string(b.begin(), b.end());
}

int run(int argc, char** argv) {
  std::vector<std::string> a(argv + 1, argv + argc);
  std::string out, rows_text;
  std::vector<std::string> pos;
  for (std::size_t i = 0; i < a.size(); ++i) {
    if (a[i] == "-o" || a[i] == "--rows") {
      if (i + 1 >= a.size()) throw Usage(a[i] + " needs a value");
      (a[i] == "-o" ? out : rows_text) = a[i + 1];
      ++i;
    } else if (a[i].size() > 1 && a[i][0] == '-') {
      throw Usage("unknown option " + a[i]);
    } else {
      pos.push_back(a[i]);
    }
  }
  if (pos.empty() || out.empty()) throw Usage(kUsage);
  bipose::train::OutputFiles outputs;
  outputs.add(out, "-o");
  if (pos[0] == "trace" && pos.size() == 2) {
    char* end = nullptr;
    const long rows = std::strtol(rows_text.c_str(), &end, 10);
    if (rows_text.empty() || *end != '\0' || rows < 1 || rows > 1000000)
      throw Usage("--rows must be a whole number in [1, 1000000], got '" + rows_text + "'");
    outputs.not_input(pos[1]);
    outputs.commit({trace_table(pos[1], std::size_t(rows))});
  } else if (pos[0] == "factory-model" && pos.size() == 1 && rows_text.empty()) {
    outputs.commit({factory_model()});
  } else {
    throw Usage(kUsage);
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    return run(argc, argv);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "make_target_data: %s\n", e.what());
    return 2;
  }
}
