// Replays the committed fuzz corpora (fuzz/corpus/<harness>/, seeds and every
// input a fuzz run found worth keeping, crash reproducers included) through the
// harnesses' own checks, plus seeded random mutations of each seed, in the
// ordinary test build (any compiler; the ASan+UBSan preset of README command 2).
// A harness aborts on an invariant violation, so a failure here is a crash.
#include <algorithm>
#include <catch2/catch.hpp>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <random>
#include <string>
#include <vector>

#include "property.hpp"

extern "C" int bipose_replay_model_file(const std::uint8_t* data, std::size_t size);
extern "C" int bipose_replay_bimanual_csv(const std::uint8_t* data, std::size_t size);
extern "C" int bipose_replay_generic_csv(const std::uint8_t* data, std::size_t size);
extern "C" int bipose_replay_cli_files(const std::uint8_t* data, std::size_t size);

namespace {

namespace fs = std::filesystem;
using Harness = int (*)(const std::uint8_t*, std::size_t);

std::vector<std::vector<std::uint8_t>> corpus(const char* harness) {
  std::vector<std::vector<std::uint8_t>> out;
  const fs::path dir = fs::path(BIPOSE_FUZZ_DIR) / "corpus" / harness;
  std::vector<fs::path> files;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.is_regular_file()) files.push_back(e.path());
  std::sort(files.begin(), files.end());
  for (const auto& f : files) {
    std::ifstream in(f, std::ios::binary);
    out.emplace_back(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  }
  return out;
}

/// Seeded mutations in the style of libFuzzer's: bit flips, byte sets,
/// interesting values, truncation, duplication of a chunk.
std::vector<std::uint8_t> mutate(std::mt19937_64& g, std::vector<std::uint8_t> b, bool text) {
  std::uniform_int_distribution<int> op(0, 5), byte(0, 255), n(1, 4);
  const char* tokens[] = {",", "\n", "nan", "1e308", "-1", "inf", "0", "%%\n", "-0", "1e-320"};
  for (int m = n(g); m > 0; --m) {
    if (b.empty()) b.push_back(0);
    std::uniform_int_distribution<std::size_t> at(0, b.size() - 1);
    switch (op(g)) {
      case 0: b[at(g)] ^= static_cast<std::uint8_t>(1u << (byte(g) & 7)); break;
      case 1: b[at(g)] = static_cast<std::uint8_t>(byte(g)); break;
      case 2: {
        const std::size_t p = at(g);
        const std::uint8_t vals[] = {0x00, 0xFF, 0x7F, 0x80, 0x01};
        b[p] = vals[std::size_t(byte(g)) % 5];
        break;
      }
      case 3: b.resize(at(g)); break;
      case 4: {
        const std::size_t p = at(g), len = std::min<std::size_t>(b.size() - p, 64);
        std::vector<std::uint8_t> chunk(b.begin() + std::ptrdiff_t(p), b.begin() + std::ptrdiff_t(p + len));
        b.insert(b.begin() + std::ptrdiff_t(at(g)), chunk.begin(), chunk.end());
        break;
      }
      default:
        if (text) {
          const std::string t = tokens[std::size_t(byte(g)) % 10];
          b.insert(b.begin() + std::ptrdiff_t(at(g)), t.begin(), t.end());
        } else {
          b[at(g)] ^= 0x80;
        }
        break;
    }
  }
  return b;
}

void replay(const char* name, Harness h, bool text, std::uint64_t salt) {
  const auto seeds = corpus(name);
  REQUIRE(!seeds.empty());
  for (const auto& s : seeds) h(s.empty() ? nullptr : s.data(), s.size());
  auto g = bipose_test::rng(salt);
  const std::uint64_t per_seed = std::max<std::uint64_t>(1, bipose_test::prop_count() / 10);
  std::uint64_t runs = seeds.size();
  for (const auto& s : seeds)
    for (std::uint64_t i = 0; i < per_seed; ++i, ++runs) {
      const auto m = mutate(g, s, text);
      h(m.empty() ? nullptr : m.data(), m.size());
    }
  INFO(name << ": " << seeds.size() << " corpus files, " << runs << " runs");
  SUCCEED();
}

}  // namespace

TEST_CASE("fuzz corpus replay: model-file reader and runtime load", "[reliability][fuzz]") {
  replay("model_file", bipose_replay_model_file, false, 9101);
}

TEST_CASE("fuzz corpus replay: bimanual demonstration CSV reader", "[reliability][fuzz]") {
  replay("bimanual_csv", bipose_replay_bimanual_csv, true, 9102);
}

TEST_CASE("fuzz corpus replay: generic samples/frames/repro CSV readers", "[reliability][fuzz]") {
  replay("generic_csv", bipose_replay_generic_csv, true, 9103);
}

TEST_CASE("fuzz corpus replay: the tools' file handling (inputs, OutputFiles)", "[reliability][fuzz]") {
  replay("cli_files", bipose_replay_cli_files, false, 9104);
}
