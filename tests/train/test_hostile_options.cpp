// Hostile input to the tools (options): see docs/reliability.md, "Careless and hostile input to the tools".
// The built `bipose` binary: poses on the command line, what sim refuses before
// Simbody sees it, names export refuses, the option parser's own rules
// (twice, "--", values that look like options), bounds printed as they are
// checked, and options that cannot take effect.
#include <algorithm>
#include <cstdlib>
#include <string>
#include <vector>

#include <catch2/catch.hpp>

#include "bipose/core/model_file.hpp"
#include "bipose/train/model_io.hpp"
#include "bipose/train/tpgmm.hpp"
#include "train_helpers.hpp"

using namespace train_test;

namespace {

bool have_sim_cmd() { return run_bipose("sim").err.find("unknown subcommand") == std::string::npos; }

std::size_t line_count(const std::string& s) { return std::size_t(std::count(s.begin(), s.end(), '\n')); }

// Four short demonstrations and a model trained from them, once per test case.
struct Opts {
  TempDir demos{"ho_demos"};
  TempDir out{"ho_out"};
  std::string model;
  Opts() {
    write_synth_demos(demos.str(), 4, SynthOptions{4.0, 50.0, false});
    model = out.str("m.bin");
    const RunResult r = run_bipose("train " + demos.str() + " -o " + model + " --quiet --states 3 --max-iter 20");
    INFO(r.err);
    REQUIRE(r.code == 0);
  }
  std::string demo0() const { return demos.str("demo0.csv"); }
};

// `cmd` exits 2 with one line on stderr that holds `says`, nothing on stdout.
void refused(const std::string& cmd, const std::string& says) {
  const RunResult r = run_bipose(cmd);
  INFO(cmd << "\n -> " << r.err);
  CHECK(r.code == 2);
  CHECK(line_count(r.err) == 1);
  CHECK(r.err.find(says) != std::string::npos);
  CHECK(r.err.find("SimTK") == std::string::npos);
  CHECK(r.out.empty());
}

}  // namespace

TEST_CASE("a pose on the command line (--object-pose) obeys the rule of a pose in a file, in sim, view and score",
          "[hostile][options]") {
  Opts f;
  const bool sim = have_sim_cmd();
  struct Bad {
    std::string pose, says;
  };
  const std::vector<Bad> bad = {
      {"1,0,0,1e200,0,0,0", "is outside +-1e+12"},       // the norm would overflow to inf, then 0,0,0,0
      {"1,0,0,1e300,1e300,0,0", "is outside +-1e+12"},
      {"1e13,0,0,1,0,0,0", "is outside +-1e+12"},        // past what any file may hold
      {"0.76,0,0,2,0,0,0", "has norm 2, not within 0.001 of 1"},
      {"0.76,0,0,0.9,0,0,0", "has norm 0.9, not within"},
      {"0,0,0,0,0,0,0", "zero quaternion"},
      {"0.76,0,0,nan,0,0,0", "not a finite number"},
      {"0.76,0,0,1,0,0,inf", "not a finite number"},
      {"0.76,0,0,1,0,0", "needs 7 numbers"},
      {"0.76,0,0,1,0,0,0,", "needs 7 numbers"},
      {"0.76,0,0, 1,0,0,0", "not a number"},
  };
  for (const Bad& b : bad) {
    const std::string p = " --object-pose '" + b.pose + "'";
    refused("view " + f.demo0() + " -o " + f.out.str("v.csv") + p, b.says);
    refused("score " + f.demo0() + " --demos " + f.demos.str() + p, b.says);
    if (sim) refused("sim " + f.model + " --duration 0.01 --quiet -o " + f.out.str("l.csv") + p, b.says);
  }
  CHECK_FALSE(fs::exists(f.out.str("v.csv")));
  CHECK_FALSE(fs::exists(f.out.str("l.csv")));
  // Within the tolerance: renormalised, as in a file.
  CHECK(run_bipose("view " + f.demo0() + " -o " + f.out.str("v.csv") + " --object-pose 0.9,0.1,0,1.0004,0,0,0").code == 0);
}

TEST_CASE("sim --help prints the default object pose, and the printed pose is the default", "[hostile][options][sim]") {
  if (!have_sim_cmd()) {
    WARN("bipose built without the simulation: skipped");
    return;
  }
  Opts f;
  const RunResult h = run_bipose("sim --help");
  const std::string key = "(default the nominal area ";
  const std::size_t at = h.out.find(key);
  REQUIRE(at != std::string::npos);
  const std::string pose = h.out.substr(at + key.size(), h.out.find(')', at) - at - key.size());
  CHECK(pose == "0.76,0,0,1,0,0,0");  // w first: the identity rotation
  const std::string base = "sim " + f.model + " --duration 0.02 --quiet -o ";
  REQUIRE(run_bipose(base + f.out.str("a.csv")).code == 0);
  REQUIRE(run_bipose(base + f.out.str("b.csv") + " --object-pose " + pose).code == 0);
  CHECK(read_text(f.out.str("a.csv")) == read_text(f.out.str("b.csv")));
}

TEST_CASE("sim refuses what the plant cannot run before Simbody sees it, in one line of its own",
          "[hostile][options][sim]") {
  if (!have_sim_cmd()) {
    WARN("bipose built without the simulation: skipped");
    return;
  }
  Opts f;
  const std::string base = "sim " + f.model + " --duration 0.05 --quiet -o " + f.out.str("l.csv");
  refused(base + " --object-pose 100,0,0,1,0,0,0", "beyond the arm's reach");
  refused(base + " --object-pose 0.76,0,0,0,1,0,0", "beyond the arm's reach");  // the area turned 180 degrees
  refused(base + " --perturb fx=1e6", "force component 1000000 N is outside [-1000, 1000] N");
  refused(base + " --perturb tz=-1e9,arm=left", "torque component -1000000000 N m is outside [-100, 100] N m");
  refused(base + " --perturb fx=nan", "--perturb fx: not a finite number: 'nan'");
  refused(base + " --perturb fx=1e400", "not a finite number");
  refused(base + " --perturb fx=1,fx=2", "key 'fx' given twice");
  refused(base + " --perturb t0=2,t1=1", "needs t1 >= t0");
  refused(base + " --perturb fx=1,", "'' is not key=value");
  refused(base + " --perturb arm=both", "arm must be left or right");
  // A push within the bounds that still drives the arms where the integrator
  // cannot follow: our own line, with the time, no Simbody text.
  // (The integrator's search for a step takes about 3 s here.)
  refused("sim " + f.model + " --duration 0.02 --quiet -o " + f.out.str("l.csv") +
              " --perturb tx=100,ty=100,tz=100,mode=physical,t0=0,t1=1",
          "the plant's integrator could not advance past t = ");
  CHECK_FALSE(fs::exists(f.out.str("l.csv")));

  {  // a model trained at 1e-9 s steps
    TempDir ns{"ho_ns"};
    for (int d = 0; d < 3; ++d) {
      const std::string csv = synth_demo_csv(d, SynthOptions{4.0, 50.0, false});
      std::string outcsv = csv.substr(0, csv.find('\n') + 1);
      std::size_t from = outcsv.size();
      for (int row = 0; from < csv.size(); ++row) {
        const std::size_t nl = csv.find('\n', from);
        outcsv += fmt(row * 1e-9) + csv.substr(csv.find(',', from), nl - csv.find(',', from) + 1);
        from = nl + 1;
      }
      write_text(ns.str("d" + std::to_string(d) + ".csv"), outcsv);
    }
    const RunResult t = run_bipose("train " + ns.str() + " -o " + ns.str("ns.bin") + " --quiet --states 3");
    INFO(t.err);
    REQUIRE(t.code == 0);
    refused("sim " + ns.str("ns.bin") + " --duration 0.05 --quiet -o " + f.out.str("l.csv"),
            "control ticks of 0.001 s: were their times in seconds?");
  }
  {  // a generic model
    namespace tr = bipose::train;
    tr::TPGMM m = tr::TPGMM::zeros(2, 2, 1);
    m.vars = {"t", "x1"};
    m.reg = 1e-4;
    for (int k = 0; k < 2; ++k) {
      m.priors[std::size_t(k)] = 0.5;
      m.m(0, k)[0] = 1.0 + 2.0 * k;
      m.s(0, k) = Eigen::MatrixXd::Identity(2, 2) * 0.25;
    }
    bipose::ModelInfo info;
    info.schema = bipose::Schema::generic;
    tr::save_model(f.out.str("g.bin"), m, info);
    refused("sim " + f.out.str("g.bin") + " --duration 0.05 --quiet -o " + f.out.str("l.csv"),
            "a generic model (bipose train --generic); bipose sim runs bimanual models only");
  }
}

TEST_CASE("export --name refuses what the generated file cannot declare at global scope", "[hostile][options]") {
  Opts f;
  const std::string cpp = f.out.str("m.cpp");
  for (const std::string name : {"std", "std2", "posix", "main", "size_t", "uint8_t", "my_t", "INT8_MAX", "UINT64_C",
                                 "SIZE_MAX", "NULL", "offsetof", "linux", "unix"}) {
    refused("export " + f.model + " --cpp " + cpp + " --name " + name, "--name: '" + name + "' is ");
    CHECK_FALSE(fs::exists(cpp));
  }
  refused("export " + f.model + " --cpp " + cpp + " -o " + cpp, "give it once");
  CHECK(run_bipose("export " + f.model + " --cpp " + cpp + " --name stdx").code == 0);
}

TEST_CASE("the option parser: given twice, flags with values, the end of the options, option-like values",
          "[hostile][options]") {
  Opts f;
  const std::string train = "train " + f.demos.str() + " -o " + f.out.str("x.bin") + " ";
  refused(train + "--states 3 --states 4", "option --states given twice");
  refused(train + "--states 3 --states=4", "option --states given twice");
  refused(train + "--quiet --quiet", "option --quiet given twice");
  refused(train + "--quiet=1", "option --quiet takes no value");
  refused("train " + f.demos.str() + " -o --quiet", "option -o needs a value (--quiet is an option");
  refused(train + "--states", "option --states needs a value");
  refused(train + "--states --", "\"--\" ends the options");
  refused(train + "--bogus", "unknown option --bogus (a file whose name starts with '-' goes after --)");
  CHECK_FALSE(fs::exists(f.out.str("x.bin")));
  // After "--" a word is a file name, even "-m.bin" or "--help".
  fs::copy_file(f.model, f.out.str("-m.bin"));
  const RunResult i = run_bipose("inspect -- " + f.out.str() + "/-m.bin");
  CHECK(i.code == 0);
  CHECK(i.out.find("schema bimanual") != std::string::npos);
  const RunResult rel = run_bipose("inspect -- -m.bin");  // relative: cwd is not the folder
  CHECK(rel.code == 2);
  CHECK(rel.err.find("-m.bin") != std::string::npos);
  CHECK(rel.err.find("unknown option") == std::string::npos);
  const RunResult help = run_bipose("inspect -- --help");
  CHECK(help.code == 2);
  CHECK(help.out.empty());
  // A value that starts with '-' through NAME=VALUE; a negative number is a value.
  const RunResult eq = run_bipose("export " + f.model + " --cpp=" + f.out.str("e.cpp") + " --name=neg_1");
  CHECK(eq.code == 0);
  refused("version foo", "bipose version takes no arguments");
  refused("version --json", "unknown option --json");
  CHECK(run_bipose("version").code == 0);
  CHECK(run_bipose("version --").code == 0);
}

TEST_CASE("bounds are printed as they are checked: a refused value is outside the printed interval",
          "[hostile][options]") {
  Opts f;
  const std::string train = "train " + f.demos.str() + " -o " + f.out.str("x.bin") + " --quiet ";
  // Each value is just past its bound; %g would round both to the bound.
  for (const std::string flags : {"--reg 1000000.5", "--kp-left 10000.000001", "--kv-right 0.0999999",
                                  "--kp-left 1,1,10000.5"}) {
    const RunResult r = run_bipose(train + flags);
    INFO(flags << " -> " << r.err);
    REQUIRE(r.code == 2);
    const std::size_t at = r.err.find(" is outside ");
    REQUIRE(at != std::string::npos);
    const std::size_t v0 = r.err.rfind(' ', at - 1) + 1, open = r.err.find('[', at);
    REQUIRE(open != std::string::npos);
    const double v = std::strtod(r.err.c_str() + v0, nullptr);
    char* end = nullptr;
    const double lo = std::strtod(r.err.c_str() + open + 1, &end);
    const double hi = std::strtod(end + 1, nullptr);
    CHECK((v < lo || v > hi));
  }
  if (have_sim_cmd()) refused("sim " + f.model + " -o " + f.out.str("l.csv") + " --duration 3600", "3600 is outside (0, 3600) s");
}

TEST_CASE("options that cannot take effect are refused, never dropped", "[hostile][options]") {
  Opts f;
  const std::string train = "train " + f.demos.str() + " -o " + f.out.str("x.bin") + " --quiet ";
  refused(train + "--smooth-order 2", "--smooth-order has no effect without --smooth W");
  refused(train + "--min-iter 5 --max-iter 3", "--min-iter has no effect when --min-iter 5 >= --max-iter 3");
  refused(train + "--max-iter 3 --tol 1e-3", "--tol has no effect when --min-iter 5 >= --max-iter 3");
  refused(train + "--seed 7", "--seed has no effect without --init kmeans");
  refused(train + "--quat x1", "--quat has no effect without --generic");
  const std::string generic = "train --generic " + f.demo0() + " " + f.demo0() + " -o " + f.out.str("x.bin") + " ";
  refused(generic + "--kp-left 10", "--kp-left has no effect with --generic");
  refused(generic + "--kw-right 10", "--kw-right has no effect with --generic");
  refused(generic + "--frames 1", "--frames has no effect with --generic");
  refused(generic + "--smooth 5", "--smooth has no effect with --generic");
  CHECK_FALSE(fs::exists(f.out.str("x.bin")));
  CHECK(run_bipose(train + "--smooth 5 --smooth-order 2 --init kmeans --seed 7 --min-iter 2 --max-iter 30").code == 0);
  const std::string regress = "regress " + f.model + " --poses " + f.demo0() + " ";
  // A warning: a script runs both orders with the same options.
  const RunResult gtp = run_bipose(regress + "--compat pbdlib --order gmr-then-product -o " + f.out.str("g.csv"));
  CHECK(gtp.code == 0);
  CHECK(gtp.err.find("warning: --compat has no effect with --order gmr-then-product") != std::string::npos);
  CHECK(run_bipose(regress + "--order gmr-then-product -o " + f.out.str("n.csv")).code == 0);
  CHECK(read_text(f.out.str("g.csv")) == read_text(f.out.str("n.csv")));
  CHECK(run_bipose(regress + "--compat pbdlib -o " + f.out.str("r.csv")).code == 0);
  if (have_sim_cmd()) {
    const std::string sim = "sim " + f.model + " --duration 0.02 --quiet -o " + f.out.str("l.csv") + " ";
    for (const std::string o : {"--k-pos 10,100", "--k-rot 10,100", "--sigma-pos 0.01", "--sigma-rot 0.1",
                                "--zeta 0.7", "--rate-fraction 0.5", "--gain-update every-tick"}) {
      refused(sim + o, o.substr(0, o.find(' ')) + " has no effect without --gains variable");
      refused(sim + "--gains fixed " + o, "has no effect without --gains variable");
    }
    CHECK(run_bipose(sim + "--gains variable --zeta 0.7 --k-pos 10,100").code == 0);
  }
}
