#include "json.hpp"

#include <cmath>
#include <cstdio>

#include "bipose/train/csv.hpp"  // format_double

namespace bipose::cli::exp {

Json& Json::operator[](const std::string& key) {
  if (kind_ == Kind::null) kind_ = Kind::object;
  return o_[key];
}

void Json::push(Json v) {
  if (kind_ == Kind::null) kind_ = Kind::array;
  a_.push_back(std::move(v));
}

const Json* Json::at(const std::string& dotted) const {
  const Json* v = this;
  std::size_t from = 0;
  while (true) {
    const std::size_t dot = dotted.find('.', from);
    const std::string key = dotted.substr(from, dot == std::string::npos ? std::string::npos : dot - from);
    if (!v->has(key)) return nullptr;
    v = &v->o_.at(key);
    if (dot == std::string::npos) return v;
    from = dot + 1;
  }
}

const double* Json::number_at(const std::string& dotted) const {
  const Json* v = at(dotted);
  return v != nullptr && v->kind_ == Kind::number && std::isfinite(v->n_) ? &v->n_ : nullptr;
}

namespace {
void quoted(std::string& out, const std::string& s) {
  out += '"';
  for (char c : s) {
    if (c == '"' || c == '\\') {
      out += '\\';
      out += c;
    } else if (static_cast<unsigned char>(c) < 0x20) {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\u%04x", unsigned(static_cast<unsigned char>(c)));
      out += buf;
    } else {
      out += c;
    }
  }
  out += '"';
}
}  // namespace

void Json::dump_to(std::string& out, int indent) const {
  const std::string pad(std::size_t(indent + 2), ' '), end(std::size_t(indent), ' ');
  switch (kind_) {
    case Kind::null: out += "null"; return;
    case Kind::boolean: out += b_ ? "true" : "false"; return;
    case Kind::number: out += std::isfinite(n_) ? bipose::train::format_double(n_) : "null"; return;
    case Kind::string: quoted(out, s_); return;
    case Kind::array:
      if (a_.empty()) {
        out += "[]";
        return;
      }
      out += "[\n";
      for (std::size_t i = 0; i < a_.size(); ++i) {
        out += pad;
        a_[i].dump_to(out, indent + 2);
        out += i + 1 < a_.size() ? ",\n" : "\n";
      }
      out += end + "]";
      return;
    case Kind::object:
      if (o_.empty()) {
        out += "{}";
        return;
      }
      out += "{\n";
      for (auto it = o_.begin(); it != o_.end(); ++it) {
        out += pad;
        quoted(out, it->first);
        out += ": ";
        it->second.dump_to(out, indent + 2);
        out += std::next(it) != o_.end() ? ",\n" : "\n";
      }
      out += end + "}";
      return;
  }
}

std::string Json::dump() const {
  std::string s;
  dump_to(s, 0);
  return s + "\n";
}

}  // namespace bipose::cli::exp
