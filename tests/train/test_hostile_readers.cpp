// Hostile input to the tools (readers): see docs/reliability.md, "Careless and hostile input to the tools".
#include <algorithm>
#include <catch2/catch.hpp>
#include <sstream>

#include "bipose/train/bimanual.hpp"
#include "bipose/train/csv.hpp"
#include "bipose/train/generic.hpp"
#include "train_helpers.hpp"

using namespace bipose::train;
using namespace train_test;

namespace {

std::vector<std::vector<std::string>> cells_of(const std::string& text) {
  std::vector<std::vector<std::string>> rows;
  std::istringstream s(text);
  std::string line;
  while (std::getline(s, line)) {
    rows.emplace_back();
    std::stringstream ls(line);
    std::string x;
    while (std::getline(ls, x, ',')) rows.back().push_back(x);
  }
  return rows;
}
std::string text_of(const std::vector<std::vector<std::string>>& rows) {
  std::string s;
  for (const auto& r : rows) {
    for (std::size_t i = 0; i < r.size(); ++i) s += (i ? "," : "") + r[i];
    s += "\n";
  }
  return s;
}
int column(const std::vector<std::vector<std::string>>& rows, const std::string& name) {
  const auto& h = rows[0];
  return static_cast<int>(std::find(h.begin(), h.end(), name) - h.begin());
}

// The reason load_bimanual_csv (what `bipose train` reads with) gives, or "".
std::string train_error(const std::string& path) {
  Warnings w;
  try {
    (void)load_bimanual_csv(path, w, 1);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

// 3 demonstrations of 2 s at 50 Hz (t from 0.5 s, as synth_demo_csv writes).
struct Demos {
  TempDir dir{"readers_demos"};
  TempDir out{"readers_out"};
  explicit Demos(bool identical = false) {
    for (int d = 0; d < 3; ++d)
      write_text(dir.str("demo" + std::to_string(d) + ".csv"), synth_demo_csv(identical ? 0 : d, SynthOptions{2.0, 50.0}));
  }
  std::string demo0() const { return read_text(dir.str("demo0.csv")); }
};

}  // namespace

TEST_CASE("view and score read a pose file by train's rule: the same refusal, with file:line:column",
          "[hostile][readers]") {
  Demos f;
  const auto rows = cells_of(f.demo0());
  struct Bad {
    std::string name, says;
    std::vector<std::vector<std::string>> rows;
  };
  std::vector<Bad> bad;
  {  // a second l_px (in place of the demo's extra column): the first copy won in view and score
    auto r = rows;
    const int extra = column(r, "extra");
    r[0][std::size_t(extra)] = "l_px";
    for (std::size_t i = 1; i < r.size(); ++i) r[i][std::size_t(extra)] = "4.5";
    bad.push_back({"dup.csv", ":1:23: duplicate column name 'l_px' (also column 2)", r});
  }
  {  // a zero quaternion (view wrote 0,0,0,0 with exit 0)
    auto r = rows;
    for (const char* c : {"l_qw", "l_qx", "l_qy", "l_qz"}) r[4][std::size_t(column(r, c))] = "0";
    bad.push_back({"zero.csv", ":5:5: quaternion l_q has norm 0, not within 1e-3 of 1", r});
  }
  {  // a norm of 2.2
    auto r = rows;
    for (const char* c : {"r_qw", "r_qx", "r_qy", "r_qz"}) {
      std::string& x = r[7][std::size_t(column(r, c))];
      x = fmt(2.2 * std::stod(x));
    }
    bad.push_back({"norm.csv", ":8:12: quaternion r_q has norm 2.2, not within 1e-3 of 1", r});
  }
  {  // one sample 5 ms late at 50 Hz
    auto r = rows;
    std::string& t = r[10][std::size_t(column(r, "t"))];
    t = fmt(std::stod(t) + 0.005);
    bad.push_back({"uneven.csv", ":11:1: non-uniform sampling: step 0.025 s, nominal 0.02 s (tolerance 1%)", r});
  }
  for (const Bad& b : bad) {
    const std::string path = f.out.str(b.name), view = f.out.str("view.csv");
    write_text(path, text_of(b.rows));
    const std::string reason = train_error(path);
    INFO(b.name << ": train says " << reason);
    CHECK(reason.find(path + b.says) == 0);
    for (const std::string& cmd : {"view " + path + " -o " + view, "score " + path + " --demos " + f.dir.str(),
                                   "view " + f.dir.str("demo1.csv") + " --reference " + path + " -o " + view}) {
      const RunResult r = run_bipose(cmd);
      INFO(cmd << ": " << r.err);
      CHECK(r.code == 2);
      CHECK(r.err.find(reason) != std::string::npos);  // the very reason train gives
      CHECK(std::count(r.err.begin(), r.err.end(), '\n') == 1);
      CHECK(r.out.empty());
      CHECK_FALSE(fs::exists(view));
    }
    // The same file among the demonstrations score compares with.
    TempDir group("readers_group");
    fs::copy_file(f.dir.str("demo1.csv"), group.str("demo1.csv"));
    fs::copy_file(path, group.str("bad.csv"));
    const RunResult r = run_bipose("score " + f.dir.str("demo1.csv") + " --demos " + group.str());
    CHECK(r.code == 2);
    CHECK(r.err.find(group.str("bad.csv") + b.says) != std::string::npos);
  }
}

TEST_CASE("the pose reader: attractor blocks by the same quaternion rule, renormalised with a warning, t from 0",
          "[hostile][readers]") {
  Demos f;
  auto rows = cells_of(f.demo0());
  // A sim-log-like file: the demonstration columns, an attractor block, a word column.
  const char* att[7] = {"l_att_px", "l_att_py", "l_att_pz", "l_att_qw", "l_att_qx", "l_att_qy", "l_att_qz"};
  for (std::size_t i = 0; i < rows.size(); ++i) {
    for (int k = 0; k < 7; ++k) rows[i].push_back(i == 0 ? att[k] : rows[i][std::size_t(1 + k)]);
    rows[i].push_back(i == 0 ? "status" : "ok");
  }
  rows[3][std::size_t(column(rows, "l_att_qw"))] = fmt(1.0005 * std::stod(rows[3][std::size_t(column(rows, "l_att_qw"))]));
  const std::string path = f.out.str("log.csv");
  write_text(path, text_of(rows));
  Warnings w;
  const ColumnFile c = read_columns(path, w);
  CHECK(c.pose_file);
  REQUIRE(w.size() == 1);
  CHECK(w[0] == path + ": renormalised 1 quaternion(s) with a norm within 1e-3 of 1 (first at line 4)");
  CHECK(c.num.at("t")[0] == 0.0);  // time from the first row, as train takes it
  CHECK(c.num.at("t")[1] == Approx(0.02).margin(1e-12));
  for (std::size_t r = 0; r < c.rows; ++r) {
    double n2 = 0;
    for (const char* q : {"l_att_qw", "l_att_qx", "l_att_qy", "l_att_qz"}) n2 += std::pow(c.num.at(q)[r], 2);
    CHECK(std::sqrt(n2) == Approx(1.0).margin(1e-12));
  }
  CHECK(c.text.at("status")[0] == "ok");
  // The same rule from text, as a port reads a log from a stream; the log's clock is kept in t0.
  Warnings w_file, w_text;
  const BimanualDemo from_file = load_bimanual_csv(path, w_file, 1);
  const BimanualDemo from_text = parse_bimanual_csv(path, read_text(path), w_text);
  CHECK(from_text.t == from_file.t);
  CHECK(from_text.t == c.num.at("t"));
  CHECK(from_text.t0 == Approx(0.5));
  CHECK(w_text == w_file);
  CHECK_THROWS_WITH(parse_bimanual_csv("log", "t,l_px\n0,1\n", w_text), "log:1: missing column 'l_py'");
  const RunResult ok = run_bipose("view " + path + " -o " + f.out.str("v.csv"));
  INFO(ok.err);
  CHECK(ok.code == 0);
  CHECK(ok.err.find("bipose view: warning: " + path + ": renormalised 1 quaternion(s)") == 0);
  // A zero attractor quaternion: refused at its w column.
  for (const char* q : {"l_att_qw", "l_att_qx", "l_att_qy", "l_att_qz"}) rows[6][std::size_t(column(rows, q))] = "0";
  write_text(path, text_of(rows));
  const RunResult r = run_bipose("view " + path + " -o " + f.out.str("v2.csv"));
  CHECK(r.code == 2);
  CHECK(r.err.find(path + ":7:" + std::to_string(column(rows, "l_att_qw") + 1) +
                   ": quaternion l_att_q has norm 0, not within 1e-3 of 1") != std::string::npos);
  CHECK_FALSE(fs::exists(f.out.str("v2.csv")));
}

TEST_CASE("score says how much of the task a log covers and meets no goal on a part of it", "[hostile][readers]") {
  Demos f(true);  // three copies of one demonstration: demo0 itself meets the goal
  const auto rows = cells_of(f.demo0());
  auto score = [&](std::size_t data_rows) {
    const std::vector<std::vector<std::string>> part(rows.begin(), rows.begin() + long(1 + data_rows));
    const std::string path = f.out.str("log" + std::to_string(data_rows) + ".csv");
    write_text(path, text_of(part));
    const RunResult r = run_bipose("score " + path + " --demos " + f.dir.str());
    INFO(r.err);
    REQUIRE(r.code == 0);
    return parse_json(r.out);
  };
  const std::size_t n = rows.size() - 1;  // 100 rows, 0 .. 1.98 s
  const Json full = score(n);
  CHECK(full["coverage"].num == 1.0);
  CHECK(full["covers_task"].b);
  CHECK(full["left_nominal_goal_met"].b);
  CHECK(full["right_nominal_goal_met"].b);
  // The last sample missing: within one step of the end, still the whole task.
  const Json almost = score(n - 1);
  CHECK(almost["covers_task"].b);
  CHECK(almost["left_nominal_goal_met"].b);
  // 20 ms of a 2 s task (the goal was met on it), and two steps short of the end.
  for (const std::size_t m : {std::size_t(2), n - 2}) {
    const Json part = score(m);
    INFO(m << " rows");
    CHECK(part["coverage"].num == Approx(double(m - 1) / double(n - 1)));
    CHECK_FALSE(part["covers_task"].b);
    CHECK_FALSE(part["left_nominal_goal_met"].b);
    CHECK_FALSE(part["right_nominal_goal_met"].b);
    CHECK(part["left_to_mean_rmse_m"].num == Approx(0.0).margin(1e-9));  // what it covers, it tracks
  }
}

TEST_CASE("generic frames written for another D are refused with the columns that do not fit", "[hostile][readers]") {
  TempDir d("readers_generic");
  // samples.csv lost x2: D = 2; frames.csv still has the D = 3 columns.
  std::string s = "demo,t,x1\n";
  for (int m = 0; m < 2; ++m)
    for (int i = 0; i < 6; ++i) s += std::to_string(m) + "," + fmt(0.1 * i) + "," + fmt(std::sin(0.3 * i + m)) + "\n";
  write_text(d.str("samples.csv"), s);
  const std::string f3 = "demo,step,frame,A00,A01,A02,A10,A11,A12,A20,A21,A22,b0,b1,b2\n"
                         "0,-1,0,1,0,0,0,1,0,0,0,1,0,0,0\n1,-1,0,1,0,0,0,1,0,0,0,1,0,0,0\n";
  write_text(d.str("frames.csv"), f3);
  const std::string says = d.str("frames.csv") + ":1:6: columns 'A02', 'A12', 'A20', 'A21', 'A22', 'b2' do not fit "
                                                 "frames of D = 2 (the variables of " + d.str("samples.csv") + ": t, x1)";
  CHECK_THROWS_WITH(load_generic(d.str("samples.csv"), d.str("frames.csv")), Catch::StartsWith(says));
  const RunResult t = run_bipose("train --generic " + d.str("samples.csv") + " " + d.str("frames.csv") +
                                 " --states 1 --quiet -o " + d.str("m.bpm"));
  CHECK(t.code == 2);
  CHECK(t.err.find(says) != std::string::npos);
  CHECK_FALSE(fs::exists(d.str("m.bpm")));
  // Any other column that is not a key, an A or a b of D variables.
  write_text(d.str("frames.csv"), "demo,step,frame,A00,A01,A10,A11,b0,b1,note\n0,-1,0,1,0,0,1,0,0,x\n1,-1,0,1,0,0,1,0,0,y\n");
  CHECK_THROWS_WITH(load_generic(d.str("samples.csv"), d.str("frames.csv")),
                    Catch::StartsWith(d.str("frames.csv") + ":1:10: column 'note' does not fit frames of D = 2"));
  // The right columns train.
  write_text(d.str("frames.csv"), "demo,step,frame,A00,A01,A10,A11,b0,b1\n0,-1,0,1,0,0,1,0,0\n1,-1,0,1,0,0,1,0,0\n");
  CHECK(load_generic(d.str("samples.csv"), d.str("frames.csv")).P == 1);
  // The reproduction frames of regress by the same rule (the model's D = 2).
  write_text(d.str("in.csv"), "t\n0.1\n");
  write_text(d.str("rf.csv"), "step,frame,A00,A01,A02,A10,A11,A12,A20,A21,A22,b0,b1,b2\n-1,0,1,0,0,0,1,0,0,0,1,0,0,0\n");
  CHECK_THROWS_WITH(load_repro(d.str("in.csv"), d.str("rf.csv"), 2, 1),
                    Catch::StartsWith(d.str("rf.csv") + ":1:5: columns 'A02', 'A12', 'A20', 'A21', 'A22', 'b2' do not "
                                                        "fit frames of D = 2 (the model's)"));
  // D > 10, read by position: a D = 12 frames file for D = 11 samples.
  const int D = 12;
  std::string s11 = "demo,t";
  for (int i = 1; i < D - 1; ++i) s11 += ",y" + std::to_string(i);
  s11 += "\n";
  for (int m = 0; m < 2; ++m)
    for (int n = 0; n < 3; ++n) {
      s11 += std::to_string(m) + "," + fmt(0.1 * n);
      for (int i = 1; i < D - 1; ++i) s11 += "," + fmt(std::sin(0.1 * n * i + m));
      s11 += "\n";
    }
  write_text(d.str("s11.csv"), s11);
  std::string h = "demo,step,frame", row = "0,-1,0";
  for (int r = 0; r < D; ++r)
    for (int c = 0; c < D; ++c) h += ",A" + std::to_string(r) + std::to_string(c), row += r == c ? ",1" : ",0";
  for (int i = 0; i < D; ++i) h += ",b" + std::to_string(i), row += ",0";
  write_text(d.str("f12.csv"), h + "\n" + row + "\n");
  const int need = 3 + 11 * 11 + 11;  // 135: columns 136..159 do not fit
  CHECK_THROWS_WITH(load_generic(d.str("s11.csv"), d.str("f12.csv")),
                    Catch::StartsWith(d.str("f12.csv") + ":1:" + std::to_string(need + 1) + ": columns ") &&
                        Catch::Contains("(24 in all) do not fit frames of D = 11"));
}

TEST_CASE("one rule for the names of demonstrations: *.csv with a stem, hidden files never", "[hostile][readers]") {
  CHECK(demonstration_name("a.csv") == 1);
  CHECK(demonstration_name("a.b.csv") == 1);
  CHECK(demonstration_name("a.CSV") == -1);
  CHECK(demonstration_name("a.Csv") == -1);
  for (const char* none : {".csv", ".a.csv", "._a.csv", ".A.CSV", "csv", "a.csv.bak", "a_csv", ""})
    CHECK(demonstration_name(none) == 0);
  TempDir d("readers_hidden");
  write_text(d.str("a.csv"), synth_demo_csv(0, SynthOptions{1.0, 100.0}));
  write_text(d.str(".csv"), "junk\n");  // was skipped, while .a.csv was read
  write_text(d.str(".a.csv"), std::string("\0\x05\x16\x07", 4));  // a macOS resource fork, say
  write_text(d.str("._a.csv"), std::string("\0\x05\x16\x07", 4));
  const std::vector<std::string> files = demonstration_files(d.str());
  REQUIRE(files.size() == 1);
  CHECK(files[0] == d.str("a.csv"));
  Warnings w;
  CHECK(load_bimanual_dir(d.str(), w).size() == 1);
  TempDir out("readers_hidden_out");
  RunResult r = run_bipose("train " + d.str() + " --states 2 --quiet -o " + out.str("m.bpm"));
  INFO(r.err);
  CHECK(r.code == 0);
  r = run_bipose("score " + d.str("a.csv") + " --demos " + d.str());
  CHECK(r.code == 0);
  // Only hidden ones: none, and the message says why.
  fs::remove(d.str("a.csv"));
  r = run_bipose("score " + d.str(".a.csv") + " --demos " + d.str());
  CHECK(r.code == 2);
  CHECK(r.err.find(d.str() + ": no demonstration files (*.csv) (3 hidden file(s) named like one: names starting with "
                               "'.' are not read)") != std::string::npos);
}
