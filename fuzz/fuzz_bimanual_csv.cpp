// libFuzzer harness: the bimanual demonstration / poses CSV reader of train/
// (CsvTable::parse, load_bimanual_csv with min_rows 3 as `bipose train` and 1
// as `bipose regress` use it), the pose reader of `view`, `score` and
// `experiments` (read_columns) and, for accepted files, the preprocessing
// (hemisphere consistency, attractors, task frames).
//
// Hard invariants (abort): a refusal is an InputError whose message starts
// with the file name; an accepted demo has >= min_rows rows, t[0] = 0, t
// finite and strictly increasing, unit quaternions, one source line per row.
// read_columns: distinct column names, each column once (numbers finite), t
// strictly increasing; a pose file is one load_bimanual_csv accepts too, with
// the same t and poses (one rule), uniformly sampled (kUniformDtTol), and
// every pose block it holds (attractors too) has unit quaternions.
// Soft invariant, checked only with BIPOSE_FUZZ_STRICT=1 in the environment:
// the preprocessed training data of an accepted file are finite.
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>

#include "bipose/core/columns.hpp"
#include "bipose/train/bimanual.hpp"
#include "bipose/train/csv.hpp"

namespace {

[[noreturn]] void fail(const char* what) {
  std::fprintf(stderr, "fuzz_bimanual_csv: invariant violated: %s\n", what);
  std::fflush(stderr);
  std::abort();
}

const std::string& scratch_path() {
  static const std::string p = [] {
    const char* dir = std::getenv("BIPOSE_FUZZ_TMP");
    std::string d = dir ? dir : (access("/dev/shm", W_OK) == 0 ? "/dev/shm" : "/tmp");
    return d + "/bipose_fuzz_bimanual_" + std::to_string(static_cast<long>(getpid())) + ".csv";
  }();
  return p;
}

bool strict() {
  static const bool s = [] {
    const char* e = std::getenv("BIPOSE_FUZZ_STRICT");
    return e != nullptr && e[0] == '1';
  }();
  return s;
}

void write_file(const std::string& path, const std::uint8_t* data, std::size_t size) {
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (!f) fail("cannot write the scratch file");
  if (size > 0 && std::fwrite(data, 1, size, f) != size) fail("short write");
  std::fclose(f);
}

void check_demo(const bipose::train::BimanualDemo& d, int min_rows) {
  if (static_cast<int>(d.size()) < min_rows || d.size() == 0) fail("accepted fewer rows than min_rows");
  if (d.left.size() != d.size() || d.right.size() != d.size() || d.object.size() != d.size() ||
      d.line.size() != d.size())
    fail("ragged demo");
  if (d.t[0] != 0.0) fail("t[0] != 0");
  for (std::size_t n = 0; n < d.size(); ++n) {
    if (!std::isfinite(d.t[n])) fail("accepted a non-finite time");
    if (n > 0 && !(d.t[n] > d.t[n - 1])) fail("accepted a time that does not increase (after t - t0)");
    const bipose::Pose<double>* ps[3] = {&d.left[n], &d.right[n], &d.object[n]};
    for (const auto* p : ps) {
      if (!p->p.allFinite() || !p->q.allFinite()) fail("accepted a non-finite pose");
      if (std::fabs(p->q.norm() - 1.0) > 1e-12) fail("accepted quaternion not unit after renormalisation");
    }
  }
}

void check_preprocessed(bipose::train::BimanualDemo d) {
  std::vector<bipose::train::BimanualDemo> demos;
  demos.push_back(std::move(d));
  bipose::train::Warnings w;
  for (int frames : {1, 2}) {
    bipose::train::BimanualOptions opt;
    opt.frames = frames;
    bipose::train::HemisphereRefs refs;
    std::vector<bipose::train::BimanualDemo> copy = demos;
    bipose::train::TPData data;
    try {
      data = bipose::train::preprocess_bimanual(copy, opt, refs, w);
    } catch (const bipose::train::InputError&) {
      continue;  // a refusal is fine
    }
    if (data.P() != frames || data.N() != static_cast<int>(demos[0].size()) || data.D() != 15) fail("tpdata shape");
    if (strict()) {
      if (!data.input.allFinite()) fail("[strict] non-finite input column after preprocessing");
      for (const auto& X : data.X)
        if (!X.allFinite()) fail("[strict] accepted demonstration gives non-finite frame-local training data");
    }
  }
}

// read_columns (view, score, experiments) against load_bimanual_csv (train,
// regress): `demo` is what load_bimanual_csv(min_rows 1) accepted, or null.
void check_columns(const bipose::train::ColumnFile& f, const bipose::train::BimanualDemo* demo) {
  if (f.rows == 0) fail("read_columns accepted no rows");
  for (std::size_t i = 0; i < f.header.size(); ++i) {
    const std::string& h = f.header[i];
    if (std::count(f.header.begin(), f.header.end(), h) != 1) fail("read_columns accepted a duplicate column name");
    if ((f.num.count(h) != 0) == (f.text.count(h) != 0)) fail("a column neither or both number and text");
  }
  for (const auto& [name, v] : f.num) {
    if (v.size() != f.rows) fail("a number column of the wrong length");
    for (double x : v)
      if (!std::isfinite(x)) fail("read_columns accepted a non-finite number");
  }
  for (const auto& [name, v] : f.text)
    if (v.size() != f.rows) fail("a text column of the wrong length");
  const auto t = f.num.find("t");
  if (t == f.num.end()) fail("read_columns accepted a file without t");
  for (std::size_t r = 1; r < f.rows; ++r)
    if (!(t->second[r] > t->second[r - 1])) fail("read_columns accepted a time that does not increase");
  bool measured = false;
  for (const char* c : bipose::columns::kDemo) measured = measured || (std::string(c) != "t" && f.num.count(c) != 0);
  if (measured != f.pose_file) fail("pose_file does not say whether the file has measured poses");
  if (!f.pose_file) return;
  if (demo == nullptr) fail("read_columns accepted a pose file load_bimanual_csv refuses");
  if (demo->size() != f.rows || t->second != demo->t) fail("read_columns and load_bimanual_csv disagree on t");
  if (t->second[0] != 0.0) fail("a pose file's t does not start at 0");
  if (f.rows > 2) {
    std::vector<double> dt;
    for (std::size_t r = 1; r < f.rows; ++r) dt.push_back(t->second[r] - t->second[r - 1]);
    std::vector<double> sorted = dt;
    std::nth_element(sorted.begin(), sorted.begin() + std::ptrdiff_t(sorted.size() / 2), sorted.end());
    const double med = sorted[sorted.size() / 2];
    for (double d : dt)
      if (std::fabs(d - med) > bipose::train::kUniformDtTol * med) fail("accepted non-uniform sampling");
  }
  const std::vector<bipose::Pose<double>>* ps[3] = {&demo->left, &demo->right, &demo->object};
  for (int a = 0; a < 3; ++a)
    for (std::size_t r = 0; r < f.rows; ++r)
      for (int k = 0; k < 7; ++k) {
        const double x = f.num.at(bipose::columns::kDemo[1 + 7 * a + k])[r];
        if (x != (k < 3 ? (*ps[a])[r].p[k] : (*ps[a])[r].q[k - 3])) fail("read_columns and load_bimanual_csv disagree on a pose");
      }
  for (const char* b : {"l", "r", "o", "l_att", "r_att"}) {
    const std::string q = std::string(b) + "_q";
    if (!f.num.count(q + "w") || !f.num.count(q + "x") || !f.num.count(q + "y") || !f.num.count(q + "z")) continue;
    for (std::size_t r = 0; r < f.rows; ++r) {
      const double n = std::sqrt(std::pow(f.num.at(q + "w")[r], 2) + std::pow(f.num.at(q + "x")[r], 2) +
                                 std::pow(f.num.at(q + "y")[r], 2) + std::pow(f.num.at(q + "z")[r], 2));
      if (std::fabs(n - 1.0) > 1e-12) fail("read_columns accepted a quaternion that is not unit");
    }
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size > (1u << 16)) return 0;
  const std::string text(reinterpret_cast<const char*>(data), size);
  // The table parser alone (no file system).
  try {
    const bipose::train::CsvTable t = bipose::train::CsvTable::parse("fuzz.csv", text);
    if (t.rows() == 0 || t.header().empty()) fail("parse accepted an empty table");
    for (std::size_t r = 0; r < t.rows(); ++r) {
      if (t.line(r) < 2) fail("data row line < 2");
      for (int c = 0; c < static_cast<int>(t.header().size()); ++c) {
        try {
          if (!std::isfinite(t.number(r, c))) fail("number() returned a non-finite value");
        } catch (const bipose::train::InputError& e) {
          if (std::strncmp(e.what(), "fuzz.csv:", 9) != 0) fail("cell error without FILE:LINE:COL");
        }
      }
    }
  } catch (const bipose::train::InputError& e) {
    if (std::strncmp(e.what(), "fuzz.csv", 8) != 0) fail("parse error without the file name");
  }
  // The file reader, as `bipose train` (min_rows 3) and `bipose regress` (1) call it.
  const std::string& path = scratch_path();
  write_file(path, data, size);
  bipose::train::BimanualDemo one_row;  // accepted with min_rows 1
  bool accepted = false;
  for (int min_rows : {3, 1}) {
    // min_rows 1 with a single data row was finding R1 (fixed; docs/reliability.md).
    bipose::train::Warnings w;
    try {
      bipose::train::BimanualDemo d = bipose::train::load_bimanual_csv(path, w, min_rows);
      check_demo(d, min_rows);
      if (min_rows == 3) check_preprocessed(std::move(d));
      else one_row = std::move(d), accepted = true;
    } catch (const bipose::train::InputError& e) {
      if (std::strncmp(e.what(), path.c_str(), path.size()) != 0) fail("refusal without the file name");
    }
  }
  // The pose reader of view, score and experiments, by the same rule.
  try {
    bipose::train::Warnings w;
    check_columns(bipose::train::read_columns(path, w, 1), accepted ? &one_row : nullptr);
  } catch (const bipose::train::InputError& e) {
    if (std::strncmp(e.what(), path.c_str(), path.size()) != 0) fail("read_columns refusal without the file name");
  }
  return 0;
}
