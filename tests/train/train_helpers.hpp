// Shared helpers of the training tests: synthetic sweeping-like bimanual
// demonstrations, temporary folders, running the built `bipose` binary, and a
// tiny JSON reader for the reference models.
#pragma once

#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <random>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "bipose/core/columns.hpp"
#include "bipose/core/quaternion.hpp"

namespace train_test {

namespace fs = std::filesystem;

inline std::string bipose_bin() { return std::string(BIPOSE_BINARY_DIR) + "/tools/bipose"; }
inline std::string shared_dir() { return std::string(BIPOSE_SHARED_DIR); }
inline std::string pbdlib_dir() { return shared_dir() + "/data/pbdlib-data02"; }

/// A fresh temporary folder, removed at scope exit.
struct TempDir {
  fs::path path;
  explicit TempDir(const std::string& tag) {
    static int counter = 0;
    path = fs::temp_directory_path() /
           ("bipose_train_" + tag + "_" + std::to_string(::getpid()) + "_" + std::to_string(counter++));
    fs::remove_all(path);
    fs::create_directories(path);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
  std::string str(const std::string& name = "") const { return name.empty() ? path.string() : (path / name).string(); }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
};

inline void write_text(const std::string& path, const std::string& text) {
  std::ofstream f(path, std::ios::binary);
  f << text;
}
inline std::string read_text(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  std::ostringstream s;
  s << f.rdbuf();
  return s.str();
}

struct RunResult {
  int code = -1;
  std::string out, err;
};
/// Runs `bipose ARGS` (ARGS already shell-quoted), capturing stdout/stderr.
inline RunResult run_bipose(const std::string& args) {
  static int counter = 0;
  const std::string base = (fs::temp_directory_path() / ("bipose_run_" + std::to_string(::getpid()) + "_" +
                                                         std::to_string(counter++)))
                               .string();
  const std::string cmd = bipose_bin() + " " + args + " > " + base + ".out 2> " + base + ".err";
  const int st = std::system(cmd.c_str());
  RunResult r;
  r.code = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  r.out = read_text(base + ".out");
  r.err = read_text(base + ".err");
  std::remove((base + ".out").c_str());
  std::remove((base + ".err").c_str());
  return r;
}

// ---- synthetic bimanual demonstrations ------------------------------------

struct SynthOptions {
  double duration = 8.0;  // s
  double rate = 100.0;    // Hz
  bool flip_signs = false;  // randomly negate quaternions (same rotations)
};

inline std::string fmt(double v) {
  char b[40];
  std::snprintf(b, sizeof b, "%.17g", v);
  return b;
}

/// The generic pose sample of the training tests: t, px, py, pz, qw, qx, qy, qz, the
/// quaternion block at kPoseQ.
constexpr int kPoseD = 8;
constexpr int kPoseQ = 4;

/// Header line of a generic frames CSV for dimension D: [demo,]step,frame,
/// then A00 .. A(D-1)(D-1) row by row and b0 .. b(D-1).
inline std::string frame_header(int D, bool with_demo) {
  std::string h = with_demo ? "demo,step,frame" : "step,frame";
  for (int r = 0; r < D; ++r)
    for (int c = 0; c < D; ++c) h += ",A" + std::to_string(r) + std::to_string(c);
  for (int i = 0; i < D; ++i) h += ",b" + std::to_string(i);
  return h + "\n";
}

/// One sweeping-like demonstration as CSV text (demo index d varies the
/// object frame and the phase). Rows = duration * rate.
inline std::string synth_demo_csv(int d, const SynthOptions& o = {}) {
  using bipose::Quat;
  using bipose::Vec3;
  std::mt19937_64 g(1000u + static_cast<unsigned>(d));
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::ostringstream s;
  bipose::columns::put(s, bipose::columns::kDemo);
  s << ",extra\n";
  const int N = static_cast<int>(std::lround(o.duration * o.rate));
  const double ph = 0.2 * d;
  const Vec3<double> op(0.9 + 0.05 * d, -0.1 * d + 0.1, 0.0);
  const Quat<double> oq = bipose::qexp<double>(Vec3<double>(0.0, 0.0, 0.5 * (0.15 * d - 0.2)));
  const Quat<double> ql0 = bipose::qexp<double>(Vec3<double>(0.0, 0.5 * 1.2, 0.0));
  const Quat<double> qr0 = bipose::qexp<double>(Vec3<double>(0.5 * 0.3, 0.5 * 1.4, 0.0));
  for (int n = 0; n < N; ++n) {
    const double t = 0.5 + n / o.rate;  // offset start: time is taken relative to row 1
    const double w = 2.0 * M_PI * (t - 0.5) / 4.0 + ph;
    const double e = 1.0 + 0.1 * d;
    Vec3<double> pl(0.5 + 0.15 * std::sin(w) * e, 0.25 + 0.05 * std::cos(w), 0.4 + 0.1 * std::sin(2 * w));
    Vec3<double> pr(0.55 + 0.12 * std::sin(w + 0.3), -0.2 + 0.06 * std::cos(w), 0.2 + 0.08 * std::sin(2 * w + 0.2));
    Quat<double> ql = bipose::qmul(bipose::qexp<double>(0.5 * Vec3<double>(0.3 * std::sin(w), 0.2 * std::cos(w), 0.1 * (t - 0.5))), ql0);
    Quat<double> qr = bipose::qmul(bipose::qexp<double>(0.5 * Vec3<double>(0.25 * std::cos(w), 0.3 * std::sin(w), -0.1 * (t - 0.5))), qr0);
    Quat<double> qo = oq;
    if (o.flip_signs) {
      if (u(g) < 0.3) ql = -ql;
      if (u(g) < 0.3) qr = -qr;
      if (u(g) < 0.3) qo = -qo;
    }
    s << fmt(t);
    for (double v : {pl[0], pl[1], pl[2], ql[0], ql[1], ql[2], ql[3], pr[0], pr[1], pr[2], qr[0], qr[1], qr[2], qr[3],
                     op[0], op[1], op[2], qo[0], qo[1], qo[2], qo[3]})
      s << "," << fmt(v);
    s << ",note\n";
  }
  return s.str();
}

/// Writes demos demo0.csv .. demo{n-1}.csv into `dir`.
inline void write_synth_demos(const std::string& dir, int n, const SynthOptions& o = {}) {
  for (int d = 0; d < n; ++d) write_text(dir + "/demo" + std::to_string(d) + ".csv", synth_demo_csv(d, o));
}

// ---- tiny JSON reader (strict: refuses what is not JSON, e.g. nan, raw
// control characters in strings) --------------------------------------------

struct Json {
  enum Kind { null, boolean, number, string, array, object } kind = null;
  bool b = false;
  double num = 0.0;
  std::string str;
  std::vector<Json> arr;
  std::map<std::string, Json> obj;
  const Json& operator[](const std::string& k) const {
    auto it = obj.find(k);
    if (it == obj.end()) throw std::runtime_error("json: no key " + k);
    return it->second;
  }
  const Json& operator[](std::size_t i) const { return arr.at(i); }
};

class JsonParser {
 public:
  explicit JsonParser(const std::string& s) : s_(s) {}
  Json parse() {
    Json v = value();
    ws();
    if (i_ != s_.size()) throw std::runtime_error("json: trailing data");
    return v;
  }

 private:
  void ws() {
    while (i_ < s_.size() && std::isspace(static_cast<unsigned char>(s_[i_]))) ++i_;
  }
  Json value() {
    ws();
    if (i_ >= s_.size()) throw std::runtime_error("json: unexpected end");
    Json v;
    const char c = s_[i_];
    if (c == '{') {
      v.kind = Json::object;
      ++i_;
      ws();
      if (s_[i_] == '}') {
        ++i_;
        return v;
      }
      for (;;) {
        ws();
        const std::string k = value().str;
        ws();
        if (s_[i_++] != ':') throw std::runtime_error("json: expected :");
        v.obj[k] = value();
        ws();
        if (s_[i_] == ',') {
          ++i_;
          continue;
        }
        if (s_[i_++] != '}') throw std::runtime_error("json: expected }");
        return v;
      }
    }
    if (c == '[') {
      v.kind = Json::array;
      ++i_;
      ws();
      if (s_[i_] == ']') {
        ++i_;
        return v;
      }
      for (;;) {
        v.arr.push_back(value());
        ws();
        if (s_[i_] == ',') {
          ++i_;
          continue;
        }
        if (s_[i_++] != ']') throw std::runtime_error("json: expected ]");
        return v;
      }
    }
    if (c == '"') {
      v.kind = Json::string;
      ++i_;
      while (i_ < s_.size() && s_[i_] != '"') {
        if (static_cast<unsigned char>(s_[i_]) < 0x20) throw std::runtime_error("json: raw control character in a string");
        if (s_[i_] == '\\') {
          ++i_;
          if (i_ < s_.size() && s_[i_] == 'u') {  // \u00XX only (what bipose writes)
            if (i_ + 4 >= s_.size()) throw std::runtime_error("json: bad \\u escape");
            v.str += static_cast<char>(std::stoi(s_.substr(i_ + 1, 4), nullptr, 16));
            i_ += 5;
            continue;
          }
          if (i_ >= s_.size() || std::string("\"\\/bfnrt").find(s_[i_]) == std::string::npos)
            throw std::runtime_error("json: bad escape");
        }
        v.str += s_[i_++];
      }
      if (i_ >= s_.size()) throw std::runtime_error("json: unterminated string");
      ++i_;
      return v;
    }
    if (s_.compare(i_, 4, "null") == 0) {
      i_ += 4;
      return v;
    }
    for (const bool t : {true, false}) {
      const char* word = t ? "true" : "false";
      const std::size_t n = t ? 4 : 5;
      if (s_.compare(i_, n, word) == 0) {
        v.kind = Json::boolean;
        v.b = t;
        i_ += n;
        return v;
      }
    }
    v.kind = Json::number;
    // JSON's number grammar only (strtod alone would take nan, inf, hex).
    {
      std::size_t j = i_;
      auto digits = [&] {
        const std::size_t k = j;
        while (j < s_.size() && std::isdigit(static_cast<unsigned char>(s_[j]))) ++j;
        return j > k;
      };
      if (j < s_.size() && s_[j] == '-') ++j;
      if (!digits()) throw std::runtime_error("json: bad value at " + std::to_string(i_));
      if (j < s_.size() && s_[j] == '.' && (++j, !digits())) throw std::runtime_error("json: bad fraction");
      if (j < s_.size() && (s_[j] == 'e' || s_[j] == 'E')) {
        ++j;
        if (j < s_.size() && (s_[j] == '+' || s_[j] == '-')) ++j;
        if (!digits()) throw std::runtime_error("json: bad exponent");
      }
    }
    const char* b = s_.c_str() + i_;
    char* e = nullptr;
    v.num = std::strtod(b, &e);
    if (e == b) throw std::runtime_error("json: bad value");
    i_ += static_cast<std::size_t>(e - b);
    return v;
  }
  const std::string& s_;
  std::size_t i_ = 0;
};

inline Json parse_json(const std::string& s) { return JsonParser(s).parse(); }

}  // namespace train_test
