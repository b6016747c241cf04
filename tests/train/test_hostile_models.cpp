// Hostile input to the tools (models): see docs/reliability.md, "Careless and hostile input to the tools".
#include <catch2/catch.hpp>

#include <set>

#include "bipose/core/model_file.hpp"
#include "bipose/train/csv.hpp"
#include "bipose/train/generic.hpp"
#include "bipose/train/model_io.hpp"
#include "bipose/train/relevance.hpp"
#include "bipose/train/reproduce.hpp"
#include "train_helpers.hpp"

using namespace train_test;
namespace tr = bipose::train;

namespace {
// A small trained bimanual model (4 demonstrations of 4 s at 50 Hz, K = 3, 2 EM iterations).
struct Trained {
  TempDir demos{"hm_demos"};
  TempDir out{"hm_out"};
  std::string model = out.str("m.bin");
  std::string bytes;
  Trained() {
    write_synth_demos(demos.str(), 4, SynthOptions{4.0, 50.0, false});
    const RunResult r = run_bipose("train " + demos.str() + " -o " + model + " --quiet --states 3 --max-iter 2");
    INFO(r.err);
    REQUIRE(r.code == 0);
    bytes = read_text(model);
  }
};

std::vector<std::uint8_t> to_vec(const std::string& s) { return std::vector<std::uint8_t>(s.begin(), s.end()); }
std::string recrc(std::vector<std::uint8_t> b) {
  bipose::detail::put_u32(b.data() + b.size() - 4, bipose::crc32(b.data(), b.size() - 4));
  return std::string(b.begin(), b.end());
}
// Byte offset of mu[j][k][d] (float64 payload) and sigma[j][k][r][c].
std::size_t mean_at(const bipose::ModelInfo& in, int j, int k, int d) {
  return bipose::kModelHeaderSize + std::size_t(in.D) * bipose::kVarNameLen +
         8 * (std::size_t(in.K) + (std::size_t(j) * in.K + std::size_t(k)) * in.D + std::size_t(d));
}
std::size_t sigma_at(const bipose::ModelInfo& in, int j, int k, int r, int c) {
  const std::size_t D = in.D, K = in.K, P = in.P;
  return bipose::kModelHeaderSize + D * bipose::kVarNameLen +
         8 * (K + P * K * D + ((std::size_t(j) * K + std::size_t(k)) * D + std::size_t(r)) * D + std::size_t(c));
}
// Every state's time mean moved by dt, in every frame.
std::string shift_time(const std::string& bytes, double dt) {
  std::vector<std::uint8_t> v = to_vec(bytes);
  const tr::HostModel h = tr::parse_model("m", v);
  for (int j = 0; j < h.info.P; ++j)
    for (int k = 0; k < h.info.K; ++k) {
      const std::size_t o = mean_at(h.info, j, k, 0);
      bipose::detail::put_f64(v.data() + o, bipose::detail::get_f64(v.data() + o) + dt);
    }
  return recrc(v);
}
std::vector<std::string> lines(const std::string& s) {
  std::vector<std::string> out;
  std::istringstream in(s);
  for (std::string l; std::getline(in, l);) out.push_back(l);
  return out;
}
std::vector<std::string> fields(const std::string& line) {
  std::vector<std::string> out;
  std::istringstream in(line);
  for (std::string f; std::getline(in, f, ',');) out.push_back(f);
  return out;
}
// A generic model with P frames and the given names (frame-local identity-like covariances).
tr::TPGMM generic_model(const std::vector<std::string>& vars, int K, int P) {
  const int D = int(vars.size());
  tr::TPGMM m = tr::TPGMM::zeros(D, K, P);
  m.vars = vars;
  m.reg = 1e-4;
  for (int k = 0; k < K; ++k) m.priors[std::size_t(k)] = 1.0 / K;
  for (int j = 0; j < P; ++j)
    for (int k = 0; k < K; ++k) {
      m.m(j, k)[0] = 1.0 + 2.0 * k;
      for (int d = 1; d < D; ++d) m.m(j, k)[d] = 0.1 * (d + j);
      m.s(j, k) = Eigen::MatrixXd::Identity(D, D) * (1e-2 * (1 + j + k));
      m.s(j, k)(0, 0) = 0.25;
    }
  return m;
}
bipose::ModelInfo generic_info() {
  bipose::ModelInfo info;
  info.schema = bipose::Schema::generic;
  return info;
}
}  // namespace

TEST_CASE("frame relevance and gain profile: rows bounded, times inside the trained range", "[hostile][models]") {
  Trained f;
  const tr::HostModel h = tr::parse_model("m", to_vec(f.bytes));
  const bipose::InputRange<double> range = tr::trained_range(h.gmm);
  auto check_times = [](const std::string& csv, double begin, double end) {
    const auto ls = lines(csv);
    REQUIRE(ls.size() >= 2);
    CHECK(ls.size() - 1 <= tr::kMaxProfileRows);
    for (std::size_t i = 1; i < ls.size(); ++i) {
      const double t = std::stod(fields(ls[i])[0]);
      if (!(t >= begin - 1e-5 * std::max(1.0, std::fabs(begin)) && t <= end + 1e-5 * std::max(1.0, std::fabs(end))))
        FAIL_CHECK("row " << i << ": t = " << t << " outside [" << begin << ", " << end << "]");
    }
    return ls.size() - 1;
  };

  SECTION("the finest step over a trained model: every row, no warning") {
    const RunResult r = run_bipose("inspect " + f.model + " --frame-relevance csv --step 0.001");
    REQUIRE(r.code == 0);
    CHECK(r.err.empty());
    const std::size_t n = check_times(r.out, range.begin, range.end);
    CHECK(n == std::size_t(std::floor(range.end / 0.001) - std::ceil(range.begin / 0.001) + 1));
  }
  SECTION("a range that excludes 0: rows from the range, not from 0") {
    const std::string shifted = f.out.str("late.bin");
    write_text(shifted, shift_time(f.bytes, 1000.0));
    for (const char* what : {"--frame-relevance csv", "--gain-profile csv"}) {
      const RunResult r = run_bipose("inspect " + shifted + " " + what);
      INFO(what << ": " << r.err);
      REQUIRE(r.code == 0);
      const std::size_t n = check_times(r.out, range.begin + 1000.0, range.end + 1000.0);
      CHECK(n > 10);
      CHECK(std::stod(fields(lines(r.out)[1])[0]) >= 1000.0);
    }
  }
  SECTION("a range far from 0: every row prints its own time") {
    const std::string far = f.out.str("far.bin");
    write_text(far, shift_time(f.bytes, 1e5));
    const RunResult r = run_bipose("inspect " + far + " --frame-relevance csv");
    REQUIRE(r.code == 0);
    const auto ls = lines(r.out);
    std::set<std::string> t;
    for (std::size_t i = 1; i < ls.size(); ++i) t.insert(fields(ls[i])[0]);
    CHECK(t.size() == ls.size() - 1);
    CHECK(tr::format_times({0.0, 0.05, 0.15}) == std::vector<std::string>{"0", "0.05", "0.15"});
  }
  SECTION("a range of 10^5 s: the step is widened to the row cap, and the tool says so") {
    // One state's time variance 1e10 s^2 (range +-1.7e5 s): 7 million rows at the default step.
    std::vector<std::uint8_t> v = to_vec(f.bytes);
    for (int j = 0; j < h.info.P; ++j) bipose::detail::put_f64(v.data() + sigma_at(h.info, j, 0, 0, 0), 1e10);
    const std::string wide = f.out.str("wide.bin");
    write_text(wide, recrc(v));
    const tr::HostModel hw = tr::parse_model("wide", to_vec(read_text(wide)));
    const bipose::InputRange<double> rw = tr::trained_range(hw.gmm);
    REQUIRE(rw.end - rw.begin > 1e5);
    for (const char* fmt : {"csv", "json"}) {
      const RunResult r = run_bipose("inspect " + wide + " --frame-relevance " + fmt);
      INFO(r.err);
      REQUIRE(r.code == 0);
      CHECK(r.err.find("bipose inspect: warning: --step 0.05 s would give more than " +
                       std::to_string(tr::kMaxProfileRows) + " rows") != std::string::npos);
      CHECK(r.err.find("step widened to ") != std::string::npos);
      if (std::string(fmt) == "csv") {
        CHECK(check_times(r.out, rw.begin, rw.end) >= tr::kMaxProfileRows - 1);
      } else {
        const Json js = parse_json(r.out);
        CHECK(js["t"].arr.size() <= tr::kMaxProfileRows);
        CHECK(js["t"].arr.size() >= tr::kMaxProfileRows - 1);
      }
    }
    // The gain profile ticks the runtime at the step: one wider than the policy's period is refused.
    const RunResult g = run_bipose("inspect " + wide + " --gain-profile csv");
    CHECK(g.code == 2);
    CHECK(g.err.find("the variable-gain policy refuses that period") != std::string::npos);
    CHECK(g.out.empty());
  }
  SECTION("the library: the same bounds") {
    const tr::ProfileTimes p = tr::profile_times(h.gmm, 0.05);
    CHECK_FALSE(p.widened);
    CHECK(p.t.front() >= range.begin);
    CHECK(p.t.back() <= range.end);
    CHECK_THROWS_WITH(tr::profile_times(h.gmm, 1e-9), Catch::Contains("time step must be in"));
    // A range narrower than the step: its centre alone.
    const tr::ProfileTimes c = tr::profile_times(generic_model({"t", "x1"}, 1, 1), 10.0);
    REQUIRE(c.t.size() == 1);
    CHECK(c.t[0] == Approx(1.0));
  }
  const RunResult help = run_bipose("inspect --help");
  CHECK(help.out.find("multiples of DT inside the trained range") != std::string::npos);
  CHECK(help.out.find("most " + std::to_string(tr::kMaxProfileRows)) != std::string::npos);
}

TEST_CASE("frame relevance: every frame and block name is unique (generic P >= 2, repeated stems)",
          "[hostile][models]") {
  TempDir d("hm_names");
  const std::string model = d.str("g.bin");
  // Stems x, y, x: the third block would repeat the first's name.
  tr::save_model(model, generic_model({"t", "x1", "y1", "x2"}, 2, 3), generic_info());
  const RunResult c = run_bipose("inspect " + model + " --frame-relevance csv");
  INFO(c.err);
  REQUIRE(c.code == 0);
  const std::vector<std::string> head = fields(lines(c.out)[0]);
  CHECK(head == std::vector<std::string>{"t", "w_x_generic0", "w_x_generic1", "w_x_generic2", "w_y_generic0",
                                         "w_y_generic1", "w_y_generic2", "w_x_3_generic0", "w_x_3_generic1",
                                         "w_x_3_generic2"});
  CHECK(std::set<std::string>(head.begin(), head.end()).size() == head.size());
  const RunResult j = run_bipose("inspect " + model + " --frame-relevance json");
  REQUIRE(j.code == 0);
  const Json js = parse_json(j.out);  // a map: a repeated key would be one entry
  CHECK(js["frames"].arr.size() == 3);
  REQUIRE(js["weight"].obj.size() == 3);
  for (const auto& [block, w] : js["weight"].obj) CHECK(w.obj.size() == 3);
  CHECK(js["weight"]["x_3"]["generic2"].arr.size() == js["t"].arr.size());
  const RunResult t = run_bipose("inspect " + model);
  CHECK(t.out.find("P = 3 frames: generic0 generic1 generic2") != std::string::npos);

  SECTION("the shipped pbdlib example (skipped without ../shared)") {
    if (!fs::exists(pbdlib_dir() + "/samples.csv")) return;
    const std::string pm = d.str("pbd.bin");
    const RunResult r = run_bipose("train --generic " + pbdlib_dir() + "/samples.csv " + pbdlib_dir() +
                                   "/frames.csv -o " + pm + " --quiet --states 2 --max-iter 2");
    INFO(r.err);
    REQUIRE(r.code == 0);
    const RunResult pc = run_bipose("inspect " + pm + " --frame-relevance csv");
    REQUIRE(pc.code == 0);
    const std::vector<std::string> ph = fields(lines(pc.out)[0]);
    CHECK(ph.size() > 2);
    CHECK(std::set<std::string>(ph.begin(), ph.end()).size() == ph.size());
    const Json pj = parse_json(run_bipose("inspect " + pm + " --frame-relevance json").out);
    for (const auto& [block, w] : pj["weight"].obj) CHECK(w.obj.size() == pj["frames"].arr.size());
  }
}

TEST_CASE("crafted model files: a mean the runtime cannot use is refused by every tool", "[hostile][models]") {
  Trained f;
  const tr::HostModel h = tr::parse_model("m", to_vec(f.bytes));
  struct Case {
    const char* what;
    int frame, state, var;
    double value;
  };
  const Case cases[] = {{"time mean 7e38", 0, 0, 0, 7e38},
                        {"time mean -2e12", 1, 2, 0, -2e12},
                        {"position mean 1e13 (frame 1)", 1, 1, 2, 1e13}};
  for (const Case& c : cases) {
    std::vector<std::uint8_t> v = to_vec(f.bytes);
    bipose::detail::put_f64(v.data() + mean_at(h.info, c.frame, c.state, c.var), c.value);
    const std::string bad = f.out.str("bad.bin");
    write_text(bad, recrc(v));
    for (const std::string& cmd : {"inspect " + bad, "inspect --json " + bad, "inspect --frame-relevance csv " + bad,
                                  "regress " + bad + " --poses " + f.demos.str("demo0.csv") + " -o " + f.out.str("r.csv"),
                                  "export " + bad + " --cpp " + f.out.str("x.cpp")}) {
      const RunResult r = run_bipose(cmd);
      INFO(c.what << ": " << cmd << ": " << r.err);
      CHECK(r.code == 2);
      CHECK(r.err.find("not a valid bipose model (mean_out_of_range)") != std::string::npos);
      CHECK(r.out.empty());
    }
    CHECK_FALSE(fs::exists(f.out.str("r.csv")));
    CHECK_FALSE(fs::exists(f.out.str("x.cpp")));
  }
}

TEST_CASE("variable names that cannot round-trip through CSV, JSON or C++ comments are refused",
          "[hostile][models]") {
  TempDir d("hm_vars");
  const std::vector<std::string> bad = {"a,b", "a b", "a\"b", "a\\", "a;b", "#a"};
  SECTION("the writer names the variable") {
    for (const std::string& name : bad) {
      INFO(name);
      CHECK_THROWS_WITH(tr::model_bytes(generic_model({"t", "x1", name}, 1, 1), generic_info()),
                        Catch::Contains("variable 2 name '" + name + "' has the byte"));
    }
    CHECK_NOTHROW(tr::model_bytes(generic_model({"t", "x[0]", "y.1-b"}, 1, 1), generic_info()));
  }
  SECTION("a crafted file: every tool refuses it (bad_var_name)") {
    std::vector<std::uint8_t> v = tr::model_bytes(generic_model({"t", "ab", "c"}, 1, 1), generic_info());
    v[bipose::kModelHeaderSize + bipose::kVarNameLen] = 'a';
    v[bipose::kModelHeaderSize + bipose::kVarNameLen + 1] = ',';
    v.resize(v.size());
    const std::string path = d.str("comma.bin");
    write_text(path, recrc(v));
    write_text(d.str("in.csv"), "t\n1\n2\n");
    write_text(d.str("fr.csv"), "step,frame,A00,A01,A02,A10,A11,A12,A20,A21,A22,b0,b1,b2\n-1,0,1,0,0,0,1,0,0,0,1,0,0,0\n");
    for (const std::string& cmd : {"inspect " + path, "inspect --json " + path,
                                  "regress " + path + " --input " + d.str("in.csv") + " --frames " + d.str("fr.csv"),
                                  "export " + path + " --cpp " + d.str("x.cpp")}) {
      const RunResult r = run_bipose(cmd);
      INFO(cmd << ": " << r.err);
      CHECK(r.code == 2);
      CHECK(r.err.find("not a valid bipose model (bad_var_name)") != std::string::npos);
      CHECK(r.out.empty());
    }
  }
  SECTION("the generic loader names the column") {
    for (const std::string& name : {std::string("x 1"), std::string("\"x\""), std::string("x\\")}) {
      std::string s = "demo,t," + name + ",x2\n";
      for (int n = 0; n < 20; ++n) s += "0," + fmt(0.01 * n) + "," + fmt(std::sin(0.1 * n)) + "," + fmt(0.2 * n) + "\n";
      write_text(d.str("s.csv"), s);
      write_text(d.str("f.csv"), "demo,step,frame,A00,A01,A02,A10,A11,A12,A20,A21,A22,b0,b1,b2\n"
                                 "0,-1,0,1,0,0,0,1,0,0,0,1,0,0,0\n");
      INFO(name);
      CHECK_THROWS_WITH(tr::load_generic(d.str("s.csv"), d.str("f.csv")),
                        Catch::Contains(d.str("s.csv") + ":1:3: variable name '" + name + "' has the byte"));
    }
  }
}
