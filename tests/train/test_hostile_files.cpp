// Hostile input to the tools (files): see docs/reliability.md, "Careless and hostile input to the tools".
#include <catch2/catch.hpp>

#include <fcntl.h>
#include <signal.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <random>
#include <thread>

#include "bipose/train/bimanual.hpp"
#include "bipose/train/files.hpp"
#include "train_helpers.hpp"

using namespace train_test;
using bipose::train::OutputFiles;
using bipose::train::WrittenRecord;

namespace {

// A tiny trained model (3 demonstrations of 2 s at 25 Hz, K = 2): the files these tests
// write and delete, not its numbers, matter.
struct TinyModel {
  TempDir demos{"hf_demos"};
  TempDir out{"hf_out"};
  std::string model;
  TinyModel() {
    write_synth_demos(demos.str(), 3, SynthOptions{2.0, 25.0, false});
    model = out.str("m.bin");
    const RunResult r = run_bipose("train " + demos.str() + " -o " + model + " --quiet --states 2");
    INFO(r.err);
    REQUIRE(r.code == 0);
  }
};

bool have_sim() { return run_bipose("sim").err.find("unknown subcommand") == std::string::npos; }

mode_t mode_of(const std::string& p) {
  struct stat st;
  return ::stat(p.c_str(), &st) == 0 ? (st.st_mode & 07777) : mode_t(07777);
}

// Every entry under `dir` (recursively), relative, sorted.
std::vector<std::string> listing(const std::string& dir) {
  std::vector<std::string> out;
  std::error_code ec;
  for (fs::recursive_directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec))
    out.push_back(fs::relative(it->path(), dir).string());
  std::sort(out.begin(), out.end());
  return out;
}

bool any_temporary(const std::string& dir) {
  for (const std::string& n : listing(dir))
    if (n.find(".tmp.") != std::string::npos) return true;
  return false;
}

struct Umask {
  mode_t old;
  explicit Umask(mode_t m) : old(::umask(m)) {}
  ~Umask() { ::umask(old); }
};

// Starts `bipose ARGS` (not through a shell: its pid is the tool's), output discarded.
pid_t spawn_bipose(const std::vector<std::string>& args) {
  std::vector<std::string> a{bipose_bin()};
  a.insert(a.end(), args.begin(), args.end());
  std::fflush(nullptr);
  const pid_t pid = ::fork();
  if (pid == 0) {
    const int null = ::open("/dev/null", O_RDWR);
    ::dup2(null, 1);
    ::dup2(null, 2);
    // Catch2 handles some of these; the tool must start with the defaults.
    for (int sig : {SIGINT, SIGTERM, SIGHUP}) ::signal(sig, SIG_DFL);
    std::vector<char*> argv;
    for (std::string& s : a) argv.push_back(&s[0]);
    argv.push_back(nullptr);
    ::execv(argv[0], argv.data());
    std::_Exit(127);
  }
  return pid;
}

int wait_status(pid_t pid) {
  int st = 0;
  REQUIRE(::waitpid(pid, &st, 0) == pid);
  return st;
}

}  // namespace

// Class 1: `experiments -o DIR` deleted DIR/demos and DIR/demos_loo recursively.
TEST_CASE("experiments deletes only folders it made and files it wrote, anything else is refused before any work",
          "[hostile][files]") {
  TempDir d("hf_exp");
  const std::string demos = d.str("demos");
  fs::create_directory(demos);
  write_text(demos + "/demo_01.csv", "a user's recording\n");
  write_text(demos + "/note.txt", "keep me\n");
  RunResult r = run_bipose("experiments -o " + d.str());
  INFO(r.err);
  CHECK(r.code == 2);
  CHECK(r.err.find(demos + ": exists and bipose experiments did not create it") != std::string::npos);
  CHECK(std::count(r.err.begin(), r.err.end(), '\n') == 1);
  CHECK(r.out.empty());  // no stage started
  CHECK(listing(d.str()) == std::vector<std::string>{"demos", "demos/demo_01.csv", "demos/note.txt"});

  // A folder the record made: deleted only while it holds only what was recorded.
  fs::remove_all(demos);
  fs::create_directory(demos);
  write_text(demos + "/demo_01.csv", "written by the tool\n");
  WrittenRecord rec(d.str(".experiments-written"), "bipose experiments");
  rec.record(demos);
  fs::create_directory(d.str("demos_loo"));  // not recorded
  r = run_bipose("experiments -o " + d.str());
  CHECK(r.code == 2);
  CHECK(r.err.find(d.str("demos_loo") + ": exists and bipose experiments did not create it") != std::string::npos);
  CHECK(fs::exists(demos + "/demo_01.csv"));
  fs::remove(d.str("demos_loo"));
  for (const std::string planted : {"note.txt", "sub/"}) {
    if (planted.back() == '/')
      fs::create_directory(demos + "/sub");
    else
      write_text(demos + "/" + planted, "x\n");
    r = run_bipose("experiments -o " + d.str());
    INFO(planted << ": " << r.err);
    CHECK(r.code == 2);
    CHECK(r.err.find("not written by bipose experiments (or changed since); refusing to delete " + demos) !=
          std::string::npos);
    CHECK(fs::exists(demos + "/demo_01.csv"));
    fs::remove_all(demos + "/" + (planted.back() == '/' ? "sub" : planted));
  }
  // A recorded file changed since (a user's recording under the tool's name), a link in its place.
  write_text(demos + "/demo_01.csv", "a user's recording now\n");
  CHECK_THROWS_WITH(WrittenRecord(d.str(".experiments-written"), "bipose experiments").check_removable(demos),
                    Catch::Contains("demo_01.csv: not written by"));
  rec.record(demos);
  fs::rename(demos, d.str("elsewhere"));
  fs::create_directory_symlink("elsewhere", demos);
  CHECK_THROWS_WITH(rec.check_removable(demos), Catch::Contains("did not create it"));
  fs::remove(demos);
  fs::rename(d.str("elsewhere"), demos);
  // What it wrote, unchanged: removed, and forgotten by the record.
  WrittenRecord again(d.str(".experiments-written"), "bipose experiments");
  again.remove(demos);
  CHECK_FALSE(fs::exists(demos));
  fs::create_directory(demos);
  CHECK_THROWS(WrittenRecord(d.str(".experiments-written"), "bipose experiments").check_removable(demos));
}

// Class 2: every file was created 0666 whatever the umask.
TEST_CASE("files are created with the umask, a replaced file keeps its mode", "[hostile][files]") {
  TinyModel t;
  const bool sim = have_sim();
  for (const mode_t um : {mode_t(077), mode_t(022)}) {
    const Umask guard(um);
    const mode_t want = 0666 & ~um;
    INFO("umask " << std::oct << um);
    const std::string o = t.out.str("u" + std::to_string(um));
    fs::create_directory(o);
    std::vector<std::pair<std::string, std::string>> runs = {
        {o + "/m.bin", "train " + t.demos.str() + " --quiet --states 2 -o " + o + "/m.bin"},
        {o + "/r.csv", "regress " + t.model + " --poses " + t.demos.str("demo0.csv") + " -o " + o + "/r.csv"},
        {o + "/m.cpp", "export " + t.model + " --cpp " + o + "/m.cpp --header " + o + "/m.hpp"},
    };
    if (sim) runs.push_back({o + "/log.csv", "sim " + t.model + " --duration 0.02 --quiet -o " + o + "/log.csv"});
    for (const auto& [file, cmd] : runs) {
      const RunResult r = run_bipose(cmd);
      INFO(cmd << ": " << r.err);
      REQUIRE(r.code == 0);
      CHECK(mode_of(file) == want);
      // Replacing an existing file keeps its own mode, whatever the umask.
      REQUIRE(::chmod(file.c_str(), 0640) == 0);
      REQUIRE(run_bipose(cmd).code == 0);
      CHECK(mode_of(file) == 0640);
    }
    CHECK(mode_of(o + "/m.hpp") == want);
    // A set-user-ID bit is not carried over to new content.
    REQUIRE(::chmod((o + "/m.hpp").c_str(), 04755) == 0);
    REQUIRE(run_bipose(runs[2].second).code == 0);
    CHECK(mode_of(o + "/m.hpp") == 0755);
    CHECK_FALSE(any_temporary(o));
  }
  if (!sim) {
    WARN("bipose built without the simulation: demos and sim skipped");
    return;
  }
  // demos: new folders (and a missing parent) 0777 less the umask, files 0666 less it.
  for (const mode_t um : {mode_t(077), mode_t(022)}) {
    const Umask guard(um);
    const std::string parent = t.out.str("d" + std::to_string(um)), dir = parent + "/set";
    const RunResult r = run_bipose("demos --count 1 --rate 2 --quiet -o " + dir);
    INFO(r.err);
    REQUIRE(r.code == 0);
    CHECK(mode_of(parent) == (0777 & ~um));
    CHECK(mode_of(dir) == (0777 & ~um));
    CHECK(mode_of(dir + "/demo_01.csv") == (0666 & ~um));
  }
}

// Class 3: demos into a folder of another set replaced some files and kept the rest.
TEST_CASE("demos refuses a folder that holds demonstrations, other files are left alone", "[hostile][files]") {
  if (!have_sim()) {
    WARN("bipose built without the simulation: skipped");
    return;
  }
  TempDir d("hf_demos_mix");
  for (const std::string name : {"demo_02.csv", "take.CSV"}) {
    const std::string dir = d.str(name + ".dir");
    fs::create_directory(dir);
    write_text(dir + "/" + name, "old\n");
    const RunResult r = run_bipose("demos --count 1 -o " + dir);
    INFO(r.err);
    CHECK(r.code == 2);
    CHECK(r.err.find(dir + " (-o): already holds demonstrations (" + name + ")") != std::string::npos);
    CHECK(std::count(r.err.begin(), r.err.end(), '\n') == 1);
    CHECK(listing(dir) == std::vector<std::string>{name});
    CHECK(read_text(dir + "/" + name) == "old\n");
  }
  // A folder with other files (and a hidden *.csv, not a demonstration): written into, files kept.
  const std::string dir = d.str("notes");
  fs::create_directory(dir);
  write_text(dir + "/README", "mine\n");
  write_text(dir + "/.hidden.csv", "mine\n");
  const RunResult r = run_bipose("demos --count 1 --rate 2 --quiet -o " + dir);
  INFO(r.err);
  CHECK(r.code == 0);
  CHECK(listing(dir) == std::vector<std::string>{".hidden.csv", "README", "demo_01.csv"});
  // The next set into the same folder: refused, the first set intact.
  const std::string first = read_text(dir + "/demo_01.csv");
  CHECK(run_bipose("demos --count 2 --seed 5 --rate 2 --quiet -o " + dir).code == 2);
  CHECK(read_text(dir + "/demo_01.csv") == first);
  CHECK(listing(dir).size() == 3);
}

// Class 4: SIGINT, SIGTERM or SIGHUP during the write phase left `*.tmp.PID`.
TEST_CASE("a catchable signal at any moment of the write phase leaves no temporary and old or new files",
          "[hostile][files]") {
  TempDir d("hf_signal");
  const std::size_t n = std::size_t(1) << 21;  // 2 MB each: the write phase is most of the loop
  const std::string a(n, 'a'), b(n, 'b');
  const std::vector<std::string> as{a, a}, bs{b, b};  // no copying in the loop: it is all writing
  write_text(d.str("x.bin"), a);
  write_text(d.str("y.bin"), a);
  std::mt19937 g(7);
  const int sigs[3] = {SIGTERM, SIGINT, SIGHUP};
  int met_temporary = 0;
  for (int round = 0; round < 12; ++round) {
    int ready[2];
    REQUIRE(::pipe(ready) == 0);
    std::fflush(nullptr);
    const pid_t pid = ::fork();
    if (pid == 0) {
      for (int sig : sigs) ::signal(sig, SIG_DFL);
      OutputFiles out;
      out.add(d.str("x.bin"), "-o");
      out.add(d.str("y.bin"), "--header");
      if (::write(ready[1], "r", 1) != 1) std::_Exit(3);
      try {
        for (int k = 0;; ++k) out.commit(k % 2 ? as : bs);
      } catch (...) {
        std::_Exit(4);
      }
    }
    ::close(ready[1]);
    char c = 0;
    REQUIRE(::read(ready[0], &c, 1) == 1);
    ::close(ready[0]);
    std::this_thread::sleep_for(std::chrono::microseconds(std::uniform_int_distribution<int>(0, 40000)(g)));
    // Stopped first, so that what the signal meets is seen: a temporary, most times.
    const int sig = sigs[round % 3];
    int st = 0;
    REQUIRE(::kill(pid, SIGSTOP) == 0);
    REQUIRE(::waitpid(pid, &st, WUNTRACED) == pid);
    REQUIRE(WIFSTOPPED(st));
    met_temporary += any_temporary(d.str()) ? 1 : 0;
    ::kill(pid, sig);
    ::kill(pid, SIGCONT);
    st = wait_status(pid);
    INFO("round " << round << ", signal " << sig);
    CHECK(WIFSIGNALED(st));
    CHECK(WTERMSIG(st) == sig);  // the default action, re-raised
    CHECK(listing(d.str()) == std::vector<std::string>{"x.bin", "y.bin"});
    for (const char* f : {"x.bin", "y.bin"}) {
      const std::string s = read_text(d.str(f));
      CHECK((s == a || s == b));
    }
  }
  // The signal came while a temporary existed in most rounds (the write phase is most of the loop).
  CHECK(met_temporary >= 6);
}

TEST_CASE("a catchable signal ends a writing tool without a temporary or a half-made folder", "[hostile][files]") {
  TinyModel t;
  std::mt19937 g(11);
  const int sigs[3] = {SIGTERM, SIGINT, SIGHUP};
  // train at random moments: the old model or the new one, nothing else.
  const std::string model = t.out.str("k.bin");
  REQUIRE(run_bipose("train " + t.demos.str() + " --quiet --states 2 -o " + model).code == 0);
  const std::string trained = read_text(model);
  write_text(model, "old model\n");
  for (int round = 0; round < 6; ++round) {
    const pid_t pid = spawn_bipose({"train", t.demos.str(), "--quiet", "--states", "2", "-o", model});
    std::this_thread::sleep_for(std::chrono::microseconds(std::uniform_int_distribution<int>(0, 60000)(g)));
    ::kill(pid, sigs[round % 3]);
    const int st = wait_status(pid);
    const std::string now = read_text(model);
    INFO("round " << round);
    CHECK((now == "old model\n" || now == trained));
    CHECK((WIFSIGNALED(st) ? WTERMSIG(st) == sigs[round % 3] : WEXITSTATUS(st) == 0));
    CHECK(listing(t.out.str()) == std::vector<std::string>{"k.bin", "m.bin"});
  }
  if (!have_sim()) {
    WARN("bipose built without the simulation: demos skipped");
    return;
  }
  // demos: its new folder (and the missing parent) removed, the signal's status.
  for (int round = 0; round < 3; ++round) {
    const std::string parent = t.out.str("new"), dir = parent + "/set";
    const pid_t pid = spawn_bipose({"demos", "--count", "2", "--quiet", "-o", dir});
    for (int i = 0; i < 2000 && !fs::exists(dir); ++i) std::this_thread::sleep_for(std::chrono::milliseconds(1));
    std::this_thread::sleep_for(std::chrono::microseconds(std::uniform_int_distribution<int>(0, 100000)(g)));
    ::kill(pid, sigs[round]);
    const int st = wait_status(pid);
    INFO("round " << round);
    CHECK(WIFSIGNALED(st));
    CHECK(WTERMSIG(st) == sigs[round]);
    CHECK_FALSE(fs::exists(parent));
  }
  // A folder that existed stays, with nothing in it.
  const std::string mine = t.out.str("mine");
  fs::create_directory(mine);
  const pid_t pid = spawn_bipose({"demos", "--count", "2", "--quiet", "-o", mine});
  std::this_thread::sleep_for(std::chrono::milliseconds(150));
  ::kill(pid, SIGTERM);
  CHECK(WIFSIGNALED(wait_status(pid)));
  CHECK(fs::is_directory(mine));
  CHECK(fs::is_empty(mine));
}

// Class 5: `demos --rate 0.2` wrote demonstrations of 2 rows, which train refuses.
TEST_CASE("demos refuses a rate whose demonstrations train would refuse, before any work", "[hostile][files]") {
  if (!have_sim()) {
    WARN("bipose built without the simulation: skipped");
    return;
  }
  TempDir d("hf_rate");
  for (const std::string rate : {"0.2", "0.1", "0.001"}) {
    const RunResult r = run_bipose("demos --rate " + rate + " -o " + d.str("x"));
    INFO(rate << ": " << r.err);
    CHECK(r.code == 2);
    CHECK(r.err.find("bipose train needs at least " + std::to_string(bipose::train::kMinDemoRows) +
                     " per demonstration") != std::string::npos);
    CHECK(std::count(r.err.begin(), r.err.end(), '\n') == 1);
    CHECK_FALSE(fs::exists(d.str("x")));
  }
  // The rate it names as the least is accepted, and train reads what it wrote.
  const RunResult r = run_bipose("demos --rate 0.2 -o " + d.str("x"));
  const std::string::size_type at = r.err.find("(--rate ");
  REQUIRE(at != std::string::npos);
  const std::string least = r.err.substr(at + 8, r.err.find(' ', at + 8) - at - 8);
  const RunResult ok = run_bipose("demos --count 1 --quiet --rate " + least + " -o " + d.str("x"));
  INFO(least << ": " << ok.err);
  REQUIRE(ok.code == 0);
  const RunResult tr = run_bipose("train " + d.str("x") + " --states 1 --quiet -o " + d.str("m.bin"));
  INFO(tr.err);
  CHECK(tr.code == 0);
}

// Class 6: "-", /dev/stdout into a pipe, a name too long for its temporary: refused before any work.
TEST_CASE("outputs: a dash, /dev/stdout into a pipe, a name too long for its temporary are refused before any work",
          "[hostile][files]") {
  TinyModel t;
  const std::string o = t.out.str();
  const std::string train = "train " + t.demos.str() + " --states 2 -o ";  // not --quiet: no EM line may appear
  const std::vector<std::string> dash = {train + "-", "regress " + t.model + " --poses " + t.demos.str("demo0.csv") + " -o -",
                                         "export " + t.model + " --cpp -", "export " + t.model + " --cpp " + o + "/x.cpp --header -",
                                         "sim " + t.model + " --duration 0.02 -o -", "demos --count 1 -o -"};
  for (const std::string& cmd : dash) {
    const std::string sh = "cd " + o + " && " + bipose_bin() + " " + cmd + " > out.txt 2> err.txt";
    const int st = std::system(sh.c_str());
    const std::string err = read_text(o + "/err.txt");
    INFO(cmd << ": " << err);
    if (err.find("unknown subcommand") != std::string::npos) {  // built without the simulation
      fs::remove(o + "/out.txt");
      fs::remove(o + "/err.txt");
      continue;
    }
    CHECK(WEXITSTATUS(st) == 2);
    CHECK(err.find("bipose does not write to standard output") != std::string::npos);
    CHECK((err.find("- (-o): ") != std::string::npos || err.find("- (--cpp): ") != std::string::npos ||
           err.find("- (--header): ") != std::string::npos));
    CHECK(std::count(err.begin(), err.end(), '\n') == 1);
    CHECK(read_text(o + "/out.txt").empty());
    fs::remove(o + "/out.txt");
    fs::remove(o + "/err.txt");
    CHECK(listing(o) == std::vector<std::string>{"m.bin"});
  }
  // /dev/stdout when standard output is a pipe: a FIFO, refused before training.
  {
    const std::string sh = "(" + bipose_bin() + " " + train + "/dev/stdout 2> " + o + "/err.txt; echo $? > " + o +
                           "/code.txt) | cat > /dev/null";
    REQUIRE(std::system(sh.c_str()) == 0);
    const std::string err = read_text(o + "/err.txt");
    INFO(err);
    CHECK(read_text(o + "/code.txt") == "2\n");
    CHECK(err.find("/dev/stdout (-o): is a FIFO; bipose writes only regular files") != std::string::npos);
    CHECK(err.find("em: iter") == std::string::npos);
    fs::remove(o + "/err.txt");
    fs::remove(o + "/code.txt");
  }
  // A name the file system takes, but not with ".tmp.<pid>" added.
  const std::string name(254, 'n');
  RunResult r = run_bipose(train + o + "/" + name);
  INFO(r.err);
  CHECK(r.code == 2);
  CHECK(r.err.find("the name is too long for its temporary file") != std::string::npos);
  CHECK(r.err.find("em: iter") == std::string::npos);
  r = run_bipose("export " + t.model + " --cpp " + o + "/x.cpp --header " + o + "/" + name);
  CHECK(r.code == 2);
  CHECK(listing(o) == std::vector<std::string>{"m.bin"});
  // In a read-only folder (not as root: root writes anyway), the temporary cannot be created either.
  if (::geteuid() != 0) {
    const std::string ro = o + "/ro";
    fs::create_directory(ro);
    ::chmod(ro.c_str(), 0555);
    r = run_bipose(train + ro + "/m.bin");
    CHECK(r.code == 2);
    CHECK(r.err.find("em: iter") == std::string::npos);
    ::chmod(ro.c_str(), 0755);
  }
}
