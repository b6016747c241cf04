// Step 1: loading and validation. Every bad-input class is checked twice: the
// library's message (file:line:column) and the CLI's non-zero exit with that
// message and no model written.
#include <algorithm>
#include <catch2/catch.hpp>
#include <functional>

#include "bipose/train/bimanual.hpp"
#include "bipose/train/csv.hpp"
#include "bipose/train/generic.hpp"
#include "bipose/train/train_model.hpp"
#include "train_helpers.hpp"

using namespace bipose::train;
using namespace train_test;

namespace {

std::vector<std::string> lines_of(const std::string& text) {
  std::vector<std::string> out;
  std::istringstream s(text);
  std::string l;
  while (std::getline(s, l)) out.push_back(l);
  return out;
}
std::string join(const std::vector<std::string>& l) {
  std::string s;
  for (const auto& x : l) s += x + "\n";
  return s;
}
// Replaces field `col` (0-based) of line `line` (0-based, 0 = header).
std::string set_field(const std::string& text, int line, int col, const std::string& v) {
  auto l = lines_of(text);
  std::vector<std::string> f;
  std::stringstream ss(l[std::size_t(line)]);
  std::string x;
  while (std::getline(ss, x, ',')) f.push_back(x);
  f[std::size_t(col)] = v;
  std::string r;
  for (std::size_t i = 0; i < f.size(); ++i) r += (i ? "," : "") + f[i];
  l[std::size_t(line)] = r;
  return join(l);
}

std::string load_error(const std::string& path) {
  Warnings w;
  try {
    load_bimanual_csv(path, w);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

// The CLI refuses the directory: non-zero exit, the message, nothing written.
void cli_refuses(const TempDir& dir, const std::string& needle, const std::string& extra = "") {
  TempDir out("out");
  const std::string model = out.str("model.bin");
  const RunResult r = run_bipose("train " + dir.str() + " -o " + model + " --quiet " + extra);
  INFO(r.err);
  CHECK(r.code != 0);
  CHECK(r.err.find(needle) != std::string::npos);
  CHECK(std::count(r.err.begin(), r.err.end(), '\n') == 1);  // one line
  CHECK_FALSE(fs::exists(model));
  CHECK(fs::is_empty(out.path));  // no temporary left behind
}

const std::string kDemo = synth_demo_csv(0, SynthOptions{1.0, 100.0, false});

}  // namespace

TEST_CASE("a valid demonstration loads, time relative to the first row", "[train][input]") {
  TempDir d("ok");
  write_text(d.str("a.csv"), kDemo);
  Warnings w;
  const BimanualDemo demo = load_bimanual_csv(d.str("a.csv"), w);
  CHECK(demo.size() == 100);
  CHECK(demo.t[0] == 0.0);
  CHECK(demo.t[99] == Approx(0.99).margin(1e-12));
  CHECK(demo.line[0] == 2);
  CHECK(w.empty());
}

TEST_CASE("NaN and infinities are refused with file:line:column", "[train][input][bad]") {
  TempDir d("nan");
  write_text(d.str("a.csv"), set_field(kDemo, 5, 2, "nan"));
  const std::string e = load_error(d.str("a.csv"));
  CHECK(e == d.str("a.csv") + ":6:3: non-finite value in column 'l_py': 'nan'");
  cli_refuses(d, ":6:3: non-finite value");
  write_text(d.str("a.csv"), set_field(kDemo, 7, 9, "inf"));
  CHECK(load_error(d.str("a.csv")).find(":8:10: non-finite value in column 'r_py'") != std::string::npos);
}

TEST_CASE("unparsable numbers name the cell", "[train][input][bad]") {
  TempDir d("nan2");
  write_text(d.str("a.csv"), set_field(kDemo, 3, 4, "0.7x"));
  CHECK(load_error(d.str("a.csv")) == d.str("a.csv") + ":4:5: not a number in column 'l_qw': '0.7x'");
  cli_refuses(d, ":4:5: not a number");
}

TEST_CASE("a missing column is refused", "[train][input][bad]") {
  TempDir d("col");
  write_text(d.str("a.csv"), set_field(kDemo, 0, 4, "l_qW"));
  CHECK(load_error(d.str("a.csv")) ==
        d.str("a.csv") + ":1: missing column 'l_qw' (there is 'l_qW'; column names are case-sensitive)");
  cli_refuses(d, "missing column 'l_qw'");
}

TEST_CASE("rows with the wrong number of fields are refused", "[train][input][bad]") {
  TempDir d("ragged");
  auto l = lines_of(kDemo);
  l[10] += ",1";
  write_text(d.str("a.csv"), join(l));
  CHECK(load_error(d.str("a.csv")).find(":11: expected 23 fields as in the header, got 24") != std::string::npos);
  cli_refuses(d, ":11: expected 23 fields");
}

TEST_CASE("non-monotonic time names the row", "[train][input][bad]") {
  TempDir d("mono");
  auto l = lines_of(kDemo);
  std::swap(l[20], l[21]);
  write_text(d.str("a.csv"), join(l));
  const std::string e = load_error(d.str("a.csv"));
  CHECK(e.find(d.str("a.csv") + ":22:1: t is not strictly increasing") == 0);
  cli_refuses(d, ":22:1: t is not strictly increasing");
  // Repeated time stamp.
  write_text(d.str("a.csv"), set_field(kDemo, 30, 0, lines_of(kDemo)[29].substr(0, lines_of(kDemo)[29].find(','))));
  CHECK(load_error(d.str("a.csv")).find(":31:1: t is not strictly increasing") != std::string::npos);
}

TEST_CASE("non-uniform sampling names the row", "[train][input][bad]") {
  TempDir d("uniform");
  write_text(d.str("a.csv"), set_field(kDemo, 40, 0, "0.8935"));  // nominal 0.89, neighbours 0.88 / 0.9
  const std::string e = load_error(d.str("a.csv"));
  CHECK(e.find(d.str("a.csv") + ":41:1: non-uniform sampling") == 0);
  cli_refuses(d, ":41:1: non-uniform sampling");
}

TEST_CASE("quaternion norms: renormalised within 1e-3, refused beyond", "[train][input][bad]") {
  TempDir d("qnorm");
  // Scale l_q of row 10 by 1.0005: accepted with a warning.
  {
    auto l = lines_of(kDemo);
    std::vector<std::string> f;
    std::stringstream ss(l[10]);
    std::string x;
    while (std::getline(ss, x, ',')) f.push_back(x);
    for (int c = 4; c < 8; ++c) f[std::size_t(c)] = fmt(std::stod(f[std::size_t(c)]) * 1.0005);
    std::string r;
    for (std::size_t i = 0; i < f.size(); ++i) r += (i ? "," : "") + f[i];
    l[10] = r;
    write_text(d.str("a.csv"), join(l));
    Warnings w;
    const BimanualDemo demo = load_bimanual_csv(d.str("a.csv"), w);
    REQUIRE(w.size() == 1);
    CHECK(w[0].find("renormalised 1 quaternion") != std::string::npos);
    CHECK(w[0].find("line 11") != std::string::npos);
    CHECK(demo.left[9].q.norm() == Approx(1.0).epsilon(1e-15));
    // And 1.002: refused.
    for (int c = 11; c < 15; ++c) f[std::size_t(c)] = fmt(std::stod(f[std::size_t(c)]) * 1.002);
    r.clear();
    for (std::size_t i = 0; i < f.size(); ++i) r += (i ? "," : "") + f[i];
    l[10] = r;
    write_text(d.str("a.csv"), join(l));
  }
  const std::string e = load_error(d.str("a.csv"));
  CHECK(e.find(d.str("a.csv") + ":11:12: quaternion r_q has norm 1.002") == 0);
  CHECK(e.find("not within 1e-3 of 1") != std::string::npos);
  cli_refuses(d, ":11:12: quaternion r_q has norm");
}

TEST_CASE("empty, whitespace-only, header-only and binary files", "[train][input][bad]") {
  TempDir d("empty");
  write_text(d.str("a.csv"), "");
  CHECK(load_error(d.str("a.csv")) == d.str("a.csv") + ": empty file");
  cli_refuses(d, ": empty file");
  write_text(d.str("a.csv"), " \n\n");
  CHECK(load_error(d.str("a.csv")) == d.str("a.csv") + ": empty file");
  write_text(d.str("a.csv"), lines_of(kDemo)[0] + "\n");
  CHECK(load_error(d.str("a.csv")) == d.str("a.csv") + ": header only, no data rows");
  cli_refuses(d, "header only, no data rows");
  std::string bin = kDemo.substr(0, 300);
  bin[250] = '\0';
  write_text(d.str("a.csv"), bin + std::string("\x01\x02\xff", 3));
  CHECK(load_error(d.str("a.csv")).find(": binary data (byte 0x00), not a CSV text file") != std::string::npos);
  CHECK(load_error(d.str("a.csv")).find(d.str("a.csv") + ":2:") == 0);
  cli_refuses(d, "binary data");
}

TEST_CASE("too few rows for derivatives", "[train][input][bad]") {
  TempDir d("rows");
  auto l = lines_of(kDemo);
  l.resize(3);
  write_text(d.str("a.csv"), join(l));
  CHECK(load_error(d.str("a.csv")) == d.str("a.csv") + ": 2 data row(s), at least 3 are needed");
  cli_refuses(d, "at least 3 are needed");
}

TEST_CASE("empty directory and missing directory", "[train][input][bad]") {
  TempDir d("nodemos");
  Warnings w;
  CHECK_THROWS_WITH(load_bimanual_dir(d.str(), w), Catch::Contains("no demonstration files"));
  cli_refuses(d, "no demonstration files");
  CHECK_THROWS_WITH(load_bimanual_dir(d.str("nope"), w), Catch::Contains("not a directory"));
}

TEST_CASE("too few samples per time bin", "[train][input][bad]") {
  TempDir d("bins");
  write_synth_demos(d.str(), 2, SynthOptions{1.0, 10.0, false});  // 2 x 10 samples at 10 Hz
  Warnings w;
  auto demos = load_bimanual_dir(d.str(), w);
  HemisphereRefs refs;
  const TPData data = preprocess_bimanual(demos, BimanualOptions{}, refs, w);
  CHECK_NOTHROW(check_time_bins(data, 4, Compat::none));
  CHECK_THROWS_WITH(check_time_bins(data, 12, Compat::none),
                    Catch::StartsWith("too few samples per time bin: bin ") && Catch::Contains("at least 2 are needed"));
  cli_refuses(d, "too few samples per time bin", "--states 12");
  // --states auto: the largest K whose bins all hold 2 samples, found without
  // an exception; the K above it is the first the check refuses.
  const int k = states_with_filled_bins(data, 1, 15, Compat::none);
  CHECK(k >= 4);
  CHECK(k < 12);
  CHECK(time_bin_shortfall(data, k, Compat::none).empty());
  CHECK_THAT(time_bin_shortfall(data, k + 1, Compat::none), Catch::StartsWith("too few samples per time bin: bin "));
  CHECK(states_with_filled_bins(data, 3, 3, Compat::none) == 3);
}

TEST_CASE("durations differing by more than 20% warn", "[train][input]") {
  TempDir d("dur");
  write_text(d.str("a.csv"), synth_demo_csv(0, SynthOptions{1.0, 100.0, false}));
  write_text(d.str("b.csv"), synth_demo_csv(1, SynthOptions{1.3, 100.0, false}));
  Warnings w;
  load_bimanual_dir(d.str(), w);
  REQUIRE(w.size() == 1);
  CHECK(w[0].find("durations differ by more than 20%") != std::string::npos);
  write_text(d.str("b.csv"), synth_demo_csv(1, SynthOptions{1.1, 100.0, false}));
  w.clear();
  load_bimanual_dir(d.str(), w);
  CHECK(w.empty());
}

// ---- generic CSV ----------------------------------------------------------

namespace {
std::string frame_row(int demo, int step, int frame, const Eigen::Matrix3d& A, const Eigen::Vector3d& b) {
  std::string s = std::to_string(demo) + "," + std::to_string(step) + "," + std::to_string(frame);
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) s += "," + fmt(A(r, c));
  for (int i = 0; i < 3; ++i) s += "," + fmt(b[i]);
  return s + "\n";
}
const char* kFrameHeader = "demo,step,frame,A00,A01,A02,A10,A11,A12,A20,A21,A22,b0,b1,b2\n";
std::string generic_samples() {
  std::string s = "demo,t,x1,x2\n";
  for (int d = 0; d < 2; ++d)
    for (int n = 0; n < 30; ++n) s += std::to_string(d) + "," + fmt(0.01 * n) + "," + fmt(std::sin(0.1 * n + d)) + "," + fmt(std::cos(0.2 * n)) + "\n";
  return s;
}
std::string generic_error(const TempDir& d) {
  try {
    load_generic(d.str("samples.csv"), d.str("frames.csv"));
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}
void cli_refuses_generic(const TempDir& d, const std::string& needle) {
  TempDir out("gout");
  const RunResult r =
      run_bipose("train --generic " + d.str("samples.csv") + " " + d.str("frames.csv") + " -o " + out.str("m.bin") + " --states 2");
  INFO(r.err);
  CHECK(r.code != 0);
  CHECK(r.err.find(needle) != std::string::npos);
  CHECK(fs::is_empty(out.path));
}
}  // namespace

TEST_CASE("generic CSV: valid files, static and per-step frames", "[train][input][generic]") {
  TempDir d("gen");
  write_text(d.str("samples.csv"), generic_samples());
  Eigen::Matrix3d A = Eigen::Matrix3d::Identity();
  A(1, 2) = 0.5;  // not orthogonal
  std::string f = kFrameHeader;
  f += frame_row(0, -1, 0, A, Eigen::Vector3d(0, 1, 2));
  f += frame_row(1, -1, 0, Eigen::Matrix3d::Identity() * 2.0, Eigen::Vector3d(0, 0, 1));
  for (int n = 0; n < 30; ++n) f += frame_row(0, n, 1, Eigen::Matrix3d::Identity(), Eigen::Vector3d(0, 0.01 * n, 0));
  f += frame_row(1, -1, 1, Eigen::Matrix3d::Identity(), Eigen::Vector3d::Zero());
  write_text(d.str("frames.csv"), f);
  const GenericData g = load_generic(d.str("samples.csv"), d.str("frames.csv"));
  CHECK(g.P == 2);
  CHECK(g.vars == std::vector<std::string>{"t", "x1", "x2"});
  const TPData t = generic_tpdata(g);
  for (int n = 0; n < 60; ++n)
    for (int j = 0; j < 2; ++j) {
      const TaskFrame& fr = g.frames[std::size_t(n)][std::size_t(j)];
      CHECK((fr.A * t.X[std::size_t(j)].col(n) + fr.b - g.xi.col(n)).norm() < 1e-14);
    }
}

TEST_CASE("generic CSV: frames of unknown demos", "[train][input][generic][bad]") {
  TempDir d("genunk");
  write_text(d.str("samples.csv"), generic_samples());
  std::string f = kFrameHeader;
  f += frame_row(0, -1, 0, Eigen::Matrix3d::Identity(), Eigen::Vector3d::Zero());
  f += frame_row(1, -1, 0, Eigen::Matrix3d::Identity(), Eigen::Vector3d::Zero());
  f += frame_row(7, -1, 0, Eigen::Matrix3d::Identity(), Eigen::Vector3d::Zero());
  write_text(d.str("frames.csv"), f);
  CHECK(generic_error(d) == d.str("frames.csv") + ":4:1: frame of unknown demo 7 (not in " + d.str("samples.csv") + ")");
  cli_refuses_generic(d, ":4:1: frame of unknown demo 7");
}

TEST_CASE("generic CSV: singular frames", "[train][input][generic][bad]") {
  TempDir d("gensing");
  write_text(d.str("samples.csv"), generic_samples());
  Eigen::Matrix3d S = Eigen::Matrix3d::Identity();
  S.row(2) = S.row(1);  // rank 2
  std::string f = kFrameHeader;
  f += frame_row(0, -1, 0, Eigen::Matrix3d::Identity(), Eigen::Vector3d::Zero());
  f += frame_row(1, -1, 0, S, Eigen::Vector3d::Zero());
  write_text(d.str("frames.csv"), f);
  CHECK(generic_error(d).find(d.str("frames.csv") + ":3: frame matrix A is singular") == 0);
  cli_refuses_generic(d, ":3: frame matrix A is singular");
}

TEST_CASE("generic CSV: missing frames, duplicates, bad steps", "[train][input][generic][bad]") {
  TempDir d("genmiss");
  write_text(d.str("samples.csv"), generic_samples());
  std::string f = kFrameHeader;
  f += frame_row(0, -1, 0, Eigen::Matrix3d::Identity(), Eigen::Vector3d::Zero());
  write_text(d.str("frames.csv"), f);
  CHECK(generic_error(d).find("frame 0 of demo 1 missing at step 0") != std::string::npos);
  f += frame_row(0, -1, 0, Eigen::Matrix3d::Identity(), Eigen::Vector3d::Zero());
  write_text(d.str("frames.csv"), f);
  CHECK(generic_error(d).find(":3: duplicate frame 0 of demo 0") != std::string::npos);
  f = kFrameHeader;
  f += frame_row(0, 30, 0, Eigen::Matrix3d::Identity(), Eigen::Vector3d::Zero());
  write_text(d.str("frames.csv"), f);
  CHECK(generic_error(d).find(":2:2: step 30 outside demo 0") != std::string::npos);
  write_text(d.str("frames.csv"), "demo,step,frame,A00\n0,-1,0,1\n");
  CHECK(generic_error(d).find(":1: expected 15 columns") != std::string::npos);
  cli_refuses_generic(d, "expected 15 columns");
}

TEST_CASE("generic CSV with D > 10: A and b columns by position, per-step repro frames", "[train][input][generic]") {
  TempDir d("gen12");
  const int D = 12;
  std::string s = "demo,t";
  for (int i = 1; i < D; ++i) s += ",y" + std::to_string(i);
  s += "\n";
  for (int m = 0; m < 2; ++m)
    for (int n = 0; n < 40; ++n) {
      s += std::to_string(m) + "," + fmt(0.025 * n);
      for (int i = 1; i < D; ++i) s += "," + fmt(std::sin(0.1 * n * i + m));
      s += "\n";
    }
  write_text(d.str("samples.csv"), s);
  auto header = [&](bool with_demo) {
    std::string h = with_demo ? "demo,step,frame" : "step,frame";
    for (int r = 0; r < D; ++r)
      for (int c = 0; c < D; ++c) h += ",A" + std::to_string(r) + std::to_string(c);
    for (int i = 0; i < D; ++i) h += ",b" + std::to_string(i);
    return h + "\n";
  };
  auto row = [&](const std::string& keys, double scale, double shift) {
    std::string r = keys;
    for (int i = 0; i < D; ++i)
      for (int c = 0; c < D; ++c) r += "," + fmt(i == c ? (i == 0 ? 1.0 : scale) : 0.0);
    for (int i = 0; i < D; ++i) r += "," + fmt(i == 0 ? 0.0 : shift);
    return r + "\n";
  };
  write_text(d.str("frames.csv"), header(true) + row("0,-1,0", 2.0, 0.5) + row("1,-1,0", 0.5, -0.5));
  const GenericData g = load_generic(d.str("samples.csv"), d.str("frames.csv"));
  REQUIRE(g.P == 1);
  CHECK(g.frames[0][0].A(5, 5) == 2.0);
  CHECK(g.frames[79][0].b[11] == -0.5);
  CHECK(g.frames[79][0].A(0, 0) == 1.0);
  const RunResult t = run_bipose("train --generic " + d.str("samples.csv") + " " + d.str("frames.csv") + " --quiet --states 3 -o " + d.str("m.bin"));
  INFO(t.err);
  REQUIRE(t.code == 0);
  std::string in = "t\n", rf = header(false);
  for (int n = 0; n < 5; ++n) {
    in += fmt(0.1 * n) + "\n";
    rf += row(std::to_string(n) + ",0", 1.0 + n, 0.1 * n);
  }
  write_text(d.str("in.csv"), in);
  write_text(d.str("rf.csv"), rf);
  const RunResult r = run_bipose("regress " + d.str("m.bin") + " --input " + d.str("in.csv") + " --frames " + d.str("rf.csv"));
  INFO(r.err);
  REQUIRE(r.code == 0);
  CHECK(r.out.rfind("t,y1,y2,y3,y4,y5,y6,y7,y8,y9,y10,y11\n", 0) == 0);
  int lines = 0;
  for (char c : r.out) lines += c == '\n';
  CHECK(lines == 6);
  // A missing step in the repro frames is refused.
  write_text(d.str("rf.csv"), header(false) + row("0,0", 1.0, 0.0));
  const RunResult bad = run_bipose("regress " + d.str("m.bin") + " --input " + d.str("in.csv") + " --frames " + d.str("rf.csv"));
  CHECK(bad.code != 0);
  CHECK(bad.err.find("frame 0 missing at step 1") != std::string::npos);
}

TEST_CASE("quaternion norms off by print rounding only are renormalised silently", "[train][input]") {
  TempDir d("qnorm_quiet");
  auto l = lines_of(kDemo);
  std::vector<std::string> f;
  std::stringstream ss(l[10]);
  std::string x;
  while (std::getline(ss, x, ',')) f.push_back(x);
  for (int c = 4; c < 8; ++c) f[std::size_t(c)] = fmt(std::stod(f[std::size_t(c)]) * (1.0 + 2e-9));
  std::string r;
  for (std::size_t i = 0; i < f.size(); ++i) r += (i ? "," : "") + f[i];
  l[10] = r;
  write_text(d.str("a.csv"), join(l));
  Warnings w;
  const BimanualDemo demo = load_bimanual_csv(d.str("a.csv"), w);
  CHECK(w.empty());
  CHECK(demo.left[9].q.norm() == Approx(1.0).epsilon(1e-15));
}

// ---- input that used to be read wrongly without a word (docs/reliability.md)

namespace {
// Applies f to the fields (0-based columns) of every data row of a CSV text.
std::string map_rows(const std::string& text, const std::function<void(std::vector<std::string>&)>& f) {
  auto l = lines_of(text);
  for (std::size_t i = 1; i < l.size(); ++i) {
    std::vector<std::string> v;
    std::stringstream ss(l[i]);
    std::string x;
    while (std::getline(ss, x, ',')) v.push_back(x);
    f(v);
    std::string r;
    for (std::size_t c = 0; c < v.size(); ++c) r += (c ? "," : "") + v[c];
    l[i] = r;
  }
  return join(l);
}
std::vector<std::string> warnings_of(const std::string& path) {
  Warnings w;
  load_bimanual_csv(path, w);
  return w;
}
bool has(const std::vector<std::string>& w, const std::string& needle) {
  for (const auto& s : w)
    if (s.find(needle) != std::string::npos) return true;
  return false;
}
}  // namespace

TEST_CASE("a duplicated column name is refused, not read as its first copy", "[train][input][bad]") {
  TempDir d("dup");
  auto l = lines_of(kDemo);
  l[0] += ",l_px";  // the extra column (23rd) becomes a second l_px
  l[0].replace(l[0].find(",extra"), 6, "");
  write_text(d.str("a.csv"), join(l));
  CHECK(load_error(d.str("a.csv")) == d.str("a.csv") + ":1:23: duplicate column name 'l_px' (also column 2): which one is meant is ambiguous");
  cli_refuses(d, "duplicate column name 'l_px'");
  // Generic samples: every variable is read by name.
  write_text(d.str("s.csv"), "demo,t,x,x\n0,0,1,2\n0,1,2,3\n");
  write_text(d.str("f.csv"), "demo,step,frame,A00,A01,A02,A10,A11,A12,A20,A21,A22,b0,b1,b2\n0,-1,0,1,0,0,0,1,0,0,0,1,0,0,0\n");
  CHECK_THROWS_WITH(load_generic(d.str("s.csv"), d.str("f.csv")), Catch::Contains("s.csv:1:4: duplicate column name 'x'"));
}

TEST_CASE("a demonstration folder: *.CSV and broken links are refused, other files left alone", "[train][input][bad]") {
  TempDir d("folder");
  write_text(d.str("a.csv"), kDemo);
  write_text(d.str("README.txt"), "notes\n");
  write_text(d.str("model.bpm"), "not a demonstration");
  Warnings w;
  CHECK(load_bimanual_dir(d.str(), w).size() == 1);
  write_text(d.str("B.CSV"), kDemo);
  CHECK_THROWS_WITH(load_bimanual_dir(d.str(), w), Catch::Contains("B.CSV: extension '.CSV'") && Catch::Contains("rename it to B.csv"));
  cli_refuses(d, "B.CSV: extension '.CSV'");
  fs::remove(d.str("B.CSV"));
  fs::create_symlink("gone.csv", d.str("c.csv"));
  CHECK_THROWS_WITH(load_bimanual_dir(d.str(), w), Catch::Contains("c.csv: a broken symbolic link (to gone.csv)"));
  cli_refuses(d, "c.csv: a broken symbolic link");
  fs::remove(d.str("c.csv"));
  fs::create_directory(d.str("old.csv"));
  CHECK_THROWS_WITH(load_bimanual_dir(d.str(), w), Catch::Contains("old.csv: named like a demonstration but not a regular file"));
  fs::remove(d.str("old.csv"));
  fs::create_symlink("a.csv", d.str("b.csv"));  // a link to a demonstration is one
  CHECK(load_bimanual_dir(d.str(), w).size() == 2);
}

TEST_CASE("implausible units warn with the file and a hint: mm, ms, x,y,z,w, mixed rates", "[train][input]") {
  TempDir d("units");
  CHECK(warnings_of((write_text(d.str("ok.csv"), kDemo), d.str("ok.csv"))).empty());
  // Positions in millimetres.
  write_text(d.str("mm.csv"), map_rows(kDemo, [](std::vector<std::string>& v) {
               for (int c : {1, 2, 3, 8, 9, 10, 15, 16, 17}) v[std::size_t(c)] = fmt(1000.0 * std::stod(v[std::size_t(c)]));
             }));
  std::vector<std::string> w = warnings_of(d.str("mm.csv"));
  CHECK(has(w, d.str("mm.csv") + ":"));
  CHECK(has(w, "m from the origin: positions are in metres; is the file in millimetres?"));
  // Time in milliseconds.
  write_text(d.str("ms.csv"), map_rows(kDemo, [](std::vector<std::string>& v) { v[0] = fmt(1000.0 * std::stod(v[0])); }));
  w = warnings_of(d.str("ms.csv"));
  CHECK(has(w, d.str("ms.csv") + ": sampled every 10 s (0.1 Hz): t is in seconds; is it in milliseconds?"));
  // Quaternions stored x,y,z,w.
  write_text(d.str("xyzw.csv"), map_rows(kDemo, [](std::vector<std::string>& v) {
               for (std::size_t b : {4u, 11u, 18u}) std::rotate(v.begin() + std::ptrdiff_t(b), v.begin() + std::ptrdiff_t(b + 1), v.begin() + std::ptrdiff_t(b + 4));
             }));
  w = warnings_of(d.str("xyzw.csv"));
  CHECK(has(w, d.str("xyzw.csv") + ": in no row is w the largest component of a quaternion"));
  CHECK(has(w, "is the file x,y,z,w?"));
  // One demonstration at 10x the others' rate.
  TempDir r("rates");
  write_text(r.str("a.csv"), kDemo);
  write_text(r.str("b.csv"), kDemo);
  write_text(r.str("c.csv"), map_rows(kDemo, [](std::vector<std::string>& v) { v[0] = fmt(0.1 * std::stod(v[0])); }));
  Warnings wr;
  load_bimanual_dir(r.str(), wr);
  CHECK(has(wr, r.str("c.csv") + ": sampled at 1000 Hz, " + r.str("a.csv") + " at 100 Hz"));
  CHECK(has(wr, "counts 10 times as much; resample to one rate?"));
  // On the command line: warnings on stderr, the model is trained.
  TempDir out("units_out");
  const RunResult cli = run_bipose("train " + r.str() + " -o " + out.str("m.bin") + " --quiet --states 2 --max-iter 2");
  CHECK(cli.code == 0);
  CHECK(cli.err.find("bipose train: warning: " + r.str("c.csv") + ": sampled at 1000 Hz") != std::string::npos);
}

TEST_CASE("clear messages: a byte-order mark, a comment line, semicolon separators with decimal commas", "[train][input][bad]") {
  TempDir d("format");
  write_text(d.str("a.csv"), "\xEF\xBB\xBF" + kDemo);
  CHECK(load_error(d.str("a.csv")) ==
        d.str("a.csv") + ":1:1: the file starts with a UTF-8 byte-order mark (bytes EF BB BF); save it as UTF-8 without BOM (or ASCII)");
  cli_refuses(d, "byte-order mark");
  write_text(d.str("a.csv"), "# recorded on the left WAM\n" + kDemo);
  CHECK(load_error(d.str("a.csv")).find(d.str("a.csv") + ":1: a comment line ('# recorded on the left WAM') above the header") == 0);
  cli_refuses(d, "a comment line");
  std::string semi = kDemo;
  for (char& c : semi) c = c == ',' ? ';' : c == '.' ? ',' : c;
  write_text(d.str("a.csv"), semi);
  CHECK(load_error(d.str("a.csv")).find(d.str("a.csv") + ":1:1: ';' in the header name 't;l_px;") == 0);
  CHECK(load_error(d.str("a.csv")).find("fields are separated by ',' and numbers use '.' as the decimal point") != std::string::npos);
  cli_refuses(d, "';' in the header name");
}
