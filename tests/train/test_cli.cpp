// The built `bipose` binary end to end: train (bimanual and generic), inspect,
// regress, determinism, progress lines, BIC table, gain flags, refusals, and
// where the tools write (symbolic links, special files, inputs, failures).
#include <sys/resource.h>
#include <sys/stat.h>

#include <catch2/catch.hpp>

#include "bipose/core/columns.hpp"
#include "bipose/core/order.hpp"
#include "bipose/core/status.hpp"
#include "bipose/train/bimanual.hpp"
#include "bipose/train/csv.hpp"
#include "bipose/train/files.hpp"
#include "bipose/train/model_io.hpp"
#include "bipose/train/reproduce.hpp"
#include "train_helpers.hpp"

using namespace bipose::train;
using namespace train_test;

namespace {
// Four 4 s demonstrations at 50 Hz: small enough for quick CLI tests.
struct Fixture {
  TempDir demos{"cli_demos"};
  TempDir out{"cli_out"};
  Fixture() { write_synth_demos(demos.str(), 4, SynthOptions{4.0, 50.0, false}); }
  RunResult train(const std::string& model, const std::string& flags = "--quiet") {
    return run_bipose("train " + demos.str() + " -o " + out.str(model) + " " + flags);
  }
};
}  // namespace

TEST_CASE("bipose train on a bimanual directory, then inspect", "[train][cli]") {
  Fixture f;
  const RunResult r = f.train("m.bin", "--states 6");
  INFO(r.err);
  REQUIRE(r.code == 0);
  CHECK(r.err.find("em: iter   1  avg-loglik ") != std::string::npos);  // progress on stderr
  CHECK(r.err.find("em: iter   2  avg-loglik ") != std::string::npos);
  CHECK(r.err.find("change ") != std::string::npos);
  CHECK(r.out.empty());
  const RunResult i = run_bipose("inspect " + f.out.str("m.bin"));
  REQUIRE(i.code == 0);
  CHECK(i.out.find("schema bimanual") != std::string::npos);
  CHECK(i.out.find("K = 6 states, P = 2 frames: partner object") != std::string::npos);
  const RunResult j = run_bipose("inspect " + f.out.str("m.bin") + " --json");
  REQUIRE(j.code == 0);
  const Json js = parse_json(j.out);
  CHECK(js["D"].num == 15);
  CHECK(js["K"].num == 6);
  CHECK(js["P"].num == 2);
  CHECK(js["vars"].arr.size() == 15);
  CHECK(js["vars"][4].str == "l_att_qw");
  CHECK(js["mu"].arr.size() == 2);
  CHECK(js["mu"][1].arr.size() == 6);
  CHECK(js["mu"][1][5].arr.size() == 15);
  CHECK(js["sigma"][0][0][14].arr.size() == 15);
  CHECK(js["quat_start"][1].num == 11);
  CHECK(js["gains"]["left"]["kp"][0].num == 500);
  CHECK(js["gains"]["right"]["kv"][2].num == 35);
  double ps = 0.0;
  for (const auto& p : js["priors"].arr) ps += p.num;
  CHECK(ps == Approx(1.0));
}

TEST_CASE("quiet flag silences progress, determinism: byte-identical model files", "[train][cli][determinism]") {
  Fixture f;
  REQUIRE(f.train("a.bin", "--quiet --states 5").code == 0);
  const RunResult b = f.train("b.bin", "--quiet --states 5");
  REQUIRE(b.code == 0);
  CHECK(b.err.empty());
  CHECK(read_text(f.out.str("a.bin")) == read_text(f.out.str("b.bin")));
  REQUIRE(f.train("c.bin", "--quiet --states 5 --init kmeans --seed 7").code == 0);
  REQUIRE(f.train("d.bin", "--quiet --states 5 --init kmeans --seed 7").code == 0);
  CHECK(read_text(f.out.str("c.bin")) == read_text(f.out.str("d.bin")));
  // Sign-flipped quaternions in the demonstrations: the very same model.
  TempDir flipped("cli_flip");
  write_synth_demos(flipped.str(), 4, SynthOptions{4.0, 50.0, true});
  REQUIRE(run_bipose("train " + flipped.str() + " -o " + f.out.str("e.bin") + " --quiet --states 5").code == 0);
  CHECK(read_text(f.out.str("a.bin")) == read_text(f.out.str("e.bin")));
}

TEST_CASE("bipose regress on a bimanual model: columns, unit quaternions, sign invariance", "[train][cli]") {
  Fixture f;
  REQUIRE(f.train("m.bin", "--quiet --states 8").code == 0);
  const std::string poses = f.demos.str("demo1.csv");
  for (const char* order : {"product-then-gmr", "gmr-then-product"}) {
    const RunResult r = run_bipose("regress " + f.out.str("m.bin") + " --poses " + poses + " --order " + order + " -o " +
                                   f.out.str("r.csv"));
    INFO(r.err);
    REQUIRE(r.code == 0);
    const CsvTable t = CsvTable::read(f.out.str("r.csv"));
    CHECK(t.header() == bimanual_vars());
    CHECK(t.rows() == 200);
    // Open-loop reproduction of a training demonstration stays near its attractors.
    Warnings w;
    std::vector<BimanualDemo> demos = load_bimanual_dir(f.demos.str(), w);
    HemisphereRefs refs;
    preprocess_bimanual(demos, BimanualOptions{}, refs, w);
    const Eigen::MatrixXd xi = attractor_samples(demos[1], BimanualOptions{}, refs);
    double pos_err = 0.0;
    for (std::size_t n = 0; n < t.rows(); ++n) {
      Eigen::Vector4d ql, qr;
      for (int c = 0; c < 4; ++c) {
        ql[c] = t.number(n, 4 + c);
        qr[c] = t.number(n, 11 + c);
      }
      CHECK(ql.norm() == Approx(1.0).epsilon(1e-12));
      CHECK(qr.norm() == Approx(1.0).epsilon(1e-12));
      for (int c = 0; c < 3; ++c) pos_err = std::max(pos_err, std::fabs(t.number(n, 1 + c) - xi(1 + c, Eigen::Index(n))));
    }
    CHECK(pos_err < 0.05);
  }
  // The same poses with flipped quaternion signs give the same output.
  const RunResult a = run_bipose("regress " + f.out.str("m.bin") + " --poses " + poses);
  TempDir fl("cli_flip2");
  write_text(fl.str("p.csv"), synth_demo_csv(1, SynthOptions{4.0, 50.0, true}));
  const RunResult b = run_bipose("regress " + f.out.str("m.bin") + " --poses " + fl.str("p.csv"));
  REQUIRE(a.code == 0);
  REQUIRE(b.code == 0);
  CHECK(a.out == b.out);
}

TEST_CASE("host reproduction: library call equals the CLI, and aligns incoming quaternions", "[train][cli]") {
  Fixture f;
  REQUIRE(f.train("m.bin", "--quiet --states 4 --frames 1").code == 0);
  const HostModel m = load_model(f.out.str("m.bin"));
  CHECK(m.gmm.P == 1);
  CHECK(m.info.frame_kind[0] == bipose::FrameKind::object);
  Warnings w;
  const BimanualDemo d = load_bimanual_csv(f.demos.str("demo2.csv"), w);
  const RunResult r = run_bipose("regress " + f.out.str("m.bin") + " --poses " + f.demos.str("demo2.csv") + " -o " + f.out.str("r.csv"));
  REQUIRE(r.code == 0);
  const CsvTable t = CsvTable::read(f.out.str("r.csv"));
  for (std::size_t n = 0; n < d.size(); n += 17) {
    const Reproduction a = reproduce_bimanual(m.gmm, m.info, d.t[n], d.left[n], d.right[n], d.object[n], bipose::ReproductionOrder::product_then_gmr);
    bipose::Pose<double> l = d.left[n], rr = d.right[n], o = d.object[n];
    l.q = -l.q;
    o.q = -o.q;
    const Reproduction b = reproduce_bimanual(m.gmm, m.info, d.t[n], l, rr, o, bipose::ReproductionOrder::product_then_gmr);
    CHECK((a.mu - b.mu).cwiseAbs().maxCoeff() == 0.0);
    for (int c = 0; c < 14; ++c) CHECK(std::fabs(t.number(n, 1 + c) - a.mu[c]) < 1e-15 * (1 + std::fabs(a.mu[c])));
  }
}

TEST_CASE("regress past the trained time range: rows clamped as the runtime does, counted on stderr",
          "[train][cli][time_range]") {
  Fixture f;
  REQUIRE(f.train("m.bin", "--quiet --states 4").code == 0);
  // demo0 (0..3.98 s at 50 Hz), then 8 s more holding its last pose.
  const std::string demo = read_text(f.demos.str("demo0.csv"));
  std::vector<std::string> lines;
  for (std::size_t a = 0, b; a < demo.size(); a = b + 1) {
    b = demo.find('\n', a);
    if (b == std::string::npos) b = demo.size();
    if (b > a) lines.push_back(demo.substr(a, b - a));
  }
  const std::string last = lines.back();
  const std::string rest = last.substr(last.find(','));
  const double t_file = std::stod(last.substr(0, last.find(',')));
  const double t_last = t_file - std::stod(lines[1].substr(0, lines[1].find(',')));  // time is relative to row 1
  std::string text = demo;
  const int extra = 400;
  for (int n = 1; n <= extra; ++n) text += fmt(t_file + 0.02 * n) + rest + "\n";
  write_text(f.out.str("long.csv"), text);
  const HostModel m = load_model(f.out.str("m.bin"));
  const bipose::InputRange<double> range = trained_range(m.gmm);
  CHECK(range.begin == Approx(-0.01).margin(1e-3));
  CHECK(range.end == Approx(t_last + 0.01).margin(1e-3));
  for (const char* order : {"product-then-gmr", "gmr-then-product"}) {
    const RunResult in_range = run_bipose("regress " + f.out.str("m.bin") + " --poses " + f.demos.str("demo0.csv") +
                                          " --order " + order);
    REQUIRE(in_range.code == 0);
    CHECK(in_range.err.find("trained range") == std::string::npos);
    const RunResult r = run_bipose("regress " + f.out.str("m.bin") + " --poses " + f.out.str("long.csv") + " --order " +
                                   order + " -o " + f.out.str("r.csv"));
    INFO(r.err);
    REQUIRE(r.code == 0);
    CHECK(r.err.find("warning: " + std::to_string(extra) + " of " + std::to_string(lines.size() - 1 + extra) +
                     " row(s) outside the model's trained range of 't'") != std::string::npos);
    CHECK(r.err.find("long.csv:" + std::to_string(lines.size() + 1) + ": input") != std::string::npos);
    // Every row past the range is the end of the range: identical outputs, given t kept.
    const CsvTable t = CsvTable::read(f.out.str("r.csv"));
    REQUIRE(t.rows() == lines.size() - 1 + extra);
    const std::size_t first = lines.size() - 1;
    CHECK(t.number(t.rows() - 1, 0) == Approx(t_last + 0.02 * extra));
    double spread = 0;
    for (std::size_t n = first; n < t.rows(); ++n)
      for (int c = 1; c < 15; ++c) spread = std::max(spread, std::fabs(t.number(n, c) - t.number(first, c)));
    CHECK(spread == 0.0);
    // ... and the last in-range row is within the step's motion of it.
    double step = 0;
    for (int c = 1; c < 4; ++c) step = std::max(step, std::fabs(t.number(first, c) - t.number(first - 1, c)));
    CHECK(step < 0.01);
  }
}

TEST_CASE("a states range A:B prints the BIC table and keeps the lowest", "[train][cli]") {
  Fixture f;
  const RunResult r = f.train("m.bin", "--quiet --states 2:4");
  INFO(r.err);
  REQUIRE(r.code == 0);
  CHECK(r.out.find("states") != std::string::npos);
  CHECK(r.out.find("BIC") != std::string::npos);
  CHECK(r.out.find("<- lowest BIC") != std::string::npos);
  int rows = 0;
  for (char c : r.out) rows += c == '\n';
  CHECK(rows == 4);
  const HostModel m = load_model(f.out.str("m.bin"));
  CHECK(m.gmm.K >= 2);
  CHECK(m.gmm.K <= 4);
  CHECK(std::isfinite(m.info.bic));
}

TEST_CASE("gain flags reach the model file", "[train][cli]") {
  Fixture f;
  const RunResult r = f.train("m.bin", "--quiet --states 3 --kp-left 400 --kv-right 30,31,32 --ko-left 200 --kw-right 20");
  INFO(r.err);
  REQUIRE(r.code == 0);
  const HostModel m = load_model(f.out.str("m.bin"));
  CHECK(m.info.gains[0][0][1] == 400.0);
  CHECK(m.info.gains[1][1][0] == 30.0);
  CHECK(m.info.gains[1][1][2] == 32.0);
  CHECK(m.info.gains[0][2][2] == 200.0);
  CHECK(m.info.gains[1][3][0] == 20.0);
  CHECK(m.info.gains[1][0][0] == 250.0);  // untouched: paper default
  const RunResult bad = f.train("x.bin", "--quiet --kp-left -3");
  CHECK(bad.code != 0);
  CHECK(bad.err.find("--kp-left: -3 is outside the physical range [1, 10000] 1/s^2") != std::string::npos);
  CHECK_FALSE(fs::exists(f.out.str("x.bin")));
}

TEST_CASE("usage errors exit non-zero with one line", "[train][cli][bad]") {
  Fixture f;
  for (const std::string flags : {"--frames 3", "--init spectral", "--compat matlab", "--states 0", "--reg -1",
                                  "--max-iter 0", "--smooth 4", "--bogus"}) {
    const RunResult r = f.train("x.bin", "--quiet " + flags);
    INFO(flags << ": " << r.err);
    CHECK(r.code != 0);
    CHECK(std::count(r.err.begin(), r.err.end(), '\n') == 1);
    CHECK_FALSE(fs::exists(f.out.str("x.bin")));
  }
  const RunResult no_o = run_bipose("train " + f.demos.str());
  CHECK(no_o.code != 0);
  CHECK(no_o.err.find("missing -o") != std::string::npos);
}

TEST_CASE("inspect and regress refuse bad model files", "[train][cli][bad]") {
  Fixture f;
  REQUIRE(f.train("m.bin", "--quiet --states 3").code == 0);
  std::string bytes = read_text(f.out.str("m.bin"));
  std::string corrupt = bytes;
  corrupt[700] = static_cast<char>(corrupt[700] ^ 0x5A);
  write_text(f.out.str("bad.bin"), corrupt);
  RunResult r = run_bipose("inspect " + f.out.str("bad.bin"));
  CHECK(r.code != 0);
  CHECK(r.err.find("not a valid bipose model (crc_mismatch)") != std::string::npos);
  write_text(f.out.str("short.bin"), bytes.substr(0, 100));
  r = run_bipose("inspect " + f.out.str("short.bin") + " --json");
  CHECK(r.code != 0);
  CHECK(r.err.find("size_mismatch") != std::string::npos);
  CHECK(r.out.empty());
  write_text(f.out.str("text.bin"), "hello, world\n");
  r = run_bipose("inspect " + f.out.str("text.bin"));
  CHECK(r.code != 0);
  CHECK(r.err.find("bad_magic") != std::string::npos);
  r = run_bipose("inspect " + f.out.str("missing.bin"));
  CHECK(r.code != 0);
  CHECK(r.err.find("cannot open model file") != std::string::npos);
  r = run_bipose("regress " + f.out.str("bad.bin") + " --poses " + f.demos.str("demo0.csv") + " -o " + f.out.str("r.csv"));
  CHECK(r.code != 0);
  CHECK_FALSE(fs::exists(f.out.str("r.csv")));
  // A bimanual model wants --poses.
  r = run_bipose("regress " + f.out.str("m.bin") + " --input a.csv --frames b.csv");
  CHECK(r.code != 0);
  CHECK(r.err.find("--poses") != std::string::npos);
  r = run_bipose("regress " + f.out.str("m.bin") + " --poses " + f.demos.str("demo0.csv") + " --order sideways");
  CHECK(r.code != 0);
  CHECK(r.err.find("--order must be") != std::string::npos);
}

TEST_CASE("a failed training leaves an existing model untouched", "[train][cli][bad]") {
  Fixture f;
  REQUIRE(f.train("m.bin", "--quiet --states 3").code == 0);
  const std::string before = read_text(f.out.str("m.bin"));
  write_text(f.demos.str("zz_bad.csv"), "t,l_px\n0,1\n");
  const RunResult r = f.train("m.bin", "--quiet --states 3");
  CHECK(r.code != 0);
  CHECK(r.err.find("missing column 'l_py'") != std::string::npos);
  CHECK(read_text(f.out.str("m.bin")) == before);
  int files = 0;
  for (const auto& e : fs::directory_iterator(f.out.path)) files += e.is_regular_file();
  CHECK(files == 1);
}

TEST_CASE("states auto, tol 0, smoothing and frames 1 through the CLI", "[train][cli]") {
  Fixture f;
  RunResult r = f.train("auto.bin", "--quiet --states auto --max-iter 30");
  INFO(r.err);
  REQUIRE(r.code == 0);
  int rows = 0;
  for (char c : r.out) rows += c == '\n';
  CHECK(rows == 16);  // header + K = 1..15
  r = f.train("tol0.bin", "--quiet --states 4 --tol 0 --max-iter 13");
  REQUIRE(r.code == 0);
  CHECK(load_model(f.out.str("tol0.bin")).info.iterations == 13);
  CHECK_FALSE(load_model(f.out.str("tol0.bin")).info.em_capped);
  CHECK(r.err.find("did not converge") == std::string::npos);
  // Stopped by the cap with the tolerance unmet: a warning (also with --quiet),
  // the model's flag, and inspect's record of it.
  r = f.train("capped.bin", "--quiet --states 4 --tol 1e-300 --max-iter 7");
  REQUIRE(r.code == 0);
  CHECK(r.err.find("warning: EM did not converge: it stopped at --max-iter 7") != std::string::npos);
  CHECK(load_model(f.out.str("capped.bin")).info.iterations == 7);
  CHECK(load_model(f.out.str("capped.bin")).info.em_capped);
  r = run_bipose("inspect " + f.out.str("capped.bin") + " --json");
  CHECK(r.out.find("\"em_converged\": false") != std::string::npos);
  r = run_bipose("inspect " + f.out.str("capped.bin"));
  CHECK(r.out.find("7 EM iterations (stopped at --max-iter, not converged)") != std::string::npos);
  r = run_bipose("inspect " + f.out.str("tol0.bin") + " --json");
  CHECK(r.out.find("\"em_converged\": true") != std::string::npos);
  r = f.train("minit.bin", "--quiet --states 4 --tol 1e300 --min-iter 9");
  REQUIRE(r.code == 0);
  CHECK(load_model(f.out.str("minit.bin")).info.iterations == 10);
  r = f.train("smooth.bin", "--quiet --states 4 --smooth 11 --smooth-order 3");
  REQUIRE(r.code == 0);
  CHECK(read_text(f.out.str("smooth.bin")) != read_text(f.out.str("minit.bin")));
  r = f.train("p1.bin", "--quiet --states 4 --frames 1");
  REQUIRE(r.code == 0);
  const RunResult j = run_bipose("inspect " + f.out.str("p1.bin") + " --json");
  const Json js = parse_json(j.out);
  CHECK(js["P"].num == 1);
  CHECK(js["frame_kind"][0].str == "object");
  CHECK(js["mu"].arr.size() == 1);
}

TEST_CASE("generic training with k-means init is deterministic through the CLI", "[train][cli][determinism]") {
  if (!fs::exists(pbdlib_dir() + "/samples.csv")) {
    WARN("pbdlib data absent: skipped");
    return;
  }
  TempDir d("gen_km");
  const std::string D = pbdlib_dir();
  const std::string base = "train --generic " + D + "/samples.csv " + D + "/frames.csv --quiet --states 4 --init kmeans --seed 3 -o ";
  REQUIRE(run_bipose(base + d.str("a.bin")).code == 0);
  REQUIRE(run_bipose(base + d.str("b.bin")).code == 0);
  CHECK(read_text(d.str("a.bin")) == read_text(d.str("b.bin")));
  const RunResult r = run_bipose("regress " + d.str("a.bin") + " --input " + D + "/repro_input.csv --frames " + D + "/repro_frames.csv");
  REQUIRE(r.code == 0);
  CHECK(r.out.rfind("t,x1,x2\n", 0) == 0);
  // A generic model refuses --poses.
  const RunResult p = run_bipose("regress " + d.str("a.bin") + " --poses " + D + "/samples.csv");
  CHECK(p.code != 0);
  CHECK(p.err.find("--input FILE --frames FILE") != std::string::npos);
}

// ---- where we write (docs/reliability.md, "Where we write") ---------------

namespace {
// A model trained once per test case, for the cheap regress/export/sim runs.
struct Written : Fixture {
  std::string model;
  Written() {
    model = out.str("m.bin");
    REQUIRE(train("m.bin", "--quiet --states 3").code == 0);
  }
  RunResult regress(const std::string& o) { return run_bipose("regress " + model + " --poses " + demos.str("demo0.csv") + " -o " + o); }
};

// Files in `dir` other than `keep` (a temporary left behind shows up here).
std::vector<std::string> extra_files(const TempDir& dir, const std::vector<std::string>& keep) {
  std::vector<std::string> out;
  for (const auto& e : fs::directory_iterator(dir.path)) {
    const std::string n = e.path().filename().string();
    if (std::find(keep.begin(), keep.end(), n) == keep.end()) out.push_back(n);
  }
  return out;
}

bool have_sim() { return run_bipose("sim").err.find("unknown subcommand") == std::string::npos; }
}  // namespace

TEST_CASE("outputs: a FIFO or a directory as -o is refused, a symbolic link is written through", "[cli][output][bad]") {
  Written w;
  const std::string fifo = w.out.str("fifo");
  REQUIRE(::mkfifo(fifo.c_str(), 0644) == 0);
  RunResult r = w.regress(fifo);
  CHECK(r.code == 2);
  CHECK(r.err.find("is a FIFO; bipose writes only regular files") != std::string::npos);
  CHECK(fs::is_fifo(fifo));
  fs::create_directory(w.out.str("sub"));
  r = w.train("sub", "--quiet --states 3");
  CHECK(r.code == 2);
  CHECK(r.err.find("is a directory") != std::string::npos);
  CHECK(fs::is_directory(w.out.str("sub")));
  CHECK(run_bipose("export " + w.model + " --cpp " + w.out.str("sub") + "/").code == 2);
  // Through a link: the link stays, the file it names is replaced.
  write_text(w.out.str("real.csv"), "old\n");
  fs::create_symlink("real.csv", w.out.str("link.csv"));
  r = w.regress(w.out.str("link.csv"));
  INFO(r.err);
  CHECK(r.code == 0);
  CHECK(fs::is_symlink(w.out.str("link.csv")));
  CHECK(read_text(w.out.str("real.csv")).rfind("t,l_att_px", 0) == 0);
  // A dangling link: its target is created.
  fs::create_symlink("new.csv", w.out.str("dangling.csv"));
  CHECK(w.regress(w.out.str("dangling.csv")).code == 0);
  CHECK(fs::is_symlink(w.out.str("dangling.csv")));
  CHECK(read_text(w.out.str("new.csv")).rfind("t,l_att_px", 0) == 0);
  CHECK(extra_files(w.out, {"m.bin", "fifo", "sub", "real.csv", "link.csv", "dangling.csv", "new.csv"}).empty());
}

TEST_CASE("outputs: an output that is an input, or two outputs that are one file, are refused", "[cli][output][bad]") {
  Written w;
  const std::string demo = read_text(w.demos.str("demo0.csv"));
  const std::string model = read_text(w.model);
  // The same file under another spelling and through a hard link.
  fs::create_hard_link(w.demos.str("demo1.csv"), w.out.str("hard.csv"));
  for (const std::string& o : {w.demos.str("demo0.csv"), w.demos.str(".") + "/demo0.csv", w.out.str("hard.csv")}) {
    const RunResult r = run_bipose("train " + w.demos.str() + " -o " + o + " --quiet --states 3");
    INFO(o << ": " << r.err);
    CHECK(r.code == 2);
    CHECK(r.err.find("is the input file") != std::string::npos);
  }
  CHECK(read_text(w.demos.str("demo0.csv")) == demo);
  CHECK(read_text(w.out.str("hard.csv")) == read_text(w.demos.str("demo1.csv")));
  RunResult r = w.regress(w.demos.str("demo0.csv"));
  CHECK(r.code == 2);
  CHECK(read_text(w.demos.str("demo0.csv")) == demo);
  r = run_bipose("export " + w.model + " --cpp " + w.model);
  CHECK(r.code == 2);
  CHECK(r.err.find("is the input file") != std::string::npos);
  CHECK(read_text(w.model) == model);
  r = run_bipose("export " + w.model + " --cpp " + w.out.str("x.cpp") + " --header " + w.out.str(".") + "/x.cpp");
  CHECK(r.code == 2);
  CHECK(r.err.find("are the same file") != std::string::npos);
  CHECK_FALSE(fs::exists(w.out.str("x.cpp")));
  CHECK(extra_files(w.out, {"m.bin", "hard.csv"}).empty());
}

TEST_CASE("outputs: a missing directory is refused before any work, nothing left behind", "[cli][output][bad]") {
  Fixture f;
  const RunResult r = f.train("missing/m.bin", "--states 3");  // not --quiet: no EM line may appear
  CHECK(r.code == 2);
  CHECK(r.err.find("directory " + f.out.str("missing") + " does not exist") != std::string::npos);
  CHECK(r.err.find("em: iter") == std::string::npos);
  CHECK(std::count(r.err.begin(), r.err.end(), '\n') == 1);
  CHECK(fs::is_empty(f.out.path));
  // export checks both outputs before writing either: the .cpp stays as it was.
  REQUIRE(f.train("m.bin", "--quiet --states 3").code == 0);
  write_text(f.out.str("m.cpp"), "old");
  const RunResult e = run_bipose("export " + f.out.str("m.bin") + " --cpp " + f.out.str("m.cpp") + " --header " +
                                 f.out.str("missing/m.hpp"));
  CHECK(e.code == 2);
  CHECK(read_text(f.out.str("m.cpp")) == "old");
  CHECK(extra_files(f.out, {"m.bin", "m.cpp"}).empty());
}

TEST_CASE("outputs: a failed write (file-size limit, vanished directory) keeps every target and no temporary",
          "[cli][output][bad]") {
  TempDir d("out_fail");
  write_text(d.str("a.txt"), "old a");
  write_text(d.str("b.txt"), "old b");
  // ulimit -f: the temporary cannot be completed (SIGXFSZ must not kill us).
  std::fflush(nullptr);
  const pid_t pid = ::fork();
  if (pid == 0) {
    struct rlimit lim {4096, 4096};
    ::setrlimit(RLIMIT_FSIZE, &lim);
    try {
      write_file_atomic(d.str("a.txt"), std::string(65536, 'x'));
    } catch (const std::runtime_error& e) {
      std::_Exit(std::string(e.what()).find("File too large") != std::string::npos ? 0 : 3);
    }
    std::_Exit(4);
  }
  int status = -1;
  REQUIRE(::waitpid(pid, &status, 0) == pid);
  CHECK(WIFEXITED(status));
  CHECK(WEXITSTATUS(status) == 0);
  CHECK(read_text(d.str("a.txt")) == "old a");
  CHECK(extra_files(d, {"a.txt", "b.txt"}).empty());
  // Two outputs: the second temporary fails, so neither target is replaced.
  fs::create_directory(d.str("sub"));
  write_text(d.str("sub/c.txt"), "old c");
  OutputFiles out;
  out.add(d.str("b.txt"), "first");
  out.add(d.str("sub/c.txt"), "second");
  fs::remove_all(d.str("sub"));
  CHECK_THROWS_WITH(out.commit({"new b", "new c"}), Catch::Contains("sub/c.txt: cannot create the temporary file"));
  CHECK(read_text(d.str("b.txt")) == "old b");
  CHECK(extra_files(d, {"a.txt", "b.txt"}).empty());
  out = OutputFiles();
  out.add(d.str("a.txt"), "first");
  out.add(d.str("b.txt"), "second");
  out.commit({"new a", "new b"});
  CHECK(read_text(d.str("a.txt")) == "new a");
  CHECK(read_text(d.str("b.txt")) == "new b");
}

TEST_CASE("outputs: bipose sim writes its log like every other output", "[cli][output][bad]") {
  Written w;
  if (!have_sim()) {
    WARN("bipose built without the simulation: skipped");
    return;
  }
  const std::string log = w.out.str("log.csv");
  write_text(log, "old log\n");
  const std::string sim = bipose_bin() + " sim " + w.model + " --duration 0.05 --quiet -o " + log;
  const int st = std::system(("sh -c 'ulimit -f 8; exec " + sim + "' 2> " + w.out.str("err.txt")).c_str());
  CHECK(WIFEXITED(st));
  CHECK(WEXITSTATUS(st) == 2);
  CHECK(read_text(w.out.str("err.txt")).find("log.csv: write failed (File too large)") != std::string::npos);
  CHECK(read_text(log) == "old log\n");
  fs::remove(w.out.str("err.txt"));
  CHECK(extra_files(w.out, {"m.bin", "log.csv"}).empty());
  const RunResult r = run_bipose("sim " + w.model + " --duration 0.05 --quiet -o " + w.model);
  CHECK(r.code == 2);
  CHECK(r.err.find("is the input file") != std::string::npos);
  // A log is checked for non-finite values before it is written.
  CHECK(run_bipose("sim " + w.model + " --duration 0.05 --quiet -o " + log).code == 0);
  CHECK(first_non_finite_line(read_text(log)) == 0);
  CHECK(first_non_finite_line("t,x\n0,1\n0.1,-nan\n") == 3);
  CHECK(first_non_finite_line("t,x\n0,inf\n") == 2);
  CHECK(first_non_finite_line("t,x\n0,1e-320\n1,2\n") == 0);
  CHECK(first_non_finite_line("t,status\n0,ok\n1,time_clamped\n") == 0);
  CHECK(first_non_finite_line("t,status\n0,ok\n1,\n") == 3);
  CHECK(first_non_finite_line("t,status\n0,ok\n1,INF\n") == 3);
}

TEST_CASE("bipose schema --json prints the C++ definitions the scripts read", "[cli][schema]") {
  const RunResult r = run_bipose("schema --json");
  REQUIRE(r.code == 0);
  const Json js = parse_json(r.out);
  const Json& demo = js["columns"]["demo"];
  REQUIRE(demo.arr.size() == std::size_t(bipose::columns::kDemoCount));
  for (int i = 0; i < bipose::columns::kDemoCount; ++i) CHECK(demo[std::size_t(i)].str == bipose::columns::kDemo[i]);
  const Json& att = js["columns"]["attractor"];
  REQUIRE(att.arr.size() == std::size_t(bipose::columns::kAttractorCount));
  for (int i = 0; i < bipose::columns::kAttractorCount; ++i) CHECK(att[std::size_t(i)].str == bipose::columns::kAttractor[i]);
  CHECK(js["columns"]["stiffness"].arr.size() == std::size_t(bipose::columns::kStiffnessCount));
  CHECK(js["bimanual"]["D"].num == bipose::bimanual::D);
  CHECK(js["bimanual"]["right_quat"].num == bipose::bimanual::kRightQuat);
  double sum = 0;
  for (const Json& b : js["bimanual"]["block_sizes"].arr) sum += b.num;
  CHECK(sum == bipose::bimanual::D);
  // The block table of core/frames.hpp, as scripts read it.
  const Json& blocks = js["bimanual"]["blocks"];
  REQUIRE(blocks.arr.size() == std::size_t(bipose::bimanual::kBlockCount));
  for (int b = 0; b < bipose::bimanual::kBlockCount; ++b) {
    CHECK(blocks[std::size_t(b)]["offset"].num == bipose::bimanual::block_offset(b));
    CHECK(blocks[std::size_t(b)]["size"].num == bipose::bimanual::block_size(b));
    CHECK(blocks[std::size_t(b)]["kind"].str == bipose::bimanual::block_kind_name(bipose::bimanual::kBlocks[b].kind));
  }
  CHECK(blocks[std::size_t(bipose::bimanual::kRightQuatBlock)]["kind"].str == "quaternion");
  CHECK(js["bimanual"]["frame_kinds"]["2"][0].str == "partner");
  CHECK(js["orders"][1].str == bipose::order_name(bipose::ReproductionOrder::gmr_then_product));
  REQUIRE(js["statuses"].arr.size() == std::size_t(bipose::kStatusCount));
  for (int i = 0; i < bipose::kStatusCount; ++i)
    CHECK(js["statuses"][std::size_t(i)].str == bipose::status_name(bipose::Status(i)));
  CHECK(js["impedance_defaults"]["sigma_pos_m"].num > 0);
  CHECK(run_bipose("schema --json extra").code == 2);
}

TEST_CASE("bipose sim --runtime fixed: the fixed-point runtime in the loop, its refusals", "[cli][sim][fixed_point]") {
  Written w;
  if (!have_sim()) {
    WARN("bipose built without the simulation: skipped");
    return;
  }
  const std::string log = w.out.str("fixed.csv");
  const RunResult ok = run_bipose("sim " + w.model + " --runtime fixed --duration 0.05 --quiet -o " + log);
  CHECK(ok.code == 0);
  CHECK(first_non_finite_line(read_text(log)) == 0);
  CHECK(read_text(log).find(",ok,running,") != std::string::npos);
  const RunResult order = run_bipose("sim " + w.model + " --runtime fixed --order product-then-gmr -o " + log);
  CHECK(order.code == 2);
  CHECK(order.err.find("gmr-then-product only") != std::string::npos);
  const RunResult gains = run_bipose("sim " + w.model + " --runtime fixed --gains variable -o " + log);
  CHECK(gains.code == 2);
  CHECK(gains.err.find("--gains variable needs --runtime double") != std::string::npos);
  const RunResult bad = run_bipose("sim " + w.model + " --runtime q15 -o " + log);
  CHECK(bad.code == 2);
  CHECK(bad.err.find("--runtime must be double or fixed") != std::string::npos);
}

// ---- values that pass a parser and then break something -------------------

TEST_CASE("gains outside their physical range are refused by train and by the model reader", "[cli][bad]") {
  Fixture f;
  for (const std::string flags : {"--kp-left 1e6", "--kv-right 1e4", "--ko-left 0.5", "--kw-right 1,1,0.01",
                                  "--kp-right 1e300"}) {
    const RunResult r = f.train("x.bin", "--quiet --states 3 " + flags);
    INFO(flags << ": " << r.err);
    CHECK(r.code == 2);
    CHECK(r.err.find("is outside the physical range") != std::string::npos);
    CHECK_FALSE(fs::exists(f.out.str("x.bin")));
  }
  // The edges themselves are gains.
  REQUIRE(f.train("edge.bin", "--quiet --states 3 --kp-left 10000 --kv-left 1000 --ko-right 1 --kw-right 0.1").code == 0);
  // A file with an out-of-range gain (CRC fixed) is refused by every tool.
  std::string b = read_text(f.out.str("edge.bin"));
  std::vector<std::uint8_t> bytes(b.begin(), b.end());
  bipose::detail::put_f64(bytes.data() + 300, 1e6);  // left kp x
  bipose::detail::put_u32(bytes.data() + bytes.size() - 4, bipose::crc32(bytes.data(), bytes.size() - 4));
  write_text(f.out.str("stiff.bin"), std::string(bytes.begin(), bytes.end()));
  for (const std::string& cmd : {"inspect " + f.out.str("stiff.bin"),
                                "regress " + f.out.str("stiff.bin") + " --poses " + f.demos.str("demo0.csv")}) {
    const RunResult r = run_bipose(cmd);
    CHECK(r.code == 2);
    CHECK(r.err.find("not a valid bipose model (gain_out_of_range)") != std::string::npos);
  }
}

namespace {
// A one-frame generic model D = 2 (t, x) written by the library.
void write_generic_model(const std::string& path, double mu_t, double var_t, std::vector<std::string> vars = {"t", "x"}) {
  TPGMM g = TPGMM::zeros(2, 1, 1);
  g.vars = std::move(vars);
  g.priors[0] = 1.0;
  g.m(0, 0) << mu_t, 0.5;
  g.s(0, 0) << var_t, 0.0, 0.0, 1.0;
  bipose::ModelInfo info;
  write_file_atomic(path, model_bytes(g, info));
}
// Two components with time means -+1e12 (the reader's bound) and time variance
// 1e-300: an ordinary input is inside the trained range (nothing is clamped)
// and its distance from every state overflows that state's variance.
void write_far_model(const std::string& path) {
  TPGMM g = TPGMM::zeros(2, 2, 1);
  g.vars = {"t", "x"};
  for (int k = 0; k < 2; ++k) {
    g.priors[std::size_t(k)] = 0.5;
    g.m(0, k) << (k == 0 ? -1e12 : 1e12), 0.5;
    g.s(0, k) << 1e-300, 0.0, 0.0, 1.0;
  }
  bipose::ModelInfo info;
  write_file_atomic(path, model_bytes(g, info));
}
void write_repro(const TempDir& d, const std::string& t) {
  write_text(d.str("in.csv"), "t\n" + t + "\n");
  write_text(d.str("fr.csv"), "step,frame,A00,A01,A10,A11,b0,b1\n-1,0,1,0,0,1,0,0\n");
}
}  // namespace

TEST_CASE("regress never writes NaN or Inf: outputs checked, inputs outside +-1e12 refused", "[cli][bad]") {
  TempDir d("nan");
  write_repro(d, "0.5");
  // Every GMR weight underflows.
  write_far_model(d.str("far.bin"));
  RunResult r = run_bipose("regress " + d.str("far.bin") + " --input " + d.str("in.csv") + " --frames " + d.str("fr.csv") +
                           " -o " + d.str("out.csv"));
  INFO(r.err);
  CHECK(r.code == 2);
  CHECK(r.err.find("in.csv:2: the regression is not finite at input 0.5") != std::string::npos);
  CHECK_FALSE(fs::exists(d.str("out.csv")));
  r = run_bipose("regress " + d.str("far.bin") + " --input " + d.str("in.csv") + " --frames " + d.str("fr.csv"));
  CHECK(r.code == 2);
  CHECK(r.out.find("nan") == std::string::npos);
  // A time of 1e300 for an ordinary model: outside the documented input range.
  write_generic_model(d.str("ok.bin"), 0.5, 0.1);
  write_repro(d, "1e300");
  r = run_bipose("regress " + d.str("ok.bin") + " --input " + d.str("in.csv") + " --frames " + d.str("fr.csv"));
  CHECK(r.code == 2);
  CHECK(r.err.find("in.csv:2:1: value 1e300 in column 't' is outside the input range +-1e12") != std::string::npos);
  write_repro(d, "1e12");  // the edge is read, and the regression is finite
  r = run_bipose("regress " + d.str("ok.bin") + " --input " + d.str("in.csv") + " --frames " + d.str("fr.csv"));
  CHECK(r.code == 0);
  CHECK(r.out == "t,x\n1000000000000,0.5\n");
}

TEST_CASE("inspect --json is valid JSON: names escaped, non-finite numbers null, names obey the file's rule",
          "[cli][bad]") {
  TempDir d("json");
  write_generic_model(d.str("q.bin"), 0.5, 0.1, {"t", "x[0].y-1"});
  const RunResult r = run_bipose("inspect --json " + d.str("q.bin"));
  REQUIRE(r.code == 0);
  const Json js = parse_json(r.out);
  CHECK(js["vars"][1].str == "x[0].y-1");
  // The writer's rule for numbers, on a model no reader would accept.
  HostModel h = load_model(d.str("q.bin"));
  h.info.loglik = std::numeric_limits<double>::quiet_NaN();
  h.info.bic = -std::numeric_limits<double>::infinity();
  h.gmm.vars[1] = std::string("\"\\a\x01\x7f\xc3\xa9");
  const std::string s = model_json(h);
  CHECK(s.find("\"loglik\": null") != std::string::npos);
  CHECK(s.find("\"bic\": null") != std::string::npos);
  CHECK(s.find("\"\\\"\\\\a\\u0001\\u007f\\u00c3\\u00a9\"") != std::string::npos);
  CHECK_NOTHROW(parse_json(s));
  CHECK_THROWS(parse_json("{\"x\": nan}"));
  CHECK_THROWS(parse_json("[\"a\x01\"]"));
  // Control characters, over-long or duplicate names never reach a model file.
  CHECK_THROWS_WITH(write_generic_model(d.str("c.bin"), 0.5, 0.1, {"t", "x\ty"}), Catch::Contains("bad_var_name"));
  CHECK_THROWS_WITH(write_generic_model(d.str("c.bin"), 0.5, 0.1, {"t", "say \"hi\" \\ ok"}), Catch::Contains("has the byte"));
  CHECK_THROWS_WITH(write_generic_model(d.str("c.bin"), 0.5, 0.1, {"t", "sixteen_bytes_xx"}), Catch::Contains("bad_var_name"));
  CHECK_THROWS_WITH(write_generic_model(d.str("c.bin"), 0.5, 0.1, {"x", "x"}), Catch::Contains("bad_var_name"));
  CHECK_FALSE(fs::exists(d.str("c.bin")));
  // The generic loader names the column of a name the file cannot keep.
  write_text(d.str("s.csv"), "demo,t,position_left_x1,position_left_x2\n0,0,1,2\n0,1,2,3\n");
  write_text(d.str("f.csv"), "demo,step,frame,A00,A01,A02,A10,A11,A12,A20,A21,A22,b0,b1,b2\n0,-1,0,1,0,0,0,1,0,0,0,1,0,0,0\n");
  const RunResult t = run_bipose("train --generic " + d.str("s.csv") + " " + d.str("f.csv") + " --states 1 --quiet -o " +
                                 d.str("g.bin"));
  CHECK(t.code == 2);
  CHECK(t.err.find("s.csv:1:3: variable name 'position_left_x1' is 16 bytes; a model keeps at most 15") != std::string::npos);
  CHECK_FALSE(fs::exists(d.str("g.bin")));
}

TEST_CASE("integer options are range-checked by one parser, never wrapped", "[cli][bad]") {
  Fixture f;
  for (const std::string flags : {"--states 4294967297", "--states 1:4294967297", "--max-iter 4294967297",
                                  "--min-iter -1", "--smooth 4294967299", "--seed -1", "--seed 18446744073709551617",
                                  "--states 3x", "--max-iter ' 7'"}) {
    const RunResult r = f.train("x.bin", "--quiet " + flags);
    INFO(flags << ": " << r.err);
    CHECK(r.code == 2);
    CHECK((r.err.find("is outside") != std::string::npos || r.err.find("not an integer") != std::string::npos));
    CHECK(std::count(r.err.begin(), r.err.end(), '\n') == 1);
    CHECK_FALSE(fs::exists(f.out.str("x.bin")));
  }
  if (have_sim()) {
    const RunResult d = run_bipose("demos -o " + f.out.str("d") + " --count 4294967297");
    CHECK(d.err.find("--count: 4294967297 is outside 1..99") != std::string::npos);
  }
}

TEST_CASE("export --name refuses C++ keywords, reserved names and non-identifiers", "[cli][bad]") {
  Written w;
  for (const std::string name : {"class", "and", "co_await", "char8_t", "__model", "_Model", "9lives", "x-y", "caf\xc3\xa9"}) {
    const RunResult r = run_bipose("export " + w.model + " --cpp " + w.out.str("m.cpp") + " --name '" + name + "'");
    INFO(name << ": " << r.err);
    CHECK(r.code == 2);
    CHECK(r.err.find("--name: '" + name + "' is ") != std::string::npos);
    CHECK_FALSE(fs::exists(w.out.str("m.cpp")));
  }
  const RunResult ok = run_bipose("export " + w.model + " --cpp " + w.out.str("m.cpp") + " --name _model_k3");
  CHECK(ok.code == 0);
  CHECK(read_text(w.out.str("m.cpp")).find("const std::uint8_t _model_k3[") != std::string::npos);
}

// ---- one validity rule for a model file: the reader's, in every tool -------

namespace {
std::string recrc(std::string b) {
  std::vector<std::uint8_t> v(b.begin(), b.end());
  bipose::detail::put_u32(v.data() + v.size() - 4, bipose::crc32(v.data(), v.size() - 4));
  return std::string(v.begin(), v.end());
}
// The tools refuse `path` with the reader's `status`: every tool that reads
// a model (`all`), else inspect and the one named by `also`.
void tools_refuse(const Fixture& f, const std::string& path, const std::string& status, bool all,
                  const std::string& also = "") {
  const std::string sim = "sim " + path + " --duration 0.01 -o " + f.out.str("log.csv");
  const std::string exp = "export " + path + " --cpp " + f.out.str("x.cpp");
  std::vector<std::string> cmds = {"inspect " + path};
  if (all) {
    cmds.push_back("inspect --json " + path);
    cmds.push_back("regress " + path + " --poses " + f.demos.str("demo0.csv"));
    cmds.push_back(exp);
    if (have_sim()) cmds.push_back(sim);
  } else if (also == "sim" && have_sim()) {
    cmds.push_back(sim);
  } else if (also == "export") {
    cmds.push_back(exp);
  }
  for (const std::string& c : cmds) {
    const RunResult r = run_bipose(c);
    INFO(c << ": " << r.err);
    CHECK(r.code == 2);
    CHECK(r.err.find("not a valid bipose model (" + status + ")") != std::string::npos);
    CHECK(r.out.empty());
  }
  CHECK_FALSE(fs::exists(f.out.str("x.cpp")));
  CHECK_FALSE(fs::exists(f.out.str("log.csv")));
}
}  // namespace

TEST_CASE("every tool applies the reader's rule: a model with reg 1e50", "[cli][bad]") {
  Fixture f;
  // --reg 1e50 passed inspect and was refused by sim; now train refuses it,
  // and every tool refuses such a file with the reader's status.
  const RunResult r = f.train("x.bin", "--quiet --states 3 --reg 1e50");
  CHECK(r.code == 2);
  CHECK(r.err.find("--reg: 1e+50 is outside [0, 1e+06]") != std::string::npos);
  REQUIRE(f.train("p2.bin", "--quiet --states 3 --max-iter 2").code == 0);
  std::string b = read_text(f.out.str("p2.bin"));
  std::vector<std::uint8_t> v(b.begin(), b.end());
  bipose::detail::put_f64(v.data() + 512, 1e50);
  write_text(f.out.str("bad.bin"), recrc(std::string(v.begin(), v.end())));
  tools_refuse(f, f.out.str("bad.bin"), "reg_out_of_range", true);
}

TEST_CASE("the reader refuses swapped frame kinds, a negated reference, K = 100, a pivot the runtime refuses",
          "[cli][bad]") {
  Fixture f;
  REQUIRE(f.train("p2.bin", "--quiet --states 3 --max-iter 2").code == 0);
  REQUIRE(f.train("p1.bin", "--quiet --states 3 --max-iter 2 --frames 1").code == 0);
  const std::string p2 = read_text(f.out.str("p2.bin")), p1 = read_text(f.out.str("p1.bin"));
  struct Case {
    const char* name;
    std::string bytes;
    const char* status;
  };
  std::vector<Case> cases;
  {
    std::string b = p2;
    std::swap(b[20], b[21]);
    cases.push_back({"frame kinds swapped", recrc(b), "bad_frame_kinds"});
  }
  {
    std::string b = p1;
    b[20] = 1;
    cases.push_back({"P = 1 labelled partner", recrc(b), "bad_frame_kinds"});
  }
  {
    std::vector<std::uint8_t> v(p2.begin(), p2.end());
    for (int c = 0; c < 4; ++c) bipose::detail::put_f64(v.data() + 44 + 8 * c, -bipose::detail::get_f64(v.data() + 44 + 8 * c));
    cases.push_back({"left hemisphere reference negated", recrc(std::string(v.begin(), v.end())), "bad_quat_ref"});
  }
  {
    // A covariance pivot the runtime's Cholesky refuses (the reader passed it in double).
    std::vector<std::uint8_t> v(p2.begin(), p2.end());
    const std::size_t sigma0 = bipose::kModelHeaderSize + 15 * bipose::kVarNameLen + 8 * (3 + 2 * 3 * 15);
    bipose::detail::put_f64(v.data() + sigma0, 1e39);
    cases.push_back({"covariance pivot 1e39", recrc(std::string(v.begin(), v.end())), "covariance_not_spd"});
  }
  {
    // K = 100 (a generic model no runtime and no trainer makes): export took it.
    TPGMM g = TPGMM::zeros(2, 100, 1);
    g.vars = {"t", "x"};
    for (int k = 0; k < 100; ++k) {
      g.priors[std::size_t(k)] = 0.01;
      g.m(0, k) << k, 0.0;
      g.s(0, k) = Eigen::Matrix2d::Identity();
    }
    bipose::ModelInfo info;
    info.D = 2;
    info.K = 100;
    info.P = 1;
    std::vector<std::uint8_t> v(bipose::model_file_size(info));
    std::vector<double> mu, sigma;
    for (int k = 0; k < 100; ++k) {
      mu.insert(mu.end(), {double(k), 0.0});
      sigma.insert(sigma.end(), {1.0, 0.0, 0.0, 1.0});
    }
    const char* names[2] = {"t", "x"};
    REQUIRE(bipose::write_model(info, names, g.priors.data(), mu.data(), sigma.data(), v.data(), v.size(), nullptr) ==
            bipose::Status::ok);
    cases.push_back({"K = 100", std::string(v.begin(), v.end()), "dims_exceed_capacity"});
  }
  for (const Case& c : cases) {
    INFO(c.name);
    write_text(f.out.str("bad.bin"), c.bytes);
    const std::string name = c.name;
    tools_refuse(f, f.out.str("bad.bin"), c.status, false,
                 name == "K = 100" ? "export" : name.rfind("covariance", 0) == 0 ? "sim" : "");
  }
}

TEST_CASE("model files: empty, a directory, a device, larger than any model: one clear line each", "[cli][bad]") {
  TempDir d("model_in");
  write_text(d.str("empty.bin"), "");
  fs::create_directory(d.str("dir.bin"));
  write_text(d.str("huge.bin"), "");
  fs::resize_file(d.str("huge.bin"), host_max_model_bytes() + 1);  // sparse
  const std::vector<std::pair<std::string, std::string>> cases = {
      {d.str("empty.bin"), "empty file, not a bipose model"},
      {d.str("dir.bin"), "is a directory, not a model file"},
      {"/dev/zero", "is a character device, not a model file"},
      {d.str("huge.bin"), "larger than " + std::to_string(host_max_model_bytes()) + " bytes, the largest model file"}};
  for (const auto& c : cases)
    for (const char* cmd_c : {"inspect ", "export "}) {
      const std::string cmd = cmd_c;
      const RunResult r = run_bipose(cmd + c.first + (cmd == "export " ? " --cpp " + d.str("x.cpp") : ""));
      INFO(cmd << c.first << ": " << r.err);
      CHECK(r.code == 2);
      CHECK(r.err.find(c.first + ": " + c.second) != std::string::npos);
      CHECK(std::count(r.err.begin(), r.err.end(), '\n') == 1);
    }
  CHECK_FALSE(fs::exists(d.str("x.cpp")));
}

TEST_CASE("bipose score: a demonstration against its group, and every refusal names the file", "[cli][score]") {
  Fixture f;
  const std::string demo0 = f.demos.str() + "/demo0.csv";
  const RunResult ok = run_bipose("score " + demo0 + " --demos " + f.demos.str());
  INFO(ok.err);
  REQUIRE(ok.code == 0);
  // One of the group lies inside its spread: closer to the mean than twice the
  // group's own RMS distance to it, and inside the envelope most of the time.
  for (const char* hand : {"left", "right"}) {
    const auto num = [&](const std::string& key) {
      const std::size_t at = ok.out.find("\"" + std::string(hand) + "_" + key + "\": ");
      REQUIRE(at != std::string::npos);
      return std::stod(ok.out.substr(at + std::string(hand).size() + key.size() + 5));
    };
    CHECK(num("to_mean_rmse_m") > 0);
    CHECK(num("to_mean_rmse_m") < 2 * num("demos_to_mean_rmse_m") + 1e-9);
    CHECK(num("in_envelope_share") > 0.5);
  }
  CHECK(ok.out.find("\"nominal_goal\"") != std::string::npos);

  const std::string csv = read_text(demo0);
  const std::size_t row2 = csv.find('\n', csv.find('\n') + 1) + 1;  // the second data row
  struct Bad {
    std::string name, text, says;
  };
  std::string nan_row = csv;
  nan_row.replace(row2, csv.find(',', row2) - row2, "nan");  // t of line 3
  std::string back = csv;
  back.replace(row2, csv.find(',', row2) - row2, "-1");
  const std::string no_column = "t,l_px\n0,1\n0.1,2\n";
  for (const Bad& b : {Bad{"nan.csv", nan_row, ":3:1:"}, Bad{"back.csv", back, ":3:1: t is not strictly increasing"},
                       Bad{"cols.csv", no_column, "missing column 'l_py'"}}) {
    const std::string path = f.out.str(b.name);
    write_text(path, b.text);
    const RunResult r = run_bipose("score " + path + " --demos " + f.demos.str());
    INFO(b.name << ": " << r.err);
    CHECK(r.code != 0);
    CHECK(r.err.find(path) != std::string::npos);
    CHECK(r.err.find(b.says) != std::string::npos);
    CHECK(std::count(r.err.begin(), r.err.end(), '\n') == 1);
    CHECK(r.out.empty());
  }
  TempDir empty{"cli_score_empty"};
  const RunResult none = run_bipose("score " + demo0 + " --demos " + empty.str());
  CHECK(none.code != 0);
  CHECK(none.err.find("no demonstration files") != std::string::npos);
  const RunResult usage = run_bipose("score " + demo0);
  CHECK(usage.code == 2);
  CHECK(usage.err.find("--demos") != std::string::npos);
  const RunResult pose = run_bipose("score " + demo0 + " --demos " + f.demos.str() + " --object-pose 0,0,0,0,0,0,0");
  CHECK(pose.code == 2);
  CHECK(pose.err.find("zero quaternion") != std::string::npos);
}

TEST_CASE("bipose view: a demonstration's poses in its object frame, and refusals", "[cli][view]") {
  Fixture f;
  const std::string demo0 = f.demos.str() + "/demo0.csv", view = f.out.str("view.csv");
  const RunResult r = run_bipose("view " + demo0 + " --reference " + f.demos.str() + "/demo1.csv -o " + view);
  INFO(r.err);
  REQUIRE(r.code == 0);
  const CsvTable in = CsvTable::read(demo0), v = CsvTable::read(view);
  REQUIRE(v.rows() == in.rows());
  // Row by row against an independent computation: conj(q_o) (p - p_o), conj(q_o) q.
  auto vec = [](const CsvTable& t, std::size_t row, const std::string& pre, const char* names) {
    std::vector<double> x;
    for (const char* c = names; *c; ++c) x.push_back(t.number(row, t.require(pre + *c)));
    return x;
  };
  for (std::size_t row : {std::size_t(0), in.rows() / 2, in.rows() - 1}) {
    const auto op = vec(in, 0, "o_p", "xyz"), oq = vec(in, 0, "o_q", "wxyz");  // the first row's frame
    const auto p = vec(in, row, "l_p", "xyz"), q = vec(in, row, "l_q", "wxyz");
    const bipose::Quat<double> qo(oq[0], oq[1], oq[2], oq[3]), ql(q[0], q[1], q[2], q[3]);
    const bipose::Vec3<double> d(p[0] - op[0], p[1] - op[1], p[2] - op[2]);
    const bipose::Mat3<double> R = bipose::quat_to_rotation(qo);
    const bipose::Vec3<double> lp = R.transpose() * d;  // the matrix route; the tool uses qrotate
    const bipose::Quat<double> lq = bipose::qmul(bipose::qconj(qo), ql);
    const auto vp = vec(v, row, "l_obj_p", "xyz"), vq = vec(v, row, "l_obj_q", "wxyz");
    for (int i = 0; i < 3; ++i) CHECK(vp[std::size_t(i)] == Approx(lp[i]).margin(1e-8));
    const double sign = lq.dot(bipose::Quat<double>(vq[0], vq[1], vq[2], vq[3])) < 0 ? -1.0 : 1.0;
    for (int i = 0; i < 4; ++i) CHECK(vq[std::size_t(i)] == Approx(sign * lq[i]).margin(1e-8));
  }
  const RunResult same = run_bipose("view " + demo0 + " -o " + demo0);
  CHECK(same.code != 0);
  CHECK(same.err.find(demo0) != std::string::npos);
  const RunResult none = run_bipose("view " + demo0);
  CHECK(none.code == 2);
}
