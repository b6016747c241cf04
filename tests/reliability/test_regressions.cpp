// Regression tests of the bugs the fuzzers and the reliability tests found
// (docs/reliability.md, "Findings"). Each reproducer runs in a child process,
// so a crash is reported as a failed check instead of killing the suite.
// Tests of bugs not fixed yet carry [!mayfail]: they run and report in every
// CI run, and pass once the fix lands (then drop the tag).
#include <sys/wait.h>
#include <unistd.h>

#include <catch2/catch.hpp>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <sstream>
#include <string>

#include "bipose/core/columns.hpp"
#include "bipose/train/bimanual.hpp"
#include "bipose/train/csv.hpp"

namespace {

/// Runs f in a child process; true when it exited normally with status 0.
bool survives(const std::function<void()>& f) {
  std::fflush(nullptr);
  const pid_t pid = fork();
  if (pid == 0) {
    f();
    std::_Exit(0);
  }
  int status = 0;
  if (pid < 0 || waitpid(pid, &status, 0) != pid) return false;
  return WIFEXITED(status) && WEXITSTATUS(status) == 0;
}

std::string scratch(const std::string& name) {
  return std::string(BIPOSE_BINARY_DIR) + "/rel9_" + std::to_string(static_cast<long>(getpid())) + "_" + name;
}

const std::string kHeader = [] {
  std::ostringstream os;
  bipose::columns::put(os, bipose::columns::kDemo);
  return os.str() + "\n";
}();
const char* kRow = "0,0.5,0.3,0.2,1,0,0,0,0.5,-0.3,0.2,1,0,0,0,0.8,0,-0.5,1,0,0,0\n";

}  // namespace

// R1 (found by fuzz_bimanual_csv from its seed corpus, first second of the run):
// train/src/bimanual.cpp load_bimanual_csv, uniform-sampling check: with one
// data row and min_rows = 1 (as tools/cmd_regress.cpp:44 calls it for
// `bipose regress MODEL --poses FILE`), dt is empty and sorted[sorted.size()/2]
// indexes an empty vector: UBSan "reference binding to null pointer", SIGSEGV
// in Release (`bipose regress m.bpm --poses one_row.csv` exits 139).
TEST_CASE("R1: a poses CSV with one data row is read or refused, never a crash", "[reliability][regression]") {
  const std::string path = scratch("one_row.csv");
  {
    std::ofstream f(path);
    f << kHeader << kRow;
  }
  const bool ok = survives([&] {
    bipose::train::Warnings w;
    try {
      const bipose::train::BimanualDemo d = bipose::train::load_bimanual_csv(path, w, 1);
      if (d.size() != 1) std::_Exit(2);
    } catch (const bipose::train::InputError&) {
      // refusing is acceptable too
    }
  });
  std::remove(path.c_str());
  CHECK(ok);
}

TEST_CASE("R1 neighbours: two and three data rows are read with min_rows 1", "[reliability][regression]") {
  for (int rows : {2, 3}) {
    const std::string path = scratch("rows.csv");
    {
      std::ofstream f(path);
      f << kHeader;
      for (int r = 0; r < rows; ++r) {
        std::string row = kRow;
        row.replace(0, 1, std::to_string(r) + ".01");
        f << row;
      }
    }
    bipose::train::Warnings w;
    const bipose::train::BimanualDemo d = bipose::train::load_bimanual_csv(path, w, 1);
    CHECK(d.size() == std::size_t(rows));
    std::remove(path.c_str());
  }
}
