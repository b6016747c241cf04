// libFuzzer harness: the host tools' file handling end to end, in process:
// what `bipose train` (a demonstration directory or samples + frames CSVs),
// `regress`/`inspect` (a model file) and `export`/`train` (OutputFiles: -o,
// --header) do with files, on a scratch directory the input lays out.
//
// Input: byte 0 selects the layout (bits below), byte 1 a file-size limit for
// the write, then a name (up to 32 bytes, ending at '\n'; '/' and NUL become
// '_'), then up to five parts separated by "\n%%\n":
//   demo CSV %% second demo CSV %% model file %% output's previous bytes %% output's new bytes
// Layout: bits 0-3 the output path (kOut* below: new, existing, symlinks,
// directory, trailing '/', missing directory, link loop, an input through a
// link or a hard link, odd bytes, '..'); bit 4 a second output, the same file
// through a link (add must refuse it); bit 5 the write runs under
// RLIMIT_FSIZE = 16 * byte 1; bit 6 the demonstration directory also holds a
// directory, a broken link and an upper-case *.CSV; bit 7 the target is
// replaced by a directory between add() and commit() (the rename fails).
//
// Invariants (abort): the only failure is a thrown std::exception; a
// demonstration's file is in the directory and has a demonstration's name
// (bipose::train::demonstration_name: *.csv, not hidden); an output that is an input (any
// spelling) is refused; a path that cannot be a regular file is refused; a
// commit that fails while writing leaves every existing target byte-identical;
// no TARGET.tmp.* is ever left behind; a commit that succeeds leaves exactly
// the new bytes in the target (through a link: in the link's target, the link
// kept), and never past the file-size limit.
#include <sys/resource.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "bipose/train/bimanual.hpp"
#include "bipose/train/csv.hpp"
#include "bipose/train/files.hpp"
#include "bipose/train/generic.hpp"
#include "bipose/train/model_io.hpp"

namespace {

namespace fs = std::filesystem;

[[noreturn]] void fail(const char* what) {
  std::fprintf(stderr, "fuzz_cli_files: invariant violated: %s\n", what);
  std::fflush(stderr);
  std::abort();
}

const std::string& root() {
  static const std::string r = [] {
    const char* dir = std::getenv("BIPOSE_FUZZ_TMP");
    const std::string d = dir ? dir : (access("/dev/shm", W_OK) == 0 ? "/dev/shm" : "/tmp");
    return d + "/bipose_fuzz_cli_" + std::to_string(static_cast<long>(getpid()));
  }();
  static const bool cleanup = std::atexit([] {
    std::error_code ec;
    fs::remove_all(root(), ec);
  }) == 0;
  (void)cleanup;
  return r;
}

void put(const std::string& path, const std::string& bytes) {
  std::ofstream f(path, std::ios::binary | std::ios::trunc);
  f.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  if (!f) fail("cannot write a scratch file");
}

bool get(const std::string& path, std::string& out) {
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) return false;  // reading a directory throws
  std::ifstream f(path, std::ios::binary);
  if (!f) return false;
  out.assign(std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>());
  return true;
}

std::vector<std::string> split(const std::string& in, std::size_t n) {
  std::vector<std::string> parts;
  std::size_t start = 0;
  while (parts.size() + 1 < n) {
    const std::size_t p = in.find("\n%%\n", start);
    if (p == std::string::npos) break;
    parts.push_back(in.substr(start, p - start));  // the separator's newlines are not part of a file
    start = p + 4;
  }
  parts.push_back(in.substr(start));
  while (parts.size() < n) parts.emplace_back();
  return parts;
}

bool ends_with(const std::string& s, const std::string& tail) {
  return s.size() >= tail.size() && s.compare(s.size() - tail.size(), tail.size(), tail) == 0;
}

// OutputFiles' temporaries are TARGET.tmp.<pid> (an odd name may hold ".tmp." itself).
/// A file named like a temporary (NAME.tmp.<pid>) under dir, other than `target`
/// itself: an odd output name may end in .tmp.<pid> too (found by this fuzzer).
bool any_tmp_left(const std::string& dir, const std::string& target = std::string()) {
  static const std::string tmp_suffix = ".tmp." + std::to_string(static_cast<long>(getpid()));
  std::error_code ec;
  const fs::path own = target.empty() ? fs::path() : fs::path(target).lexically_normal();
  for (fs::recursive_directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec))
    if (ends_with(it->path().filename().string(), tmp_suffix) && it->path().lexically_normal() != own) return true;
  return false;
}

// Kinds of output path (bits 0-3 of byte 0).
enum OutKind {
  kOutNew, kOutExisting, kOutLinkToExisting, kOutDanglingLink, kOutDirectory, kOutTrailingSlash,
  kOutMissingDir, kOutLinkLoop, kOutDemoViaLink, kOutModelViaHardLink, kOutOddName, kOutDotDot, kOutKinds
};

template <class F>
bool throws_std(F&& f) {
  try {
    f();
  } catch (const std::exception&) {
    return true;
  } catch (...) {
    fail("a non-std::exception was thrown");
  }
  return false;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 2 || size > (1u << 14)) return 0;
  const unsigned flags = data[0];
  const std::size_t fsize_limit = 16u * data[1];
  std::string rest(reinterpret_cast<const char*>(data) + 2, size - 2);
  std::string name;
  const std::size_t nl = rest.find('\n');
  name = rest.substr(0, std::min<std::size_t>(nl == std::string::npos ? rest.size() : nl, 32));
  rest = nl == std::string::npos ? std::string() : rest.substr(nl + 1);
  for (char& c : name)
    if (c == '/' || c == '\0') c = '_';
  if (name.empty()) name = "_";
  const std::vector<std::string> part = split(rest, 5);

  // Fresh scratch tree: W/demos/ (the demonstration directory), W/model.bpm, W/out/.
  const std::string W = root();
  std::error_code ec;
  fs::remove_all(W, ec);
  fs::create_directories(W + "/demos", ec);
  fs::create_directories(W + "/out", ec);
  const std::string demos = W + "/demos", model = W + "/model.bpm", out = W + "/out";
  put(demos + "/a.csv", part[0]);
  const std::string odd_demo = demos + "/" + name + ".csv";
  if (odd_demo != demos + "/a.csv") put(odd_demo, part[1]);
  if (flags & 0x40) {
    fs::create_directories(demos + "/sub.csv", ec);
    fs::create_symlink("missing.csv", demos + "/broken.csv", ec);
    put(demos + "/UPPER.CSV", part[1]);
  }
  put(model, part[2]);

  // The readers `bipose train` and `regress`/`inspect`/`export` start with.
  std::vector<std::string> inputs{model};
  bipose::train::Warnings warnings;
  throws_std([&] {
    const auto ds = bipose::train::load_bimanual_dir(demos, warnings);
    for (const auto& d : ds) {
      if (d.file.compare(0, demos.size() + 1, demos + "/") != 0) fail("a demonstration outside its directory");
      if (bipose::train::demonstration_name(fs::path(d.file).filename().string()) != 1)
        fail("read a file the one rule for names does not call a demonstration (hidden, or not *.csv)");
      inputs.push_back(d.file);
    }
  });
  throws_std([&] { (void)bipose::train::load_generic(demos + "/a.csv", odd_demo); });
  throws_std([&] {
    const std::vector<std::uint8_t> bytes = bipose::train::read_model_bytes(model);
    (void)bipose::train::parse_model(model, bytes);
  });
  if (!throws_std([&] { (void)bipose::train::read_model_bytes(demos); })) fail("a directory read as a model");

  // The output.
  const int kind = static_cast<int>(flags & 0x0F) % kOutKinds;
  std::string path = out + "/out.bpm", target = path;
  bool must_refuse = false, is_input = false, via_link = false;
  switch (kind) {
    case kOutNew: break;
    case kOutExisting: put(path, part[3]); break;
    case kOutLinkToExisting:
      target = out + "/real.bpm";
      put(target, part[3]);
      fs::create_symlink("real.bpm", path, ec);
      via_link = true;
      break;
    case kOutDanglingLink:
      target = out + "/new.bpm";
      fs::create_symlink("new.bpm", path, ec);
      via_link = true;
      break;
    case kOutDirectory: fs::create_directories(path, ec); must_refuse = true; break;
    case kOutTrailingSlash: path += "/"; must_refuse = true; break;
    case kOutMissingDir: path = target = out + "/missing/out.bpm"; must_refuse = true; break;
    case kOutLinkLoop:
      fs::create_symlink("loop2", out + "/out.bpm", ec);
      fs::create_symlink("out.bpm", out + "/loop2", ec);
      must_refuse = true;
      break;
    case kOutDemoViaLink:
      fs::create_symlink("../demos/a.csv", path, ec);
      target = demos + "/a.csv";
      is_input = true;
      break;
    case kOutModelViaHardLink:
      fs::create_hard_link(model, path, ec);
      is_input = true;
      break;
    case kOutOddName:
      path = target = out + "/" + name;
      if (name != "." && name != "..") {
        if (flags & 0x20) put(path, part[3]);
      } else {
        must_refuse = true;
      }
      break;
    case kOutDotDot: path = out + "/../out/./out.bpm"; target = out + "/out.bpm"; break;
    default: break;
  }
  std::string before;
  const bool existed = get(target, before);

  bipose::train::OutputFiles outputs;
  const bool refused = throws_std([&] {
    outputs.add(path, "-o");
    if (flags & 0x10) {
      // The same file through another spelling: a link to the target.
      const std::string alias = out + "/alias.bpm";
      fs::create_symlink(target, alias, ec);
      if (!throws_std([&] { outputs.add(alias, "--header"); })) fail("the same output added twice");
    }
  });
  if (must_refuse && !refused) fail("accepted an output path that cannot be a regular file");
  if (refused) {
    if (any_tmp_left(W, target)) fail("a temporary left behind by add()");
    return 0;
  }
  bool caught_input = false;
  for (const auto& in : inputs)
    caught_input = throws_std([&] { outputs.not_input(in); }) || caught_input;
  // The model is an input of every tool; a demonstration only when the
  // directory was accepted (the tools check what they read).
  const bool demo_read = inputs.size() > 1;
  if (is_input && (kind == kOutModelViaHardLink || demo_read) && !caught_input)
    fail("an output that is also an input was not refused");
  if (caught_input) return 0;

  if (flags & 0x80) {
    fs::remove(target, ec);
    fs::create_directories(target, ec);
  }
  const std::string& content = part[4];
  struct rlimit old {};
  const bool limited = (flags & 0x20) != 0;
  if (limited) {
    getrlimit(RLIMIT_FSIZE, &old);
    struct rlimit lim = old;
    lim.rlim_cur = static_cast<rlim_t>(fsize_limit);
    setrlimit(RLIMIT_FSIZE, &lim);
  }
  const bool failed = throws_std([&] { outputs.commit({content}); });
  if (limited) setrlimit(RLIMIT_FSIZE, &old);

  if (any_tmp_left(W, target)) fail("a temporary left behind by commit()");
  if (failed) {
    if (!(flags & 0x80) && existed) {
      std::string after;
      if (!get(target, after) || after != before) fail("a failed write changed the previous file");
    }
    return 0;
  }
  if (flags & 0x80) fail("renamed a file over a directory");
  if (limited && content.size() > fsize_limit) fail("wrote past the file-size limit");
  std::string after;
  if (!get(target, after) || after != content) fail("the target does not hold the new bytes");
  if (via_link && !fs::is_symlink(path, ec)) fail("the symbolic link was replaced");
  return 0;
}
