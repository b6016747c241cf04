// libFuzzer harness: the `bipose` option parser (tools/cli.cpp) on hostile
// command lines, in process; no file is read or written.
//
// Input: byte 0 picks the order of the lookups (the parser is looked up by
// name in any order: the outcome must not depend on it), the rest is the
// argument list, arguments separated by NUL (at most 64).
//
// The lookups are those of the subcommands: flags, options with a value,
// a repeatable option with key=value specs, a pose, integers and numbers
// with ranges, a dependent option (only_if), then positionals().
//
// Invariants (abort): the only failure is a thrown bipose::cli::UsageError;
// its message is one line; numbers are finite and within their range, and
// read back as themselves through format_number; a pose has |x| <=
// kMaxInputMagnitude and a unit quaternion, and format_pose reads back as it;
// an accepted command line has no positional that looks like an option
// unless it comes after "--"; the same command line gives the same outcome
// (accepted or refused) in every lookup order.
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <string>
#include <vector>

#include "bipose/train/csv.hpp"
#include "cli.hpp"

namespace {

using namespace bipose::cli;

[[noreturn]] void fail(const char* what) {
  std::fprintf(stderr, "fuzz_cli_args: invariant violated: %s\n", what);
  std::abort();
}

void check_number(double v) {
  if (!std::isfinite(v)) fail("a number option returned a non-finite value");
  if (std::strtod(format_number(v).c_str(), nullptr) != v) fail("format_number does not read back");
}

// One subcommand-like parse in lookup order `order` (0..5). Returns whether it was accepted.
bool parse(const Args& args, unsigned order) {
  ArgParser ap(args);
  std::string v;
  auto step = [&](unsigned which) {
    switch (which) {
      case 0:
        (void)ap.flag("--quiet");
        (void)ap.flag("--json");
        break;
      case 1:
        (void)ap.option("-o", v);
        (void)ap.option_or("--order", "product-then-gmr");
        break;
      case 2:
        for (const std::string& spec : ap.options("--perturb")) {
          const auto kv = parse_key_values("--perturb", spec, {"arm", "t0", "t1", "fx"});
          for (const auto& [k, x] : kv)
            if (k != "arm") check_number(parse_double(k, x));
        }
        break;
      case 3:
        if (ap.option("--object-pose", v)) {
          const auto p = parse_pose("--object-pose", v);
          double n2 = 0;
          for (std::size_t i = 0; i < 7; ++i) {
            check_number(p[i]);
            if (std::fabs(p[i]) > bipose::train::kMaxInputMagnitude) fail("a pose number beyond kMaxInputMagnitude");
            if (i >= 3) n2 += p[i] * p[i];
          }
          if (!(std::fabs(n2 - 1.0) < 1e-12)) fail("a pose quaternion is not unit");
          const double a[7] = {p[0], p[1], p[2], p[3], p[4], p[5], p[6]};
          const auto back = parse_pose("--object-pose", format_pose(a));
          for (std::size_t i = 0; i < 7; ++i)
            if (!(std::fabs(back[i] - p[i]) <= 1e-15 * (1.0 + std::fabs(p[i])))) fail("format_pose does not read back");
        }
        break;
      case 4:
        if (ap.option("--states", v)) {
          const long long k = parse_int("--states", v, 1, 64);
          if (k < 1 || k > 64) fail("parse_int outside its range");
        }
        if (ap.option("--tol", v)) check_number(parse_double("--tol", v));
        break;
      case 5:
        (void)ap.option("--gains", v);
        (void)ap.option("--zeta", v);
        ap.only_if(ap.given("--gains"), {"--zeta"}, "without --gains");
        break;
      default:
        break;
    }
  };
  for (unsigned i = 0; i < 6; ++i) step((i + order) % 6);
  const std::vector<std::string> pos = ap.positionals();
  bool has_end = false;
  for (const std::string& a : args) has_end = has_end || a == kEndOfOptions;
  if (!has_end)
    for (const std::string& p : pos)
      if (p.size() > 1 && p[0] == '-' && !(p[1] >= '0' && p[1] <= '9')) fail("an option-like positional was accepted");
  return true;
}

bool outcome(const Args& args, unsigned order) {
  try {
    return parse(args, order);
  } catch (const UsageError& e) {
    const std::string m = e.what();
    if (m.find('\n') != std::string::npos) {
      // A value the user typed may hold a newline; the parser's own words never do.
      bool typed = false;
      for (const std::string& a : args) typed = typed || a.find('\n') != std::string::npos;
      if (!typed) fail("a refusal of more than one line");
    }
    if (one_line(m).find('\n') != std::string::npos) fail("one_line left a newline");
    return false;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "unexpected exception: %s\n", e.what());
    fail("an exception other than UsageError");
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  Args args(1);
  for (std::size_t i = 1; i < size; ++i) {
    if (data[i] == 0) {
      if (args.size() == 64) break;
      args.emplace_back();
    } else {
      args.back() += static_cast<char>(data[i]);
    }
  }
  const bool first = outcome(args, data[0] % 6u);
  // The lookup order must not change what is accepted.
  if (outcome(args, (data[0] / 6u) % 6u) != first) fail("the outcome depends on the lookup order");
  return 0;
}
