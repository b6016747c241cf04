// `bipose schema --json`: the bimanual schema and the tools' conventions as
// JSON (the builder is tools/schema_json.hpp, shared with the Python module).
#include <cstdio>
#include <string>

#include "cli.hpp"
#include "schema_json.hpp"

namespace {

std::string help() {
  return "usage: bipose schema --json\n\n"
         "Prints the bimanual schema as JSON: the CSV column names, the variable layout\n"
         "(block starts and sizes), the frame kinds per number of frames, the reproduction\n"
         "orders, the status names in code order and the variable-impedance defaults.\n\n"
         "options:\n"
         "  --json                JSON output (the only format; default on)\n";
}

int run_schema(const bipose::cli::Args& args) {
  bipose::cli::ArgParser ap(args);
  (void)ap.flag("--json");
  if (!ap.positionals().empty()) throw bipose::cli::UsageError("bipose schema takes no arguments");
  const std::string s = bipose::cli::schema_json();
  std::fwrite(s.data(), 1, s.size(), stdout);
  return 0;
}

}  // namespace
BIPOSE_SUBCOMMAND(schema, "schema", "the bimanual schema and conventions as JSON (bipose schema --json)", run_schema,
                  help);
