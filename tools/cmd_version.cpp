// `bipose version`: prints the tool and model-format versions.
#include <cstdio>

#include "bipose/core/model_file.hpp"
#include "cli.hpp"

namespace {
std::string help() { return "usage: bipose version\n\nPrints the tool and model-format versions.\n"; }

int run_version(const bipose::cli::Args& args) {
  bipose::cli::ArgParser ap(args);
  if (!ap.positionals().empty()) throw bipose::cli::UsageError("bipose version takes no arguments");
  std::printf("bipose 0.1.0 (model format %u)\n", unsigned(bipose::kModelFormatVersion));
  return 0;
}
}  // namespace
BIPOSE_SUBCOMMAND(version, "version", "print the tool and model-format versions", run_version, help);
