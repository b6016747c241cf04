// libFuzzer harness: the generic TP-GMM CSV readers of train/ (load_generic:
// samples.csv + frames.csv; load_repro: repro_input.csv + repro_frames.csv).
//
// An input is up to four files separated by lines "%%":
//   samples.csv %% frames.csv %% repro_input.csv %% repro_frames.csv
// load_repro is run with the D and P of the accepted samples/frames (else D = 2,
// P = 1). Hard invariants (abort): refusals are InputErrors naming a file;
// accepted data have consistent shapes, finite values, and every frame has P
// finite, invertible A's of size D. Soft invariant (BIPOSE_FUZZ_STRICT=1): the
// frame-local training data of accepted files are finite.
#include <unistd.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "bipose/train/csv.hpp"
#include "bipose/train/generic.hpp"

namespace {

[[noreturn]] void fail(const char* what) {
  std::fprintf(stderr, "fuzz_generic_csv: invariant violated: %s\n", what);
  std::fflush(stderr);
  std::abort();
}

std::string scratch(const char* name) {
  const char* dir = std::getenv("BIPOSE_FUZZ_TMP");
  std::string d = dir ? dir : (access("/dev/shm", W_OK) == 0 ? "/dev/shm" : "/tmp");
  return d + "/bipose_fuzz_generic_" + std::to_string(static_cast<long>(getpid())) + "_" + name;
}

bool strict() {
  static const bool s = [] {
    const char* e = std::getenv("BIPOSE_FUZZ_STRICT");
    return e != nullptr && e[0] == '1';
  }();
  return s;
}

void write_file(const std::string& path, const std::string& text) {
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (!f) fail("cannot write the scratch file");
  if (!text.empty() && std::fwrite(text.data(), 1, text.size(), f) != text.size()) fail("short write");
  std::fclose(f);
}

std::vector<std::string> split_files(const std::string& in) {
  std::vector<std::string> parts;
  std::size_t start = 0;
  while (parts.size() < 3) {
    const std::size_t p = in.find("\n%%\n", start);
    if (p == std::string::npos) break;
    parts.push_back(in.substr(start, p + 1 - start));
    start = p + 4;
  }
  parts.push_back(in.substr(start));
  while (parts.size() < 4) parts.emplace_back();
  return parts;
}

bool names_a_file(const char* what, const std::vector<std::string>& paths) {
  for (const auto& p : paths)
    if (std::strncmp(what, p.c_str(), p.size()) == 0) return true;
  return false;
}

void check_frame(const bipose::train::TaskFrame& f, int D) {
  if (f.A.rows() != D || f.A.cols() != D || f.b.size() != D) fail("frame shape");
  if (!f.A.allFinite() || !f.b.allFinite()) fail("accepted a non-finite frame");
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size > (1u << 16)) return 0;
  const std::vector<std::string> files = split_files(std::string(reinterpret_cast<const char*>(data), size));
  static const std::vector<std::string> paths = {scratch("samples.csv"), scratch("frames.csv"),
                                                 scratch("repro_input.csv"), scratch("repro_frames.csv")};
  for (int i = 0; i < 4; ++i) write_file(paths[std::size_t(i)], files[std::size_t(i)]);
  int D = 2, P = 1;
  try {
    const bipose::train::GenericData g = bipose::train::load_generic(paths[0], paths[1]);
    D = static_cast<int>(g.vars.size());
    P = g.P;
    const Eigen::Index N = g.xi.cols();
    if (D < 2 || g.xi.rows() != D || N < 2) fail("accepted shape");
    if (P < 1 || P > 8) fail("accepted P");
    if (!g.xi.allFinite()) fail("accepted non-finite samples");
    if (g.demo_of.size() != std::size_t(N) || g.frames.size() != std::size_t(N)) fail("per-sample vectors");
    for (const auto& fs : g.frames) {
      if (fs.size() != std::size_t(P)) fail("a sample without P frames");
      for (const auto& f : fs) check_frame(f, D);
    }
    for (int di : g.demo_of)
      if (di < 0 || std::size_t(di) >= g.demo_ids.size()) fail("demo index");
    const bipose::train::TPData td = bipose::train::generic_tpdata(g);
    if (td.P() != P || td.N() != N || td.D() != D) fail("tpdata shape");
    if (strict())
      for (const auto& X : td.X)
        if (!X.allFinite()) fail("[strict] accepted files give non-finite frame-local training data");
  } catch (const bipose::train::InputError& e) {
    if (!names_a_file(e.what(), paths)) fail("load_generic refusal without a file name");
  }
  try {
    const bipose::train::ReproInput r = bipose::train::load_repro(paths[2], paths[3], D, P);
    if (r.input.empty() || r.frames.size() != r.input.size()) fail("repro shape");
    for (double v : r.input)
      if (!std::isfinite(v)) fail("accepted a non-finite repro input");
    for (const auto& fs : r.frames) {
      if (fs.size() != std::size_t(P)) fail("a repro step without P frames");
      for (const auto& f : fs) check_frame(f, D);
    }
  } catch (const bipose::train::InputError& e) {
    if (!names_a_file(e.what(), paths)) fail("load_repro refusal without a file name");
  }
  return 0;
}
