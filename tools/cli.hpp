// The `bipose` command line: each subcommand lives in its own cmd_*.cpp and
// registers itself here, so the tool stays thin (argument parsing + wiring).
#pragma once

#include <array>
#include <climits>
#include <stdexcept>
#include <string>
#include <vector>

namespace bipose::cli {

using Args = std::vector<std::string>;  // arguments after the subcommand name
using Handler = int (*)(const Args&);
/// `bipose NAME --help`: usage, then every option with its default and unit.
/// A function, so the defaults are printed from the code's own defaults.
using Help = std::string (*)();

struct Subcommand {
  const char* name;
  const char* summary;
  Handler run;
  Help help;
};

/// Registers a subcommand at static-initialisation time.
struct Registration {
  Registration(const char* name, const char* summary, Handler run, Help help);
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
/// A pose "px,py,pz,qw,qx,qy,qz" (--object-pose): 7 finite numbers, the
/// quaternion normalised; a zero quaternion or another count throws UsageError.
std::array<double, 7> parse_pose(const std::string& what, const std::string& s);
/// The one integer parser of every subcommand: a decimal integer in [lo, hi]
/// (no wrap-around: "4294967297" is refused where it does not fit, never
/// taken modulo 2^32). Throws UsageError "WHAT: ...".
long long parse_int(const std::string& what, const std::string& s, long long lo, long long hi);
/// printf-style formatting into a std::string (help texts with defaults).
std::string format(const char* fmt, ...) __attribute__((format(printf, 1, 2)));

}  // namespace bipose::cli

#define BIPOSE_SUBCOMMAND(ident, name, summary, fn, help) \
  static const ::bipose::cli::Registration bipose_subcommand_##ident{name, summary, fn, help}
