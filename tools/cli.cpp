// The option parser and number parsers of the `bipose` command line
// (tools/cli.hpp). No subcommand here: those are tools/cmd_*.cpp.
#include "cli.hpp"

#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <cstdlib>

#include "bipose/train/bimanual.hpp"  // kQuatNormTol: the rule of a quaternion in a pose file
#include "bipose/train/csv.hpp"       // kMaxInputMagnitude: the range of every number read

namespace bipose::cli {

namespace {
std::vector<Subcommand>& registry() {
  static std::vector<Subcommand> r;
  return r;
}

bool looks_like_option(const std::string& a) {
  // "-" alone is a file name (stdin by convention), "-1.5" a number.
  return a.size() > 1 && a[0] == '-' && !(a[1] >= '0' && a[1] <= '9');
}

std::vector<std::string> split(const std::string& s, char sep) {
  std::vector<std::string> out;
  std::size_t from = 0;
  for (;;) {
    const std::size_t c = s.find(sep, from);
    out.push_back(s.substr(from, c == std::string::npos ? std::string::npos : c - from));
    if (c == std::string::npos) return out;
    from = c + 1;
  }
}
}  // namespace

Registration::Registration(const char* name, const char* summary, Handler run, Help help) {
  registry().push_back({name, summary, run, help});
}

const std::vector<Subcommand>& subcommands() { return registry(); }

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

std::string format_number(double v) {
  char buf[40];
  // A whole number of at most 7 digits as such ("3600", not "3.6e+03").
  if (std::isfinite(v) && v == std::trunc(v) && std::fabs(v) < 1e6) {
    std::snprintf(buf, sizeof buf, "%.0f", v == 0.0 ? 0.0 : v);
    return buf;
  }
  for (int p = 1; p <= 17; ++p) {
    std::snprintf(buf, sizeof buf, "%.*g", p, v);
    if (!std::isfinite(v) || std::strtod(buf, nullptr) == v) break;
  }
  return buf;
}

void throw_outside(const std::string& what, double v, double lo, double hi, const std::string& unit) {
  throw UsageError(what + ": " + format_number(v) + " is outside [" + format_number(lo) + ", " + format_number(hi) + "]" +
                   (unit.empty() ? "" : " " + unit));
}

std::string one_line(const std::string& s) {
  std::string out;
  for (char c : s) {
    const bool blank = c == '\n' || c == '\r' || c == '\t' || c == ' ';
    if (blank) {
      if (!out.empty() && out.back() != ' ') out += ' ';
    } else {
      out += c;
    }
  }
  while (!out.empty() && out.back() == ' ') out.pop_back();
  return out;
}

ArgParser::ArgParser(const Args& a) : args_(a), used_(a.size(), false), end_(a.size()) {
  for (std::size_t i = 0; i < a.size(); ++i)
    if (a[i] == kEndOfOptions) {
      end_ = i;
      break;
    }
}

std::vector<std::pair<std::size_t, bool>> ArgParser::find(const std::string& name, bool takes_value) const {
  std::vector<std::pair<std::size_t, bool>> hits;
  for (std::size_t i = 0; i < end_; ++i) {
    if (used_[i]) continue;
    if (args_[i] == name) {
      hits.emplace_back(i, takes_value);
      // Its value is not an occurrence (an option-like word is never a value:
      // so no lookup order changes what a word is).
      if (takes_value && i + 1 < end_ && !looks_like_option(args_[i + 1])) ++i;
    } else if (args_[i].size() > name.size() && args_[i].compare(0, name.size() + 1, name + "=") == 0) {
      hits.emplace_back(i, false);
    }
  }
  return hits;
}

namespace {
[[noreturn]] void twice(const std::string& name, std::size_t n) {
  throw UsageError("option " + name + " given " + (n == 2 ? std::string("twice") : std::to_string(n) + " times"));
}
}  // namespace

bool ArgParser::flag(const std::string& name) {
  const auto hits = find(name, false);
  if (hits.empty()) return false;
  for (const auto& h : hits)
    if (args_[h.first] != name) throw UsageError("option " + name + " takes no value: '" + args_[h.first] + "'");
  if (hits.size() > 1) twice(name, hits.size());
  used_[hits[0].first] = true;
  given_.insert(name);
  return true;
}

bool ArgParser::option(const std::string& name, std::string& value) {
  const auto hits = find(name, true);
  if (hits.empty()) return false;
  if (hits.size() > 1) twice(name, hits.size());
  const std::vector<std::string> v = options(name);
  value = v[0];
  return true;
}

std::vector<std::string> ArgParser::options(const std::string& name) {
  std::vector<std::string> out;
  for (const auto& [i, separate] : find(name, true)) {
    if (separate) {
      if (i + 1 >= end_ || used_[i + 1] || looks_like_option(args_[i + 1]))
        throw UsageError("option " + name + " needs a value" +
                         (i + 1 == end_ && end_ < args_.size() ? std::string(" (\"--\" ends the options, it is not a value)")
                          : i + 1 < end_ ? " (" + args_[i + 1] + " is an option; write " + name + "=" + args_[i + 1] +
                                               " for a value that starts with '-')"
                                         : std::string()));
      used_[i] = used_[i + 1] = true;
      out.push_back(args_[i + 1]);
    } else {
      used_[i] = true;
      out.push_back(args_[i].substr(name.size() + 1));
    }
    given_.insert(name);
  }
  return out;
}

std::string ArgParser::option_or(const std::string& name, const std::string& fallback) {
  std::string v;
  return option(name, v) ? v : fallback;
}

std::string ArgParser::no_effect(bool effective, std::initializer_list<const char*> names, const std::string& why) const {
  if (!effective)
    for (const char* n : names)
      if (given(n)) return std::string(n) + " has no effect " + why;
  return "";
}

void ArgParser::only_if(bool effective, std::initializer_list<const char*> names, const std::string& why) const {
  if (const std::string m = no_effect(effective, names, why); !m.empty()) throw UsageError(m);
}

std::vector<std::string> ArgParser::positionals() {
  std::vector<std::string> out;
  for (std::size_t i = 0; i < args_.size(); ++i) {
    if (i == end_ || (i < end_ && used_[i])) continue;
    if (i < end_ && looks_like_option(args_[i]))
      throw UsageError("unknown option " + args_[i] + " (a file whose name starts with '-' goes after --)");
    out.push_back(args_[i]);
  }
  return out;
}

double parse_double(const std::string& what, const std::string& s) {
  char* end = nullptr;
  errno = 0;
  if (s.empty() || std::isspace(static_cast<unsigned char>(s[0]))) throw UsageError(what + ": not a number: '" + s + "'");
  const double v = std::strtod(s.c_str(), &end);
  if (end != s.c_str() + s.size()) throw UsageError(what + ": not a number: '" + s + "'");
  if (!std::isfinite(v) || (errno == ERANGE && std::fabs(v) > 1.0))
    throw UsageError(what + ": not a finite number: '" + s + "'");
  return v;
}

double parse_input_number(const std::string& what, const std::string& s) {
  const double v = parse_double(what, s);
  if (std::fabs(v) > bipose::train::kMaxInputMagnitude)
    throw UsageError(what + ": " + s + " is outside +-" + format_number(bipose::train::kMaxInputMagnitude) +
                     ", the range of every number bipose reads (docs/data-formats.md)");
  return v;
}

std::array<double, 7> parse_pose(const std::string& what, const std::string& s) {
  const std::vector<std::string> items = split(s, ',');
  if (items.size() != 7)
    throw UsageError(what + " needs 7 numbers px,py,pz,qw,qx,qy,qz, got " + std::to_string(items.size()) + ": '" + s + "'");
  std::array<double, 7> x{};
  for (std::size_t i = 0; i < 7; ++i) x[i] = parse_input_number(what, items[i]);
  // |x| <= 1e12: the sum of squares cannot overflow.
  const double norm = std::sqrt(x[3] * x[3] + x[4] * x[4] + x[5] * x[5] + x[6] * x[6]);
  if (norm == 0.0) throw UsageError(what + ": zero quaternion qw,qx,qy,qz (a rotation needs norm 1)");
  if (!(std::fabs(norm - 1.0) <= bipose::train::kQuatNormTol))
    throw UsageError(what + ": the quaternion qw,qx,qy,qz has norm " + format_number(norm) + ", not within " +
                     format_number(bipose::train::kQuatNormTol) + " of 1 (the rule of a quaternion in a pose file)");
  for (std::size_t i = 3; i < 7; ++i) x[i] /= norm;
  return x;
}

std::string format_pose(const double (&pose)[7]) {
  std::string s;
  for (int i = 0; i < 7; ++i) s += (i ? "," : "") + format_number(pose[i]);
  return s;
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

std::map<std::string, std::string> parse_key_values(const std::string& what, const std::string& s,
                                                    std::initializer_list<const char*> keys) {
  std::map<std::string, std::string> out;
  if (s.empty()) throw UsageError(what + ": empty (expected key=value,...)");
  for (const std::string& item : split(s, ',')) {
    const std::size_t eq = item.find('=');
    if (eq == std::string::npos) throw UsageError(what + ": '" + item + "' is not key=value");
    const std::string k = item.substr(0, eq);
    bool known = false;
    for (const char* key : keys) known = known || k == key;
    if (!known) {
      std::string list;
      for (const char* key : keys) list += (list.empty() ? "" : ", ") + std::string(key);
      throw UsageError(what + ": unknown key '" + k + "' (keys: " + list + ")");
    }
    if (!out.emplace(k, item.substr(eq + 1)).second) throw UsageError(what + ": key '" + k + "' given twice");
  }
  return out;
}

}  // namespace bipose::cli
