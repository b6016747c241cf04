// A small JSON value for the experiments' metrics.json: objects keep their
// keys sorted (std::map), numbers print as the shortest text that reads back
// exactly, and a non-finite number prints as null (JSON has no NaN).
#pragma once

#include <map>
#include <string>
#include <vector>

namespace bipose::cli::exp {

class Json {
 public:
  enum class Kind { null, number, string, boolean, array, object };
  Json() = default;
  Json(double v) : kind_(Kind::number), n_(v) {}  // NOLINT: implicit, as a literal reads
  Json(int v) : kind_(Kind::number), n_(v) {}     // NOLINT
  Json(const char* s) : kind_(Kind::string), s_(s) {}  // NOLINT
  Json(std::string s) : kind_(Kind::string), s_(std::move(s)) {}  // NOLINT
  static Json boolean(bool b) {
    Json j;
    j.kind_ = Kind::boolean;
    j.b_ = b;
    return j;
  }
  static Json array() {
    Json j;
    j.kind_ = Kind::array;
    return j;
  }
  static Json object() {
    Json j;
    j.kind_ = Kind::object;
    return j;
  }
  static Json numbers(const std::vector<double>& v) {
    Json j = array();
    for (double x : v) j.push(x);
    return j;
  }
  /// The member `key`, created (null) when absent; makes a null value an object.
  Json& operator[](const std::string& key);
  void push(Json v);
  Kind kind() const { return kind_; }
  bool is_object() const { return kind_ == Kind::object; }
  bool has(const std::string& key) const { return kind_ == Kind::object && o_.count(key) != 0; }
  double number() const { return n_; }
  bool truth() const { return b_; }
  const std::string& string() const { return s_; }
  const std::vector<Json>& items() const { return a_; }
  const std::map<std::string, Json>& members() const { return o_; }
  /// The value at a dotted path ("nominal.P2.left_to_mean_rmse_m"), or nullptr.
  const Json* at(const std::string& dotted) const;
  /// A number at a dotted path, or nullptr when absent, not a number or not finite.
  const double* number_at(const std::string& dotted) const;
  /// Indented text (2 spaces), keys sorted.
  std::string dump() const;

 private:
  void dump_to(std::string& out, int indent) const;
  Kind kind_ = Kind::null;
  double n_ = 0;
  bool b_ = false;
  std::string s_;
  std::vector<Json> a_;
  std::map<std::string, Json> o_;
};

}  // namespace bipose::cli::exp
