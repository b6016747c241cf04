// `bipose export MODEL --cpp FILE [--name SYMBOL] [--header FILE]`: the model
// file as a C++ source with a const byte array (flash-resident models in
// firmware). The model is validated first, like in every tool (core's reader
// at the host capacities; a warning when the float reader refuses it: a
// firmware float runtime could not load it).
//
// The generated source defines
//   extern const std::uint8_t SYMBOL[];      // the model file's bytes, 8-byte aligned
//   extern const std::size_t SYMBOL_size;    // its length
// and, with --header, writes a header declaring both.
#include <cstdio>
#include <sstream>
#include <string>
#include <vector>

#include "bipose/core/model_file.hpp"
#include "bipose/train/files.hpp"
#include "bipose/train/model_io.hpp"
#include "cli.hpp"

namespace {

constexpr const char* kUsage = "usage: bipose export MODEL --cpp FILE [--name SYMBOL] [--header FILE]";

// C++ keywords and alternative tokens (C++20, so a newer compiler reads the
// generated file too): none can name the array.
constexpr const char* kCppKeywords[] = {
    "alignas", "alignof", "and", "and_eq", "asm", "auto", "bitand", "bitor", "bool", "break", "case", "catch",
    "char", "char8_t", "char16_t", "char32_t", "class", "compl", "concept", "const", "consteval", "constexpr",
    "constinit", "const_cast", "continue", "co_await", "co_return", "co_yield", "decltype", "default", "delete",
    "do", "double", "dynamic_cast", "else", "enum", "explicit", "export", "extern", "false", "float", "for",
    "friend", "goto", "if", "inline", "int", "long", "mutable", "namespace", "new", "noexcept", "not", "not_eq",
    "nullptr", "operator", "or", "or_eq", "private", "protected", "public", "register", "reinterpret_cast",
    "requires", "return", "short", "signed", "sizeof", "static", "static_assert", "static_cast", "struct",
    "switch", "template", "this", "thread_local", "throw", "true", "try", "typedef", "typeid", "typename",
    "union", "unsigned", "using", "virtual", "void", "volatile", "wchar_t", "while", "xor", "xor_eq"};

// Names the generated file (global scope, after <cstddef> and <cstdint>)
// cannot declare as a variable, beyond keywords and '_' reservations.
bool starts(const std::string& s, const char* p) { return s.rfind(p, 0) == 0; }
bool ends(const std::string& s, const char* e) {
  const std::string x(e);
  return s.size() >= x.size() && s.compare(s.size() - x.size(), x.size(), x) == 0;
}
std::string clash(const std::string& s) {
  if (s == "std" || s == "posix" ||
      (s.size() > 3 && starts(s, "std") && s.find_first_not_of("0123456789", 3) == std::string::npos))
    return "a namespace reserved by the C++ standard (std, stdN, posix)";
  if (s == "main") return "the program's entry point: no global variable may be named main";
  // POSIX reserves the suffix for types; <cstdint> and <cstddef> declare ::uint8_t, ::size_t ...
  if (ends(s, "_t")) return "reserved for type names (the suffix _t: ::uint8_t, ::size_t ...)";
  // <cstdint>'s limit and constant macros (C reserves the pattern for <stdint.h>), <cstddef>'s.
  for (const char* m : {"_MIN", "_MAX", "_WIDTH", "_C"})
    if ((starts(s, "INT") || starts(s, "UINT")) && ends(s, m)) return "a macro name of <cstdint> (INT*/UINT*" + std::string(m) + ")";
  for (const char* m : {"SIZE_", "PTRDIFF_", "SIG_ATOMIC_", "WCHAR_", "WINT_"})
    for (const char* e : {"MIN", "MAX", "WIDTH"})
      if (s == std::string(m) + e) return "a macro name of <cstdint>";
  if (s == "NULL" || s == "offsetof") return "a macro name of <cstddef>";
  // GCC predefines these outside strict ISO mode (g++'s default, -std=gnu++17).
  if (s == "linux" || s == "unix" || s == "i386") return "a macro GCC predefines (g++ -std=gnu++17, its default)";
  return "";
}

// Why `s` cannot name the generated array (and `s`_size), or "" when it can:
// an identifier of ASCII letters, digits and '_', not a keyword, not reserved
// to the implementation (a leading '_' + capital, or "__" anywhere), and no
// clash with what the generated file sees at global scope (clash()).
std::string bad_symbol(const std::string& s) {
  auto alpha = [](char c) { return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || c == '_'; };
  if (s.empty() || !alpha(s[0])) return "not a C++ identifier (a letter or '_' first)";
  for (char c : s)
    if (!alpha(c) && !(c >= '0' && c <= '9')) return "not a C++ identifier (letters, digits and '_' only)";
  for (const char* k : kCppKeywords)
    if (s == k) return "a C++ keyword";
  if (s.find("__") != std::string::npos || (s[0] == '_' && s.size() > 1 && s[1] >= 'A' && s[1] <= 'Z'))
    return "reserved to the C++ implementation ('__' or '_' + capital)";
  return clash(s);
}

std::string help() {
  return std::string(kUsage) +
         "\n\nThe model file as a C++ source with a const byte array, for flash-resident models\n"
         "(docs/porting.md). The model is validated first.\n\noptions:\n"
         "  --cpp FILE | -o FILE  the generated source (required)\n"
         "  --name SYMBOL         the array's C++ identifier; SYMBOL_size holds its length (default bipose_model)\n"
         "  --header FILE         also write a header declaring both (default: none)\n";
}

int run_export(const bipose::cli::Args& args) {
  bipose::cli::ArgParser ap(args);
  std::string cpp, name = "bipose_model", header;
  std::string short_cpp;
  const bool have_long = ap.option("--cpp", cpp), have_o = ap.option("-o", short_cpp);
  if (have_long && have_o) throw bipose::cli::UsageError("--cpp and -o are one option (the generated source): give it once");
  if (have_o) cpp = short_cpp;
  const bool have_cpp = have_long || have_o;
  ap.option("--name", name);
  ap.option("--header", header);
  const auto pos = ap.positionals();
  if (pos.size() != 1 || !have_cpp) throw bipose::cli::UsageError(kUsage);
  const std::string why = bad_symbol(name);
  if (!why.empty()) throw bipose::cli::UsageError("--name: '" + name + "' is " + why);
  const std::string& path = pos[0];
  // Both outputs are checked before anything is read, and written together:
  // both temporaries complete, then both renames (docs/reliability.md).
  bipose::train::OutputFiles outputs;
  outputs.add(cpp, "--cpp");
  if (!header.empty()) outputs.add(header, "--header");
  outputs.not_input(path);
  // The one validity rule every tool applies (host capacities, bipose::train::parse_model).
  const std::vector<std::uint8_t> bytes = bipose::train::read_model_bytes(path);
  const bipose::train::HostModel m = bipose::train::parse_model(path, bytes);
  if (m.float_status != bipose::Status::ok) bipose::train::warn_float(stderr, "bipose export", path, m);
  const auto& in = m.info;
  std::ostringstream o;
  o << "// Generated by `bipose export " << path << " --cpp " << cpp << " --name " << name << "`.\n"
    << "// bipose model file (format " << bipose::kModelFormatVersion << "): schema "
    << (in.schema == bipose::Schema::bimanual ? "bimanual" : "generic") << ", "
    << (in.scalar == bipose::PayloadScalar::f32 ? "float32" : "float64") << ", D = " << in.D << ", K = " << in.K
    << ", P = " << in.P << ", " << bytes.size() << " bytes. Do not edit.\n"
    << "#include <cstddef>\n#include <cstdint>\n\n"
    << "extern const std::uint8_t " << name << "[];\n"
    << "extern const std::size_t " << name << "_size;\n\n"
    << "alignas(8) const std::uint8_t " << name << "[" << bytes.size() << "] = {";
  char buf[8];
  for (std::size_t i = 0; i < bytes.size(); ++i) {
    if (i % 16 == 0) o << "\n   ";
    std::snprintf(buf, sizeof buf, " 0x%02x,", unsigned(bytes[i]));
    o << buf;
  }
  o << "\n};\nconst std::size_t " << name << "_size = " << bytes.size() << ";\n";
  std::vector<std::string> contents{o.str()};
  if (!header.empty()) {
    std::ostringstream h;
    h << "// Generated by `bipose export` (model " << path << "). Do not edit.\n#pragma once\n"
      << "#include <cstddef>\n#include <cstdint>\n\n"
      << "extern const std::uint8_t " << name << "[];\n"
      << "extern const std::size_t " << name << "_size;\n";
    contents.push_back(h.str());
  }
  outputs.commit(contents);
  std::printf("%s: %zu bytes -> %s (symbol %s)\n", path.c_str(), bytes.size(), cpp.c_str(), name.c_str());
  return 0;
}

}  // namespace
BIPOSE_SUBCOMMAND(export_cpp, "export", "a model file as a C++ source with a const byte array (--cpp FILE)", run_export, help);
