// `bipose <subcommand> ...`: dispatch only. Exit code 0 on success, 2 on a
// usage or input error (one line with the reason); `experiments` exits 1 when
// its pipeline fails. `bipose NAME --help` (or -h, before any "--") prints the
// subcommand's options with their defaults and units, exit 0. The parser is
// tools/cli.cpp.
#include <cstdio>
#include <exception>
#include <string>

#include "cli.hpp"

namespace {
void usage(std::FILE* f) {
  std::fprintf(f, "usage: bipose <subcommand> [options]\n\nsubcommands:\n");
  for (const auto& s : bipose::cli::subcommands()) std::fprintf(f, "  %-12s %s\n", s.name, s.summary);
  std::fprintf(f, "\n`bipose SUBCOMMAND --help` lists its options with their defaults and units;\n"
                  "\"--\" ends the options (what follows is a file name, even if it starts with '-').\n");
}
}  // namespace

int main(int argc, char** argv) {
  if (argc < 2 || std::string(argv[1]) == "--help" || std::string(argv[1]) == "-h") {
    usage(argc < 2 ? stderr : stdout);
    return argc < 2 ? 2 : 0;
  }
  const std::string cmd = argv[1];
  for (const auto& s : bipose::cli::subcommands()) {
    if (cmd != s.name) continue;
    for (int i = 2; i < argc && std::string(argv[i]) != bipose::cli::kEndOfOptions; ++i)
      if (std::string(argv[i]) == "--help" || std::string(argv[i]) == "-h") {
        std::fputs(s.help().c_str(), stdout);
        return 0;
      }
    try {
      return s.run(bipose::cli::Args(argv + 2, argv + argc));
    } catch (const bipose::cli::UsageError& e) {
      std::fprintf(stderr, "bipose %s: %s\n", s.name, e.what());
      return 2;
    } catch (const std::exception& e) {
      std::fprintf(stderr, "bipose %s: %s\n", s.name, e.what());
      return 2;
    }
  }
  std::fprintf(stderr, "bipose: unknown subcommand '%s'\n", cmd.c_str());
  usage(stderr);
  return 2;
}
