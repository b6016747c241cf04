#include "bipose/train/csv.hpp"

#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>

namespace bipose::train {

namespace {
std::string trim(const std::string& s) {
  std::size_t a = 0, b = s.size();
  while (a < b && (s[a] == ' ' || s[a] == '\t')) ++a;
  while (b > a && (s[b - 1] == ' ' || s[b - 1] == '\t')) --b;
  return s.substr(a, b - a);
}

std::vector<std::string> split(const std::string& line) {
  std::vector<std::string> out;
  std::size_t start = 0;
  for (;;) {
    const std::size_t c = line.find(',', start);
    if (c == std::string::npos) {
      out.push_back(trim(line.substr(start)));
      return out;
    }
    out.push_back(trim(line.substr(start, c - start)));
    start = c + 1;
  }
}
}  // namespace

CsvTable CsvTable::read(const std::string& path) {
  const std::vector<std::uint8_t> bytes = read_file_bytes(path, kMaxCsvBytes);
  return parse(path, std::string(bytes.begin(), bytes.end()));
}

CsvTable CsvTable::parse(const std::string& name, const std::string& text) {
  CsvTable t;
  t.file_ = name;
  bool any = false;
  for (char ch : text)
    if (ch != ' ' && ch != '\t' && ch != '\r' && ch != '\n') any = true;
  if (!any) throw InputError(name + ": empty file");
  if (text.compare(0, 3, "\xEF\xBB\xBF") == 0)
    throw InputError(name + ":1:1: the file starts with a UTF-8 byte-order mark (bytes EF BB BF); save it as "
                            "UTF-8 without BOM (or ASCII)");
  // Binary data: NUL or control bytes other than tab/CR/LF.
  {
    int line = 1, col = 1;
    for (char ch : text) {
      const unsigned char u = static_cast<unsigned char>(ch);
      if (u == '\n') {
        ++line;
        col = 1;
        continue;
      }
      if ((u < 0x20 && u != '\t' && u != '\r') || u == 0x7F) {
        char hex[8];
        std::snprintf(hex, sizeof hex, "0x%02X", unsigned(u));
        throw InputError(name + ":" + std::to_string(line) + ":" + std::to_string(col) +
                         ": binary data (byte " + hex + "), not a CSV text file");
      }
      ++col;
    }
  }
  std::size_t pos = 0;
  int lineno = 0;
  bool have_header = false;
  while (pos <= text.size()) {
    std::size_t nl = text.find('\n', pos);
    if (nl == std::string::npos) nl = text.size();
    std::string line = text.substr(pos, nl - pos);
    pos = nl + 1;
    ++lineno;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (trim(line).empty()) {
      if (nl >= text.size()) break;
      continue;
    }
    const std::string at = name + ":" + std::to_string(lineno) + ":";
    if (trim(line)[0] == '#')
      throw InputError(at + " a comment line ('" + trim(line).substr(0, 40) + "')" +
                       (have_header ? "" : " above the header") +
                       "; these CSV files have no comments: the first line is the header, every other line a row");
    std::vector<std::string> f = split(line);
    if (!have_header) {
      t.header_ = f;
      t.header_line_ = lineno;
      for (std::size_t i = 0; i < f.size(); ++i) {
        const std::string col = at + std::to_string(i + 1) + ": ";
        if (f[i].empty()) throw InputError(col + "empty column name in header");
        for (char sep : {';', '\t'})
          if (f[i].find(sep) != std::string::npos)
            throw InputError(col + (sep == ';' ? "';'" : "a tab") + " in the header name '" + f[i].substr(0, 40) +
                             "': fields are separated by ',' and numbers use '.' as the decimal point (a file "
                             "written with ';' and decimal commas must be converted)");
      }
      have_header = true;
    } else {
      if (f.size() != t.header_.size())
        throw InputError(name + ":" + std::to_string(lineno) + ": expected " + std::to_string(t.header_.size()) +
                         " fields as in the header, got " + std::to_string(f.size()));
      t.rows_.push_back(std::move(f));
      t.lines_.push_back(lineno);
    }
    if (nl >= text.size()) break;
  }
  if (t.rows_.empty()) throw InputError(name + ": header only, no data rows");
  return t;
}

int CsvTable::find(const std::string& name) const {
  int found = -1;
  for (std::size_t i = 0; i < header_.size(); ++i)
    if (header_[i] == name) {
      if (found >= 0)
        throw InputError(file_ + ":" + std::to_string(header_line_) + ":" + std::to_string(i + 1) +
                         ": duplicate column name '" + name + "' (also column " + std::to_string(found + 1) +
                         "): which one is meant is ambiguous");
      found = static_cast<int>(i);
    }
  return found;
}

int CsvTable::require(const std::string& name) const {
  const int c = find(name);
  if (c >= 0) return c;
  std::string msg = file_ + ":" + std::to_string(header_line_) + ": missing column '" + name + "'";
  auto lower = [](std::string x) {
    for (char& ch : x) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
    return x;
  };
  for (const std::string& h : header_)
    if (lower(h) == lower(name)) msg += " (there is '" + h + "'; column names are case-sensitive)";
  throw InputError(msg);
}

std::string CsvTable::where(std::size_t row, int col) const {
  std::string s = file_ + ":" + std::to_string(lines_[row]);
  if (col >= 0) s += ":" + std::to_string(col + 1);
  return s + ": ";
}

double CsvTable::number(std::size_t row, int col) const {
  const std::string& s = rows_[row][std::size_t(col)];
  const std::string cname = header_[std::size_t(col)];
  if (s.empty()) throw InputError(where(row, col) + "empty field in column '" + cname + "'");
  errno = 0;
  char* end = nullptr;
  const double v = std::strtod(s.c_str(), &end);
  if (end != s.c_str() + s.size())
    throw InputError(where(row, col) + "not a number in column '" + cname + "': '" + s + "'");
  if (!std::isfinite(v)) throw InputError(where(row, col) + "non-finite value in column '" + cname + "': '" + s + "'");
  if (std::fabs(v) > kMaxInputMagnitude)
    throw InputError(where(row, col) + "value " + s + " in column '" + cname + "' is outside the input range +-1e12");
  return v;
}

int first_non_finite_line(const std::string& csv) {
  int line = 0;
  std::size_t pos = 0;
  while (pos < csv.size()) {
    std::size_t nl = csv.find('\n', pos);
    if (nl == std::string::npos) nl = csv.size();
    ++line;
    if (line > 1)
      for (const std::string& f : split(csv.substr(pos, nl - pos))) {
        char* end = nullptr;
        const double v = std::strtod(f.c_str(), &end);
        // A field that is a whole number must be finite; a word (a status name) is text.
        if (f.empty() || (end == f.c_str() + f.size() && !std::isfinite(v))) return line;
      }
    pos = nl + 1;
  }
  return 0;
}

std::string format_double(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

std::string format_g6(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

}  // namespace bipose::train
