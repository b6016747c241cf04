// Seeded property tests: the number of random cases and the seed come from
// the command line (`--prop-count N --prop-seed S`, as Ruckig's test driver
// does), small by default for CI, large on demand.
#pragma once

#include <cstdint>
#include <random>

namespace bipose_test {

std::uint64_t prop_count();  // default 200
std::uint64_t prop_seed();   // default 20150928

/// A per-test generator: seeded from the global seed and a test-specific salt,
/// so one test's draws do not shift when another test changes.
inline std::mt19937_64 rng(std::uint64_t salt) { return std::mt19937_64(prop_seed() * 0x9E3779B97F4A7C15ull + salt); }

}  // namespace bipose_test
