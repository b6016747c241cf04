// The `bipose` command line: each subcommand lives in its own cmd_*.cpp and
// registers itself here, so the tool stays thin (argument parsing + wiring).
// The parser (tools/cli.cpp) is a small library of its own, linked by the
// tool and by the fuzz harness fuzz/fuzz_cli_args.cpp.
#pragma once

#include <array>
#include <climits>
#include <initializer_list>
#include <map>
#include <set>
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

/// The end of the options: every argument after the first "--" is a
/// positional (a file named "-x"), as in POSIX tools; "--" itself is never
/// an option's value (write --name=-- for that).
constexpr const char* kEndOfOptions = "--";

/// The one option parser of every subcommand. Lookups are by name, in any
/// order; `positionals()` comes last and refuses whatever no lookup took.
///  - an option (or flag) given twice is refused ("option --states given
///    twice"), except through `options()` (repeatable ones, e.g. --perturb);
///  - a flag given a value (--quiet=1) is refused;
///  - a word that looks like an option ("-x", "--name"; not "-" or "-1.5")
///    is never taken as the value of the option before it: "-o --quiet" is
///    refused ("-o needs a value"), "-o=--quiet" names the file "--quiet".
///    So the order of the lookups never changes what a word is;
///  - `only_if` refuses options that cannot take effect (one mechanism for
///    every "X is ignored without Y").
class ArgParser {
 public:
  explicit ArgParser(const Args& a);
  bool flag(const std::string& name);                           // --name
  bool option(const std::string& name, std::string& value);     // --name VALUE, --name=VALUE (or -o VALUE)
  std::string option_or(const std::string& name, const std::string& fallback);
  std::vector<std::string> options(const std::string& name);    // a repeatable option, every value in order
  /// Whether a lookup found `name` on the command line.
  bool given(const std::string& name) const { return given_.count(name) > 0; }
  /// When `effective` is false, the first of `names` given is refused:
  /// "OPTION has no effect WHY" (e.g. "without --gains variable").
  void only_if(bool effective, std::initializer_list<const char*> names, const std::string& why) const;
  /// The same words as only_if, returned instead of thrown ("" when none):
  /// for an option a script may pass to every run, which gets a warning.
  std::string no_effect(bool effective, std::initializer_list<const char*> names, const std::string& why) const;
  std::vector<std::string> positionals();  // everything not consumed; call last
 private:
  const Args& args_;
  std::vector<bool> used_;
  std::size_t end_;  // index of the first "--", or args_.size()
  std::set<std::string> given_;
  // Indices of the unused occurrences of `name` before end_: (index, has separate value).
  std::vector<std::pair<std::size_t, bool>> find(const std::string& name, bool takes_value) const;
};

/// A finite number (strtod, the whole text, no leading blank); "nan", "inf" and overflow refused.
double parse_double(const std::string& what, const std::string& s);
/// parse_double within the range of every number bipose reads from a file
/// (|x| <= bipose::train::kMaxInputMagnitude, train/include/bipose/train/csv.hpp).
double parse_input_number(const std::string& what, const std::string& s);
/// A pose "px,py,pz,qw,qx,qy,qz" (--object-pose), read by the rules of a pose
/// in a file (train/src/bimanual.cpp): 7 numbers of parse_input_number, the
/// quaternion's norm within bipose::train::kQuatNormTol of 1, then normalised.
/// Anything else throws UsageError.
std::array<double, 7> parse_pose(const std::string& what, const std::string& s);
/// The text of a pose that parse_pose reads back as exactly (p, q): the
/// defaults of --help. q is w-first, as bipose::Quat.
std::string format_pose(const double (&pose)[7]);
/// The one integer parser of every subcommand: a decimal integer in [lo, hi]
/// (no wrap-around: "4294967297" is refused where it does not fit, never
/// taken modulo 2^32). Throws UsageError "WHAT: ...".
long long parse_int(const std::string& what, const std::string& s, long long lo, long long hi);
/// "k1=v1,k2=v2,...": each key one of `keys`, at most once; returns key -> value
/// text. Throws UsageError "WHAT: ..." (not key=value, unknown key, repeated key).
std::map<std::string, std::string> parse_key_values(const std::string& what, const std::string& s,
                                                    std::initializer_list<const char*> keys);
/// The shortest text that reads back as exactly `v` (%.1g .. %.17g; a whole
/// number below 1e6 in digits, "3600", as %g would): numbers in messages and --help, so
/// "X is outside [lo, hi]" is true as printed.
std::string format_number(double v);
/// "WHAT: V is outside [LO, HI]UNIT" with format_number, as a UsageError.
[[noreturn]] void throw_outside(const std::string& what, double v, double lo, double hi, const std::string& unit = "");
/// printf-style formatting into a std::string (help texts with defaults).
std::string format(const char* fmt, ...) __attribute__((format(printf, 1, 2)));
/// One line of an error message: newlines and runs of blanks become one
/// space (Simbody's exceptions are several lines).
std::string one_line(const std::string& s);

}  // namespace bipose::cli

#define BIPOSE_SUBCOMMAND(ident, name, summary, fn, help) \
  static const ::bipose::cli::Registration bipose_subcommand_##ident{name, summary, fn, help}
