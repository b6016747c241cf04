// `bipose <subcommand> ...`: dispatch only. Exit code 0 on success, 2 on a
// usage or input error (one line with the reason); `experiments` exits 1 when
// its pipeline fails. `bipose NAME --help` (or -h) prints the
// subcommand's options with their defaults and units, exit 0.
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <string>

#include "cli.hpp"

namespace bipose::cli {

namespace {
std::vector<Subcommand>& registry() {
  static std::vector<Subcommand> r;
  return r;
}
}  // namespace

Registration::Registration(const char* name, const char* summary, Handler run, Help help) {
  registry().push_back({name, summary, run, help});
}

std::string format(const char* fmt, ...) {
  va_list ap;
  va_start(ap, fmt);
  va_list copy;
  va_copy(copy, ap);
  const int n = std::vsnprintf(nullptr, 0, fmt, copy);
  va_end(copy);
  std::string out(n > 0 ? std::size_t(n) : 0u, '\0');
  if (n > 0) std::vsnprintf(out.data(), out.size() + 1, fmt, ap);
  va_end(ap);
  return out;
}
const std::vector<Subcommand>& subcommands() { return registry(); }

bool ArgParser::flag(const std::string& name) {
  for (std::size_t i = 0; i < args_.size(); ++i)
    if (!used_[i] && args_[i] == name) {
      used_[i] = true;
      return true;
    }
  return false;
}

bool ArgParser::option(const std::string& name, std::string& value) {
  for (std::size_t i = 0; i < args_.size(); ++i) {
    if (used_[i]) continue;
    if (args_[i] == name) {
      if (i + 1 >= args_.size()) throw UsageError("option " + name + " needs a value");
      used_[i] = used_[i + 1] = true;
      value = args_[i + 1];
      return true;
    }
    if (args_[i].rfind(name + "=", 0) == 0) {
      used_[i] = true;
      value = args_[i].substr(name.size() + 1);
      return true;
    }
  }
  return false;
}

std::string ArgParser::option_or(const std::string& name, const std::string& fallback) {
  std::string v;
  return option(name, v) ? v : fallback;
}

std::vector<std::string> ArgParser::positionals() {
  std::vector<std::string> out;
  for (std::size_t i = 0; i < args_.size(); ++i) {
    if (used_[i]) continue;
    if (args_[i].size() > 1 && args_[i][0] == '-' && !(args_[i][1] >= '0' && args_[i][1] <= '9'))
      throw UsageError("unknown option " + args_[i]);
    out.push_back(args_[i]);
  }
  return out;
}

std::array<double, 7> parse_pose(const std::string& what, const std::string& s) {
  std::array<double, 7> x{};
  std::size_t n = 0, from = 0;
  while (true) {
    const std::size_t comma = s.find(',', from);
    if (n == x.size()) throw UsageError(what + " needs 7 numbers px,py,pz,qw,qx,qy,qz, got " + s);
    x[n++] = parse_double(what, s.substr(from, comma == std::string::npos ? std::string::npos : comma - from));
    if (comma == std::string::npos) break;
    from = comma + 1;
  }
  if (n != x.size()) throw UsageError(what + " needs 7 numbers px,py,pz,qw,qx,qy,qz, got " + s);
  const double norm = std::sqrt(x[3] * x[3] + x[4] * x[4] + x[5] * x[5] + x[6] * x[6]);
  if (!(norm > 1e-9)) throw UsageError(what + ": zero quaternion");
  for (std::size_t i = 3; i < 7; ++i) x[i] /= norm;
  return x;
}

double parse_double(const std::string& what, const std::string& s) {
  char* end = nullptr;
  errno = 0;
  const double v = std::strtod(s.c_str(), &end);
  if (s.empty() || end != s.c_str() + s.size()) throw UsageError(what + ": not a number: '" + s + "'");
  if (!std::isfinite(v) || (errno == ERANGE && std::fabs(v) > 1.0))
    throw UsageError(what + ": not a finite number: '" + s + "'");
  return v;
}

long long parse_int(const std::string& what, const std::string& s, long long lo, long long hi) {
  const std::string range = std::to_string(lo) + ".." + std::to_string(hi);
  char* end = nullptr;
  errno = 0;
  const long long v = std::strtoll(s.c_str(), &end, 10);
  if (s.empty() || end != s.c_str() + s.size() || std::isspace(static_cast<unsigned char>(s[0])))
    throw UsageError(what + ": not an integer: '" + s + "' (expected " + range + ")");
  if (errno == ERANGE || v < lo || v > hi) throw UsageError(what + ": " + s + " is outside " + range);
  return v;
}

}  // namespace bipose::cli

namespace {
void usage(std::FILE* f) {
  std::fprintf(f, "usage: bipose <subcommand> [options]\n\nsubcommands:\n");
  for (const auto& s : bipose::cli::subcommands()) std::fprintf(f, "  %-12s %s\n", s.name, s.summary);
  std::fprintf(f, "\n`bipose SUBCOMMAND --help` lists its options with their defaults and units.\n");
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
    for (int i = 2; i < argc; ++i)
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
