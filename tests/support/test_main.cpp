// Catch2 main with the property-test options of property.hpp.
#define CATCH_CONFIG_RUNNER
#include <catch2/catch.hpp>

#include "property.hpp"

namespace {
std::uint64_t g_count = 200;
std::uint64_t g_seed = 20150928;
}  // namespace

namespace bipose_test {
std::uint64_t prop_count() { return g_count; }
std::uint64_t prop_seed() { return g_seed; }
}  // namespace bipose_test

int main(int argc, char* argv[]) {
  Catch::Session session;
  using Catch::clara::Opt;
  auto cli = session.cli() | Opt(g_count, "n")["--prop-count"]("random cases per property test (default 200)") |
             Opt(g_seed, "seed")["--prop-seed"]("seed of the property tests (default 20150928)");
  session.cli(cli);
  const int rc = session.applyCommandLine(argc, argv);
  if (rc != 0) return rc;
  return session.run();
}
