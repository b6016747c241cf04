#include "bipose/train/bimanual.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iterator>

#include "bipose/core/columns.hpp"
#include "bipose/train/csv.hpp"

namespace bipose::train {

using bipose::Pose;
using bipose::Quat;
using bipose::Vec3;

namespace {
std::string g6(double v) { return bipose::train::format_g6(v); }
/// A tolerance as the docs write it: a power of ten below 0.01 as "1e-3", others as %g.
std::string tol(double v) {
  const double e = std::round(std::log10(v));
  return v < 0.01 && v == std::pow(10.0, e) ? "1e" + std::to_string(static_cast<int>(e)) : g6(v);
}
}  // namespace

const std::vector<std::string>& bimanual_columns() {
  static const std::vector<std::string> c(std::begin(bipose::columns::kDemo), std::end(bipose::columns::kDemo));
  return c;
}

const std::vector<std::string>& bimanual_vars() {
  static const std::vector<std::string> v(std::begin(bipose::columns::kAttractor), std::end(bipose::columns::kAttractor));
  return v;
}

namespace {
void plausibility(const BimanualDemo& d, const CsvTable& tab, const std::vector<int>& col, Warnings& warnings);

/// Counts the quaternions renormalised beyond rounding, for one warning per file.
struct Renormalised {
  int count = 0, first_line = 0;
};

/// The quaternion rule of every pose file: a norm within kQuatNormTol of 1 is
/// renormalised, anything else (a zero quaternion, a norm of 2) is refused at
/// the w column (`where`: "FILE:LINE:COL: ").
Quat<double> unit_quaternion(Quat<double> q, const std::string& where, const std::string& name, int line,
                             Renormalised& renorm) {
  const double n = q.norm();
  if (!(std::fabs(n - 1.0) <= kQuatNormTol))
    throw InputError(where + "quaternion " + name + " has norm " + g6(n) + ", not within " + tol(kQuatNormTol) +
                     " of 1");
  if (n != 1.0) {
    if (std::fabs(n - 1.0) > kQuatNormQuiet && renorm.count++ == 0) renorm.first_line = line;
    q /= n;
  }
  return q;
}

void warn_renormalised(const std::string& file, const Renormalised& renorm, Warnings& warnings) {
  if (renorm.count > 0)
    warnings.push_back(file + ": renormalised " + std::to_string(renorm.count) + " quaternion(s) with a norm within " +
                       tol(kQuatNormTol) + " of 1 (first at line " + std::to_string(renorm.first_line) + ")");
}

/// The sampling rule of every pose file: each step within kUniformDtTol of
/// the median step, which is returned (0 with one row).
double uniform_step(const CsvTable& tab, int tcol, const std::vector<double>& t) {
  const std::size_t N = t.size();
  if (N < 2) return 0.0;
  std::vector<double> dt(N - 1);
  for (std::size_t r = 1; r < N; ++r) dt[r - 1] = t[r] - t[r - 1];
  std::vector<double> sorted = dt;
  std::nth_element(sorted.begin(), sorted.begin() + std::ptrdiff_t(sorted.size() / 2), sorted.end());
  const double med = sorted[sorted.size() / 2];
  for (std::size_t r = 1; r < N; ++r)
    if (std::fabs(dt[r - 1] - med) > kUniformDtTol * med)
      throw InputError(tab.where(r, tcol) + "non-uniform sampling: step " + g6(dt[r - 1]) + " s, nominal " + g6(med) +
                       " s (tolerance " + g6(100 * kUniformDtTol) + "%)");
  return med;
}

InputError not_increasing(const CsvTable& tab, std::size_t r, int tcol, double now, double prev) {
  return InputError(tab.where(r, tcol) + "t is not strictly increasing (" + format_double(now) + " after " +
                    format_double(prev) + ")");
}

void check_increasing(const CsvTable& tab, int tcol, const std::vector<double>& t) {
  for (std::size_t r = 1; r < t.size(); ++r)
    if (!(t[r] > t[r - 1])) throw not_increasing(tab, r, tcol, t[r], t[r - 1]);
}

BimanualDemo bimanual_from_table(const CsvTable& tab, Warnings& warnings, int min_rows) {
  const std::string& path = tab.file();
  std::vector<int> col;
  for (const auto& name : bimanual_columns()) col.push_back(tab.require(name));
  const std::size_t N = tab.rows();
  if (static_cast<int>(N) < min_rows)
    throw InputError(path + ": " + std::to_string(N) + " data row(s), at least " + std::to_string(min_rows) +
                     " are needed");
  BimanualDemo d;
  d.file = path;
  if (N > 0) d.t0 = tab.number(0, col[0]);
  Renormalised renorm;
  double t0 = 0.0, prev = 0.0;
  for (std::size_t r = 0; r < N; ++r) {
    double v[22];
    for (int c = 0; c < 22; ++c) v[c] = tab.number(r, col[std::size_t(c)]);
    if (r == 0) t0 = v[0];
    if (r > 0 && !(v[0] > prev)) throw not_increasing(tab, r, col[0], v[0], prev);
    prev = v[0];
    Pose<double> p[3];
    const char* qname[3] = {"l_q", "r_q", "o_q"};
    for (int a = 0; a < 3; ++a) {
      const int base = 1 + 7 * a;
      p[a].p = Vec3<double>(v[base], v[base + 1], v[base + 2]);
      p[a].q = unit_quaternion(Quat<double>(v[base + 3], v[base + 4], v[base + 5], v[base + 6]),
                               tab.where(r, col[std::size_t(base + 3)]), qname[a], tab.line(r), renorm);
    }
    d.line.push_back(tab.line(r));
    d.t.push_back(v[0] - t0);
    d.left.push_back(p[0]);
    d.right.push_back(p[1]);
    d.object.push_back(p[2]);
  }
  warn_renormalised(path, renorm, warnings);
  plausibility(d, tab, col, warnings);
  d.step = uniform_step(tab, col[0], d.t);
  const double med = d.step;
  if (N >= 2 && (med > kPlausibleStepMax || med < kPlausibleStepMin))
    warnings.push_back(path + ": sampled every " + g6(med) + " s (" + g6(1.0 / med) + " Hz): t is in seconds" +
                       (med > kPlausibleStepMax ? "; is it in milliseconds?" : "; is it in microseconds?"));
  return d;
}
}  // namespace

BimanualDemo load_bimanual_csv(const std::string& path, Warnings& warnings, int min_rows) {
  return bimanual_from_table(CsvTable::read(path), warnings, min_rows);
}

BimanualDemo parse_bimanual_csv(const std::string& name, const std::string& text, Warnings& warnings, int min_rows) {
  return bimanual_from_table(CsvTable::parse(name, text), warnings, min_rows);
}

ColumnFile read_columns(const std::string& path, Warnings& warnings, int min_rows) {
  const CsvTable tab = CsvTable::read(path);
  ColumnFile f;
  f.file = path;
  f.header = tab.header();
  f.rows = tab.rows();
  // The pose blocks a file may hold: the prefixes of the "_qw" columns of the
  // demonstration and attractor layouts (l, r, o; l_att, r_att).
  std::vector<std::string> blocks;
  for (const auto* names : {&bimanual_columns(), &bimanual_vars()})
    for (const std::string& n : *names)
      if (n.size() > 3 && n.compare(n.size() - 3, 3, "_qw") == 0) blocks.push_back(n.substr(0, n.size() - 3));
  std::vector<std::string> fields;  // a pose's columns: the left pose's without "l_" (px .. qz)
  for (const std::string& n : bimanual_columns())
    if (n.compare(0, 2, "l_") == 0) fields.push_back(n.substr(2));
  auto in_block = [&](const std::string& name) {
    for (const std::string& b : blocks)
      for (const std::string& fld : fields)
        if (name == b + "_" + fld) return true;
    return false;
  };
  for (const std::string& name : f.header) {
    (void)tab.find(name);  // every column is read by name: a duplicate is refused
    if (name != "t" && std::find(bimanual_columns().begin(), bimanual_columns().end(), name) != bimanual_columns().end())
      f.pose_file = true;
  }
  const int tcol = tab.require("t");
  BimanualDemo d;
  if (f.pose_file) d = bimanual_from_table(tab, warnings, min_rows);
  for (int c = 0; c < int(f.header.size()); ++c) {
    const std::string& name = f.header[std::size_t(c)];
    // A word column (status, loop_state, gain_source) starts with a word; t
    // and pose columns are numbers, read with the CSV reader's checks.
    const std::string& first = tab.field(0, c);
    char* end = nullptr;
    (void)std::strtod(first.c_str(), &end);
    const bool word = first.empty() || end == first.c_str() || *end != '\0';
    if (word && name != "t" && !in_block(name)) {
      std::vector<std::string> v(f.rows);
      for (std::size_t r = 0; r < f.rows; ++r) v[r] = tab.field(r, c);
      f.text[name] = std::move(v);
      continue;
    }
    std::vector<double> v(f.rows);
    for (std::size_t r = 0; r < f.rows; ++r) v[r] = tab.number(r, c);
    f.num[name] = std::move(v);
  }
  if (f.pose_file) {
    f.num["t"] = d.t;
    const std::vector<Pose<double>>* measured[3] = {&d.left, &d.right, &d.object};
    for (int a = 0; a < 3; ++a) {
      const std::string pre = bimanual_columns()[std::size_t(1 + 7 * a)].substr(0, 2);  // "l_", "r_", "o_"
      for (int k = 0; k < 7; ++k) {
        std::vector<double>& v = f.num[pre + fields[std::size_t(k)]];
        for (std::size_t r = 0; r < f.rows; ++r) {
          const Pose<double>& p = (*measured[a])[r];
          v[r] = k < 3 ? p.p[k] : p.q[k - 3];
        }
      }
    }
  } else {
    check_increasing(tab, tcol, f.num["t"]);
  }
  // The other pose blocks (attractors): the same quaternion rule.
  Renormalised renorm;
  for (const std::string& b : blocks) {
    if (std::find(bimanual_columns().begin(), bimanual_columns().end(), b + "_qw") != bimanual_columns().end())
      continue;  // a measured pose, read above
    std::vector<double>* q[4];
    int qcol[4];
    bool have = true;
    for (int k = 0; k < 4; ++k) {
      qcol[k] = tab.find(b + "_" + fields[std::size_t(3 + k)]);  // qw, qx, qy, qz
      have = have && qcol[k] >= 0;
    }
    if (!have) continue;
    for (int k = 0; k < 4; ++k) q[k] = &f.num[b + "_" + fields[std::size_t(3 + k)]];
    for (std::size_t r = 0; r < f.rows; ++r) {
      const Quat<double> u = unit_quaternion(Quat<double>((*q[0])[r], (*q[1])[r], (*q[2])[r], (*q[3])[r]),
                                             tab.where(r, qcol[0]), b + "_q", tab.line(r), renorm);
      for (int k = 0; k < 4; ++k) (*q[k])[r] = u[k];
    }
  }
  warn_renormalised(path, renorm, warnings);
  return f;
}

namespace {
// Warnings about values that read fine but are unlikely in metres and
// w-first quaternions (the sampling step is checked with the sampling).
void plausibility(const BimanualDemo& d, const CsvTable& tab, const std::vector<int>& col, Warnings& warnings) {
  double far = 0.0;
  std::size_t far_row = 0;
  int far_col = 0;
  std::size_t w_largest = 0;
  const std::vector<Pose<double>>* streams[3] = {&d.left, &d.right, &d.object};
  for (std::size_t r = 0; r < d.size(); ++r)
    for (int a = 0; a < 3; ++a) {
      const Pose<double>& p = (*streams[a])[r];
      if (p.p.norm() > far) {
        far = p.p.norm();
        far_row = r;
        far_col = col[std::size_t(1 + 7 * a)];
      }
      const Quat<double> q = p.q.cwiseAbs();
      w_largest += q[0] >= q[1] && q[0] >= q[2] && q[0] >= q[3];
    }
  if (far > kPlausibleReach)
    warnings.push_back(tab.where(far_row, far_col) + "a position " + g6(far) + " m from the origin: positions are in " +
                       "metres; is the file in millimetres?");
  if (w_largest == 0)
    warnings.push_back(d.file + ": in no row is w the largest component of a quaternion (l_q, r_q, o_q): quaternions "
                       "are w,x,y,z, scalar first; is the file x,y,z,w?");
}
}  // namespace

namespace {
bool ends_in_csv_any_case(const std::string& name) {
  if (name.size() < 4) return false;
  std::string ext = name.substr(name.size() - 4);
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return ext == ".csv";
}
}  // namespace

int demonstration_name(const std::string& name) {
  // Hidden names (a leading '.': ".csv", ".a.csv", macOS's "._a.csv" copies)
  // are not demonstrations, as the shell's *.csv and ls leave them out; so
  // every demonstration's name has a non-empty stem.
  if (name.empty() || name[0] == '.' || !ends_in_csv_any_case(name)) return 0;
  return name.compare(name.size() - 4, 4, ".csv") == 0 ? 1 : -1;
}

std::vector<std::string> demonstration_files(const std::string& dir) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) throw InputError(dir + ": not a directory");
  std::vector<std::string> files;
  int hidden = 0;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    const std::string name = e.path().filename().string();
    const int kind = demonstration_name(name);
    if (kind == 0) {  // not a demonstration
      hidden += !name.empty() && name[0] == '.' && ends_in_csv_any_case(name);
      continue;
    }
    const std::string path = e.path().string();
    // Would be read as a demonstration but is not, or looks like one and would not be read:
    // refused, so no demonstration is ever dropped without a word.
    if (kind < 0)
      throw InputError(path + ": extension '" + name.substr(name.size() - 4) +
                       "': demonstrations are the *.csv files (lower case); rename it to " +
                       name.substr(0, name.size() - 4) + ".csv, or move it out of " + dir);
    std::error_code sec;
    const fs::file_status st = fs::status(e.path(), sec);
    if (e.is_symlink(sec) && !fs::exists(st))
      throw InputError(path + ": a broken symbolic link (to " + fs::read_symlink(e.path(), sec).string() +
                       "); fix it or remove it from " + dir);
    if (!fs::is_regular_file(st))
      throw InputError(path + ": named like a demonstration but not a regular file; rename it or move it out of " + dir);
    files.push_back(path);
  }
  if (ec) throw InputError(dir + ": cannot list directory");
  std::sort(files.begin(), files.end());
  if (files.empty())
    throw InputError(dir + ": no demonstration files (*.csv)" +
                     (hidden > 0 ? " (" + std::to_string(hidden) +
                                       " hidden file(s) named like one: names starting with '.' are not read)"
                                 : std::string()));
  return files;
}

std::vector<BimanualDemo> load_bimanual_dir(const std::string& dir, Warnings& warnings) {
  const std::vector<std::string> files = demonstration_files(dir);
  std::vector<BimanualDemo> demos;
  for (const auto& f : files) demos.push_back(load_bimanual_csv(f, warnings));
  // Every sample weighs the same in EM: a demonstration sampled faster counts more.
  for (const auto& d : demos)
    if (std::fabs(d.step - demos[0].step) > kRateMismatchWarn * demos[0].step)
      warnings.push_back(d.file + ": sampled at " + g6(1.0 / d.step) + " Hz, " + demos[0].file + " at " +
                         g6(1.0 / demos[0].step) + " Hz: every sample weighs the same in training, so this " +
                         "demonstration counts " + g6(demos[0].step / d.step) + " times as much; resample to one rate?");
  double lo = demos[0].t.back(), hi = lo;
  for (const auto& d : demos) {
    lo = std::min(lo, d.t.back());
    hi = std::max(hi, d.t.back());
  }
  if (hi > kDurationWarnRatio * lo)
    warnings.push_back(dir + ": demonstration durations differ by more than 20% (" + g6(lo) + " s to " + g6(hi) + " s)");
  return demos;
}

Quat<double> consistent_quaternion_streams(std::vector<std::vector<Quat<double>>>& streams) {
  if (streams.empty() || streams[0].empty()) return bipose::quat_identity<double>();
  for (auto& s : streams)
    for (std::size_t n = 1; n < s.size(); ++n) s[n] = bipose::align_hemisphere(s[n], s[n - 1]);
  const Quat<double> first = streams[0][0];
  for (auto& s : streams)
    if (!s.empty() && s[0].dot(first) < 0.0)
      for (auto& q : s) q = -q;
  Quat<double> sum = Quat<double>::Zero();
  for (const auto& s : streams)
    for (const auto& q : s) sum += q;
  Quat<double> ref = sum.norm() > 1e-9 ? Quat<double>(sum.normalized()) : first;
  // Canonical sign (the first non-zero component positive), so sign-flipped
  // input gives bit-identical data; the model reader requires it.
  // + 0.0 turns -0 into +0 (and changes nothing else): a zero component
  // negated is -0, which would make q and -q differ in the model's bytes.
  ref = bipose::canonical_sign(ref) + Quat<double>::Zero();
  // Samples beyond the reference's hemisphere (a stream turning further) flip
  // here, as the runtime's inputs do; the frame-local data are made
  // continuous again after the frames are applied (make_local_quats_continuous).
  for (auto& s : streams)
    for (auto& q : s) q = bipose::align_hemisphere(q, ref) + Quat<double>::Zero();
  return ref;
}

namespace {
// One measured stream (`get` selects it) through consistent_quaternion_streams.
template <typename Get>
Quat<double> consistent_stream(std::vector<BimanualDemo>& demos, Get get) {
  std::vector<std::vector<Quat<double>>> streams;
  for (auto& d : demos) {
    streams.emplace_back();
    for (const auto& p : get(d)) streams.back().push_back(p.q);
  }
  const Quat<double> ref = consistent_quaternion_streams(streams);
  for (std::size_t i = 0; i < demos.size(); ++i) {
    auto& s = get(demos[i]);
    for (std::size_t n = 0; n < s.size(); ++n) s[n].q = streams[i][n];
  }
  return ref;
}
}  // namespace

HemisphereRefs make_hemisphere_consistent(std::vector<BimanualDemo>& demos) {
  HemisphereRefs r;
  if (demos.empty()) return r;
  r.left = consistent_stream(demos, [](BimanualDemo& d) -> std::vector<Pose<double>>& { return d.left; });
  r.right = consistent_stream(demos, [](BimanualDemo& d) -> std::vector<Pose<double>>& { return d.right; });
  r.object = consistent_stream(demos, [](BimanualDemo& d) -> std::vector<Pose<double>>& { return d.object; });
  return r;
}

std::vector<Vec3<double>> differentiate(const std::vector<double>& t, const std::vector<Vec3<double>>& x) {
  const std::size_t N = x.size();
  std::vector<Vec3<double>> v(N, Vec3<double>::Zero());
  if (N < 2) return v;
  v[0] = (x[1] - x[0]) / (t[1] - t[0]);
  v[N - 1] = (x[N - 1] - x[N - 2]) / (t[N - 1] - t[N - 2]);
  for (std::size_t n = 1; n + 1 < N; ++n) v[n] = (x[n + 1] - x[n - 1]) / (t[n + 1] - t[n - 1]);
  return v;
}

std::vector<Vec3<double>> angular_velocity(const std::vector<double>& t, const std::vector<Quat<double>>& q) {
  const std::size_t N = q.size();
  std::vector<Vec3<double>> w(N, Vec3<double>::Zero());
  if (N < 2) return w;
  auto rate = [&](std::size_t a, std::size_t b) -> Vec3<double> {
    return bipose::quat_error(q[b], q[a]) / (t[b] - t[a]);  // 2 log(q_b * conj(q_a)) / dt
  };
  w[0] = rate(0, 1);
  w[N - 1] = rate(N - 2, N - 1);
  for (std::size_t n = 1; n + 1 < N; ++n) w[n] = rate(n - 1, n + 1);
  return w;
}

Eigen::MatrixXd savgol(const Eigen::MatrixXd& x, int window, int order) {
  const Eigen::Index N = x.rows();
  if (window < 3 || window % 2 == 0) throw std::runtime_error("--smooth window must be an odd number >= 3");
  if (order < 0 || order >= window) throw std::runtime_error("--smooth-order must be in 0..window-1");
  if (N < window) throw InputError("smoothing window of " + std::to_string(window) + " samples exceeds a demonstration of " +
                                   std::to_string(N) + " samples");
  const int h = window / 2;
  Eigen::MatrixXd y(x.rows(), x.cols());
  for (Eigen::Index n = 0; n < N; ++n) {
    Eigen::Index start = n - h;
    start = std::max<Eigen::Index>(0, std::min<Eigen::Index>(start, N - window));
    Eigen::MatrixXd V(window, order + 1);
    for (int i = 0; i < window; ++i) {
      const double s = static_cast<double>(start + i - n);
      double p = 1.0;
      for (int o = 0; o <= order; ++o, p *= s) V(i, o) = p;
    }
    // Row 0 of the pseudo-inverse: the value of the fit at offset 0.
    const Eigen::MatrixXd pinv = (V.transpose() * V).ldlt().solve(V.transpose());
    y.row(n) = pinv.row(0) * x.middleRows(start, window);
  }
  return y;
}

void smooth_arm_poses(BimanualDemo& d, int window, int order) {
  const Eigen::Index N = static_cast<Eigen::Index>(d.size());
  for (auto* s : {&d.left, &d.right}) {
    Eigen::MatrixXd m(N, 7);
    // The quaternions filtered as one continuous stream: the reference
    // alignment flips a stream that turns beyond a hemisphere.
    Quat<double> prev = N > 0 ? (*s)[0].q : bipose::quat_identity<double>();
    for (Eigen::Index n = 0; n < N; ++n) {
      prev = bipose::align_hemisphere((*s)[std::size_t(n)].q, prev);
      m.block<1, 3>(n, 0) = (*s)[std::size_t(n)].p.transpose();
      m.block<1, 4>(n, 3) = prev.transpose();
    }
    const Eigen::MatrixXd y = savgol(m, window, order);
    for (Eigen::Index n = 0; n < N; ++n) {
      (*s)[std::size_t(n)].p = y.block<1, 3>(n, 0).transpose();
      (*s)[std::size_t(n)].q = y.block<1, 4>(n, 3).transpose().normalized();
    }
  }
}

Eigen::MatrixXd attractor_samples(const BimanualDemo& d, const BimanualOptions& opt, const HemisphereRefs& refs) {
  using namespace bipose::bimanual;
  const std::size_t N = d.size();
  Eigen::MatrixXd xi(D, static_cast<Eigen::Index>(N));
  const std::vector<Pose<double>>* arm[2] = {&d.left, &d.right};
  const bipose::ArmGains<double>* gains[2] = {&opt.left, &opt.right};
  const Quat<double> ref[2] = {refs.left, refs.right};
  const int pos[2] = {kLeftPos, kRightPos}, qs[2] = {kLeftQuat, kRightQuat};
  for (std::size_t n = 0; n < N; ++n) xi(kTime, static_cast<Eigen::Index>(n)) = d.t[n];
  for (int a = 0; a < 2; ++a) {
    std::vector<Vec3<double>> x(N);
    std::vector<Quat<double>> q(N);
    for (std::size_t n = 0; n < N; ++n) {
      x[n] = (*arm[a])[n].p;
      q[n] = (*arm[a])[n].q;
    }
    const auto v = differentiate(d.t, x);
    const auto acc = differentiate(d.t, v);
    const auto w = angular_velocity(d.t, q);
    const auto wd = differentiate(d.t, w);
    for (std::size_t n = 0; n < N; ++n) {
      const Vec3<double> xh = bipose::position_attractor(*gains[a], x[n], v[n], acc[n]);
      const Quat<double> eh = bipose::align_hemisphere(bipose::orientation_attractor(*gains[a], q[n], w[n], wd[n]), ref[a]);
      xi.block<3, 1>(pos[a], static_cast<Eigen::Index>(n)) = xh;
      xi.block<4, 1>(qs[a], static_cast<Eigen::Index>(n)) = eh;
    }
  }
  return xi;
}

AttractorGuard attractor_guard(const std::vector<Eigen::MatrixXd>& samples, double factor) {
  using namespace bipose::bimanual;
  AttractorGuard g;
  if (!(factor > 0)) return g;
  const int pos[2] = {kLeftPos, kRightPos}, qs[2] = {kLeftQuat, kRightQuat};
  for (int a = 0; a < 2; ++a) {
    std::vector<double> v, w;
    // Over kGuardWindow (or the next sample, if later): per-sample steps are
    // the derivatives' noise as much as motion (eqs. 6, 8 differentiate twice).
    for (const Eigen::MatrixXd& xi : samples)
      for (Eigen::Index n = 0, m = 1; m < xi.cols(); ++n) {
        if (m <= n) m = n + 1;
        while (m + 1 < xi.cols() && xi(kTime, m) - xi(kTime, n) < kGuardWindow) ++m;
        if (m >= xi.cols()) break;
        const double dt = xi(kTime, m) - xi(kTime, n);
        if (!(dt > 0)) continue;
        v.push_back((xi.block<3, 1>(pos[a], m) - xi.block<3, 1>(pos[a], n)).norm() / dt);
        const Quat<double> e1 = xi.block<4, 1>(qs[a], m), e0 = xi.block<4, 1>(qs[a], n);
        w.push_back(bipose::quat_angle(e1, e0) / dt);
        if (xi(kTime, m) - xi(kTime, n) < kGuardWindow) break;  // the last window of this demonstration
      }
    auto quantile = [](std::vector<double>& x) {
      if (x.empty()) return 0.0;
      const std::size_t k = std::min(x.size() - 1, static_cast<std::size_t>(kGuardQuantile * double(x.size())));
      std::nth_element(x.begin(), x.begin() + static_cast<std::ptrdiff_t>(k), x.end());
      return x[k];
    };
    // At least the floor: an arm held still has speeds of rounding size
    // (1e-15 rad/s), and a bound of that size limits every tick of a float
    // runtime. Within what a model file holds (bipose::attractor_bound_ok);
    // a non-finite speed is no guard.
    auto bound = [&](double q, double floor) {
      const double b = factor * std::max(q, floor);
      return bipose::attractor_bound_ok(b) ? b : 0.0;
    };
    g.speed[a] = bound(quantile(v), kGuardMinSpeed);
    g.rate[a] = bound(quantile(w), kGuardMinRate);
  }
  return g;
}

TPData bimanual_tpdata(const std::vector<BimanualDemo>& demos, const BimanualOptions& opt, const HemisphereRefs& refs,
                       AttractorGuard* guard) {
  using namespace bipose::bimanual;
  if (opt.frames != 1 && opt.frames != 2) throw std::runtime_error("--frames must be 1 or 2");
  Eigen::Index N = 0;
  for (const auto& d : demos) N += static_cast<Eigen::Index>(d.size());
  TPData data;
  data.vars = bimanual_vars();
  data.input.resize(N);
  data.X.assign(std::size_t(opt.frames), Eigen::MatrixXd(D, N));
  Eigen::Index col = 0;
  bipose::Frame<double, D> fr[2];
  std::vector<Eigen::MatrixXd> samples;
  for (const auto& d : demos) {
    samples.push_back(attractor_samples(d, opt, refs));
    const Eigen::MatrixXd& xi = samples.back();
    for (std::size_t n = 0; n < d.size(); ++n, ++col) {
      data.input[col] = d.t[n];
      bipose::bimanual_task_frames(opt.frames, d.left[n], d.right[n], d.object[n], fr);
      for (int j = 0; j < opt.frames; ++j)
        data.X[std::size_t(j)].col(col) = fr[j].A.transpose() * (xi.col(static_cast<Eigen::Index>(n)) - fr[j].b);
    }
  }
  // Frame-local orientations continuous in time: EM fits each component on
  // one side of q/-q (docs/runtime.md "Hemispheres").
  std::vector<std::vector<Eigen::Index>> cols(demos.size());
  for (Eigen::Index c = 0, i = 0; i < Eigen::Index(demos.size()); ++i)
    for (std::size_t n = 0; n < demos[std::size_t(i)].size(); ++n) cols[std::size_t(i)].push_back(c++);
  make_local_quats_continuous(data, {kLeftQuat, kRightQuat}, cols);
  if (guard) *guard = attractor_guard(samples, opt.guard_factor);
  return data;
}

TPData preprocess_bimanual(std::vector<BimanualDemo>& demos, const BimanualOptions& opt, HemisphereRefs& refs,
                           Warnings& /*warnings*/) {
  if (demos.empty()) throw InputError("no demonstrations");
  refs = make_hemisphere_consistent(demos);
  if (opt.smooth_window > 0) {
    for (auto& d : demos) smooth_arm_poses(d, opt.smooth_window, opt.smooth_order);
    refs = make_hemisphere_consistent(demos);
  }
  return bimanual_tpdata(demos, opt, refs, &refs.guard);
}

bipose::ModelInfo bimanual_info(const BimanualOptions& opt, const HemisphereRefs& refs) {
  bipose::ModelInfo in;
  in.scalar = bipose::PayloadScalar::f64;
  const Quat<double> r[3] = {refs.left, refs.right, refs.object};
  const bipose::ArmGains<double> g[2] = {opt.left, opt.right};
  bipose::set_bimanual_header(in, opt.frames, r, g);
  for (int a = 0; a < 2; ++a) {
    in.max_attractor_speed[a] = refs.guard.speed[a];
    in.max_attractor_rate[a] = refs.guard.rate[a];
  }
  return in;
}

}  // namespace bipose::train
