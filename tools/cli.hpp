// The `bipose` command line: each subcommand lives in its own cmd_*.cpp and
// registers itself here, so the tool stays thin (argument parsing + wiring).
#pragma once

#include <climits>
#include <stdexcept>
#include <string>
#include <vector>

namespace bipose_cli {

using Args = std::vector<std::string>;  // arguments after the subcommand name
using Handler = int (*)(const Args&);

struct Subcommand {
  const char* name;
  const char* summary;
  Handler run;
};

/// Registers a subcommand at static-initialisation time.
struct Registration {
  Registration(const char* name, const char* summary, Handler run);
};

const std::vector<Subcommand>& subcommands();

/// A user error: printed as one line "bipose <cmd>: <message>", exit code 2.
struct UsageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// Small argument helpers shared by the subcommands.
class ArgParser {
 public:
  explicit ArgParser(const Args& a) : args_(a), used_(a.size(), false) {}
  bool flag(const std::string& name);                           // --name
  bool option(const std::string& name, std::string& value);     // --name VALUE (or -o VALUE)
  std::string option_or(const std::string& name, const std::string& fallback);
  std::vector<std::string> positionals();  // everything not consumed; call last
 private:
  const Args& args_;
  std::vector<bool> used_;
};

/// A finite number (strtod, the whole text); "nan", "inf" and overflow refused.
double parse_double(const std::string& what, const std::string& s);
/// The one integer parser of every subcommand: a decimal integer in [lo, hi]
/// (no wrap-around: "4294967297" is refused where it does not fit, never
/// taken modulo 2^32). Throws UsageError "WHAT: ...".
long long parse_int(const std::string& what, const std::string& s, long long lo, long long hi);

}  // namespace bipose_cli

#define BIPOSE_SUBCOMMAND(ident, name, summary, fn) \
  static const ::bipose_cli::Registration bipose_subcommand_##ident{name, summary, fn}
