#include "bipose/train/generic.hpp"

#include <Eigen/LU>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <map>

#include "bipose/core/model_file.hpp"
#include "bipose/train/csv.hpp"
#include "bipose/train/model_io.hpp"  // var_name_byte_error

namespace bipose::train {

namespace {

// Column indices of A (row-major) and b in a frames table whose `keys` are
// its other columns. The header must be exactly the keys and the D * D + D
// columns of D variables (`whose_d` says where D comes from): a frames file
// written for another D (samples.csv lost or gained a column, another model)
// is refused with the columns that do not fit, never read in part. For
// D <= 10 the A/b columns are found by name, for larger D by position after
// the keys (names like A110 are ambiguous there).
void frame_columns(const CsvTable& t, const std::vector<std::string>& keys, int D, const std::string& whose_d,
                   std::vector<int>& acol, std::vector<int>& bcol) {
  const int lead_first = static_cast<int>(keys.size());
  const int need = lead_first + D * D + D;
  const int have = static_cast<int>(t.header().size());
  const std::string last = std::to_string(D - 1);
  const std::string layout = "keys, A00..A" + last + last + ", b0..b" + last;
  const std::string which_d = "D = " + std::to_string(D) + " " + whose_d;
  std::vector<std::string> names;  // the A and b names of D variables, A row-major
  for (int r = 0; r < D; ++r)
    for (int c = 0; c < D; ++c) names.push_back("A" + std::to_string(r) + std::to_string(c));
  for (int d = 0; d < D; ++d) names.push_back("b" + std::to_string(d));
  // Columns that do not fit: by name for D <= 10, beyond the count for larger D.
  std::string misfit;
  int first_misfit = -1, count = 0;
  for (int c = 0; c < have; ++c) {
    const std::string& h = t.header()[std::size_t(c)];
    const bool key = std::find(keys.begin(), keys.end(), h) != keys.end();
    const bool fits = D <= 10 ? key || std::find(names.begin(), names.end(), h) != names.end() : c < need;
    if (fits) continue;
    if (first_misfit < 0) first_misfit = c;
    if (++count <= 12) misfit += (count > 1 ? ", '" : "'") + h + "'";
  }
  if (count > 12) misfit += ", ... (" + std::to_string(count) + " in all)";
  if (first_misfit >= 0)
    throw InputError(t.file() + ":1:" + std::to_string(first_misfit + 1) + ": column" + (count > 1 ? "s " : " ") +
                     misfit + (count > 1 ? " do" : " does") + " not fit frames of " + which_d + " (" + layout +
                     "): is the file for another D?");
  if (have < need)
    throw InputError(t.file() + ":1: expected " + std::to_string(need) + " columns (" + layout + ") for " + which_d +
                     ", got " + std::to_string(have));
  acol.clear();
  bcol.clear();
  for (int i = 0; i < D * D + D; ++i) {
    const std::string& name = names[std::size_t(i)];
    const int col = D <= 10 ? t.find(name) : lead_first + i;
    if (col < 0) throw InputError(t.file() + ":1: missing column '" + name + "'");
    (i < D * D ? acol : bcol).push_back(col);
  }
}

long integer_at(const CsvTable& t, std::size_t row, int col) {
  const double v = t.number(row, col);
  if (v != std::floor(v) || std::fabs(v) > 1e15)
    throw InputError(t.where(row, col) + "expected an integer in column '" + t.header()[std::size_t(col)] + "', got '" +
                     t.field(row, col) + "'");
  return static_cast<long>(v);
}

TaskFrame frame_at(const CsvTable& t, std::size_t row, int D, const std::vector<int>& acol,
                   const std::vector<int>& bcol) {
  TaskFrame f;
  f.A.resize(D, D);
  f.b.resize(D);
  for (int r = 0; r < D; ++r)
    for (int c = 0; c < D; ++c) f.A(r, c) = t.number(row, acol[std::size_t(r * D + c)]);
  for (int d = 0; d < D; ++d) f.b[d] = t.number(row, bcol[std::size_t(d)]);
  check_invertible(f.A, t.where(row));
  return f;
}

}  // namespace

void check_invertible(const Eigen::MatrixXd& A, const std::string& where) {
  if (!A.allFinite()) throw InputError(where + "frame matrix A is not finite");
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(A);
  const auto& s = svd.singularValues();
  const double smax = s.maxCoeff(), smin = s.minCoeff();
  if (!(smax > 0.0) || smin < 1e-12 * smax) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.3g", smax > 0.0 ? smin / smax : 0.0);
    throw InputError(where + "frame matrix A is singular (reciprocal condition number " + buf + ")");
  }
}

void check_quat_frame(const TaskFrame& f, int start, const std::string& block_name, const std::string& where) {
  const Eigen::Index D = f.A.rows(), q0 = start;
  double coupling = 0.0;
  for (Eigen::Index r = 0; r < D; ++r)
    for (Eigen::Index c = 0; c < D; ++c)
      if ((r >= q0 && r < q0 + 4) != (c >= q0 && c < q0 + 4)) coupling = std::max(coupling, std::fabs(f.A(r, c)));
  const Eigen::Matrix4d E = f.A.block<4, 4>(q0, q0);
  const double orth = (E.transpose() * E - Eigen::Matrix4d::Identity()).cwiseAbs().maxCoeff();
  const double offset = f.b.segment<4>(q0).cwiseAbs().maxCoeff();
  if (coupling > 1e-9 || !(orth <= 1e-6) || offset > 1e-9) {
    char buf[160];
    std::snprintf(buf, sizeof buf, " (coupling %.3g, deviation from orthogonal %.3g, |b| %.3g)", coupling, orth, offset);
    throw InputError(where + "this frame does not rotate quaternion block '" + block_name + "' (variables " +
                     std::to_string(start) + ".." + std::to_string(start + 3) + ") by itself" + buf +
                     ": a declared quaternion block needs A's rows and columns of the block apart from the other "
                     "variables, that 4x4 block orthogonal, and b zero there");
  }
  // An orthogonal block that is not +-E(q) (E(q) p = q * p, its first column
  // q) would be accepted by the test above but is another map of S^3: most
  // often the right-product matrix p -> p * q that some libraries write.
  const bipose::Quat<double> q = E.col(0);
  if (!((E - bipose::qmatrix(q)).cwiseAbs().maxCoeff() <= 1e-6)) {
    Eigen::Matrix4d R;  // right product p -> p * q, column i = e_i * q
    for (int i = 0; i < 4; ++i) R.col(i) = bipose::qmul(bipose::Quat<double>(Eigen::Vector4d::Unit(i)), q);
    const bool right = (E - R).cwiseAbs().maxCoeff() <= 1e-6;
    throw InputError(where + "the 4x4 block of quaternion block '" + block_name + "' (variables " +
                     std::to_string(start) + ".." + std::to_string(start + 3) + ") is orthogonal but " +
                     (right ? "it is the right-product matrix p -> p * q" : "not a quaternion-product matrix") +
                     ": the format expects the left-product matrix E(q) (E(q) p = q * p, first column q, "
                     "either sign), which rotates a frame-local orientation p into q * p");
  }
}

namespace {
// The quaternion of a frame's block (its first column; +-E(q) has +-q there).
bipose::Quat<double> frame_quat(const TaskFrame& f, int start) {
  const bipose::Quat<double> q = f.A.block<4, 1>(start, start);
  return q / q.norm();
}
// Every stream of frame quaternions (one per demonstration, or one per frame of
// a reproduction) made continuous and put in the hemisphere of their canonical
// mean (consistent_quaternion_streams), the block rewritten as E(q): so E(q)
// and E(-q) give bit-identical frames. Negation is exact, so the streams'
// arithmetic is the same for either sign.
void canonical_frame_blocks(std::vector<std::vector<TaskFrame*>>& streams, int start) {
  std::vector<std::vector<bipose::Quat<double>>> qs;
  for (const auto& s : streams) {
    if (s.empty()) continue;
    qs.emplace_back();
    for (const TaskFrame* f : s) qs.back().push_back(frame_quat(*f, start));
  }
  consistent_quaternion_streams(qs);
  std::size_t i = 0;
  for (auto& s : streams) {
    if (s.empty()) continue;
    for (std::size_t n = 0; n < s.size(); ++n) s[n]->A.block<4, 4>(start, start) = bipose::qmatrix(qs[i][n]);
    ++i;
  }
}
}  // namespace

void make_generic_signs_consistent(GenericData& g, Warnings* /*warnings*/) {
  const int N = static_cast<int>(g.xi.cols());
  for (GenericQuat& q : g.quats) {
    // Samples: one stream per demo (rows of a demo are contiguous, in order).
    std::vector<std::vector<bipose::Quat<double>>> streams(g.demo_ids.size());
    for (int n = 0; n < N; ++n)
      streams[std::size_t(g.demo_of[std::size_t(n)])].push_back(g.xi.col(n).segment<4>(q.start));
    q.ref = consistent_quaternion_streams(streams);
    std::vector<std::size_t> next(g.demo_ids.size(), 0);
    for (int n = 0; n < N; ++n) {
      const std::size_t di = std::size_t(g.demo_of[std::size_t(n)]);
      g.xi.col(n).segment<4>(q.start) = streams[di][next[di]++];
    }
    // Frames: frame j of each demo is one stream.
    for (int j = 0; j < g.P; ++j) {
      std::vector<std::vector<TaskFrame*>> fs(g.demo_ids.size());
      for (int n = 0; n < N; ++n)
        fs[std::size_t(g.demo_of[std::size_t(n)])].push_back(&g.frames[std::size_t(n)][std::size_t(j)]);
      canonical_frame_blocks(fs, q.start);
    }
  }
}

GenericData load_generic(const std::string& samples_csv, const std::string& frames_csv,
                         const std::vector<std::string>& quat_names, Warnings* warnings) {
  const CsvTable s = CsvTable::read(samples_csv);
  const int dcol = s.require("demo");
  GenericData g;
  std::vector<int> vcol;
  for (std::size_t c = 0; c < s.header().size(); ++c)
    if (static_cast<int>(c) != dcol) {
      const std::string& name = s.header()[c];
      // The model file's rule for names (bipose::kVarNameMax): refused here,
      // with the column, instead of cut to a name another column may have.
      const std::string at = samples_csv + ":1:" + std::to_string(c + 1) + ": variable name '";
      if (name.size() > std::size_t(bipose::kVarNameMax))
        throw InputError(at + name + "' is " + std::to_string(name.size()) + " bytes; a model keeps at most " +
                         std::to_string(bipose::kVarNameMax));
      for (char ch : name)
        if (!bipose::var_name_char(ch))
          throw InputError(at + name + "' " + bipose::train::var_name_byte_error(ch));
      (void)s.find(name);  // every variable is read by name: a duplicate is refused there
      g.vars.push_back(name);
      vcol.push_back(static_cast<int>(c));
    }
  const int D = static_cast<int>(g.vars.size());
  if (D < 2) throw InputError(samples_csv + ":1: need the demo column and at least 2 variables (input + output)");
  for (const std::string& qn : quat_names) {
    const std::string at = samples_csv + ":1: --quat '" + qn + "': ";
    const auto it = std::find(g.vars.begin(), g.vars.end(), qn);
    if (it == g.vars.end()) throw InputError(at + "no such variable");
    const int start = static_cast<int>(it - g.vars.begin());
    if (start == 0) throw InputError(at + "the first variable is the GMR input, not a quaternion");
    if (start + 4 > D)
      throw InputError(at + "a quaternion block is four variables [w, x, y, z]; only " + std::to_string(D - start) +
                       " from '" + qn + "' on");
    for (const GenericQuat& o : g.quats)
      if (start < o.start + 4 && o.start < start + 4)
        throw InputError(at + "overlaps the block at '" + g.vars[std::size_t(o.start)] + "'");
    if (static_cast<int>(g.quats.size()) == bipose::kMaxQuatBlocks)
      throw InputError(at + "a model holds at most " + std::to_string(bipose::kMaxQuatBlocks) + " quaternion blocks");
    g.quats.push_back({start, bipose::quat_identity<double>()});
  }
  std::sort(g.quats.begin(), g.quats.end(), [](const GenericQuat& a, const GenericQuat& b) { return a.start < b.start; });
  const int N = static_cast<int>(s.rows());
  g.xi.resize(D, N);
  std::map<long, int> demo_index;
  std::vector<int> step(static_cast<std::size_t>(N));
  std::vector<int> count;
  for (int n = 0; n < N; ++n) {
    const long id = integer_at(s, std::size_t(n), dcol);
    auto it = demo_index.find(id);
    if (it == demo_index.end()) {
      it = demo_index.emplace(id, static_cast<int>(g.demo_ids.size())).first;
      g.demo_ids.push_back(id);
      count.push_back(0);
    } else if (g.demo_of.back() != it->second) {
      throw InputError(s.where(std::size_t(n), dcol) + "rows of demo " + std::to_string(id) +
                       " are not contiguous");
    }
    g.demo_of.push_back(it->second);
    step[std::size_t(n)] = count[std::size_t(it->second)]++;
    for (int d = 0; d < D; ++d) g.xi(d, n) = s.number(std::size_t(n), vcol[std::size_t(d)]);
    for (const GenericQuat& q : g.quats) {
      const double norm = g.xi.col(n).segment<4>(q.start).norm();
      if (!(std::fabs(norm - 1.0) <= kQuatNormTol)) {
        char buf[64];
        std::snprintf(buf, sizeof buf, "%.6g", norm);
        throw InputError(s.where(std::size_t(n), vcol[std::size_t(q.start)]) + "quaternion block '" +
                         g.vars[std::size_t(q.start)] + "' has norm " + buf + "; a unit quaternion is needed (within " +
                         bipose::train::format_double(kQuatNormTol) + ")");
      }
      g.xi.col(n).segment<4>(q.start) /= norm;
    }
  }
  for (std::size_t i = 0; i < count.size(); ++i)
    if (count[i] < 2)
      throw InputError(samples_csv + ": demo " + std::to_string(g.demo_ids[i]) + " has " + std::to_string(count[i]) +
                       " sample(s), at least 2 are needed");

  const CsvTable f = CsvTable::read(frames_csv);
  const int fd = f.require("demo"), fs = f.require("step"), ff = f.require("frame");
  std::vector<int> acol, bcol;
  std::string vars;  // the first few, to show which D
  for (std::size_t i = 0; i < g.vars.size() && i < 12; ++i) vars += (i ? ", " : "") + g.vars[i];
  if (g.vars.size() > 12) vars += ", ...";
  frame_columns(f, {"demo", "step", "frame"}, D, "(the variables of " + samples_csv + ": " + vars + ")", acol, bcol);
  // (demo, frame) -> static frame; (demo, frame, step) -> per-step frame.
  std::map<std::pair<int, int>, TaskFrame> stat;
  std::map<std::pair<int, int>, std::map<int, TaskFrame>> per;
  int P = 0;
  for (std::size_t r = 0; r < f.rows(); ++r) {
    const long id = integer_at(f, r, fd);
    const long st = integer_at(f, r, fs);
    const long fr = integer_at(f, r, ff);
    auto it = demo_index.find(id);
    if (it == demo_index.end())
      throw InputError(f.where(r, fd) + "frame of unknown demo " + std::to_string(id) + " (not in " + samples_csv + ")");
    if (fr < 0 || fr >= 8) throw InputError(f.where(r, ff) + "frame index must be in 0..7, got " + std::to_string(fr));
    const int di = it->second;
    if (st < -1 || st >= count[std::size_t(di)])
      throw InputError(f.where(r, fs) + "step " + std::to_string(st) + " outside demo " + std::to_string(id) + " (0.." +
                       std::to_string(count[std::size_t(di)] - 1) + ", or -1)");
    P = std::max(P, static_cast<int>(fr) + 1);
    const auto key = std::make_pair(di, static_cast<int>(fr));
    TaskFrame tf = frame_at(f, r, D, acol, bcol);
    for (const GenericQuat& q : g.quats)
      check_quat_frame(tf, q.start, g.vars[std::size_t(q.start)], f.where(r, acol[std::size_t(q.start * (D + 1))]));
    if (st == -1) {
      if (stat.count(key) || per.count(key))
        throw InputError(f.where(r) + "duplicate frame " + std::to_string(fr) + " of demo " + std::to_string(id));
      stat.emplace(key, std::move(tf));
    } else {
      if (stat.count(key) || per[key].count(static_cast<int>(st)))
        throw InputError(f.where(r) + "duplicate frame " + std::to_string(fr) + " of demo " + std::to_string(id) +
                         " at step " + std::to_string(st));
      per[key].emplace(static_cast<int>(st), std::move(tf));
    }
  }
  g.P = P;
  g.frames.resize(std::size_t(N));
  for (int n = 0; n < N; ++n) {
    const int di = g.demo_of[std::size_t(n)];
    for (int j = 0; j < P; ++j) {
      const auto key = std::make_pair(di, j);
      auto si = stat.find(key);
      if (si != stat.end()) {
        g.frames[std::size_t(n)].push_back(si->second);
        continue;
      }
      auto pi = per.find(key);
      const TaskFrame* tf = nullptr;
      if (pi != per.end()) {
        auto q = pi->second.find(step[std::size_t(n)]);
        if (q != pi->second.end()) tf = &q->second;
      }
      if (!tf)
        throw InputError(frames_csv + ": frame " + std::to_string(j) + " of demo " +
                         std::to_string(g.demo_ids[std::size_t(di)]) + " missing at step " +
                         std::to_string(step[std::size_t(n)]) + " (line " + std::to_string(s.line(std::size_t(n))) +
                         " of " + samples_csv + ")");
      g.frames[std::size_t(n)].push_back(*tf);
    }
  }
  // Hemispheres of the samples and the frames' quaternion blocks: any sign of either trains the same model.
  make_generic_signs_consistent(g, warnings);
  return g;
}

TPData generic_tpdata(const GenericData& g) {
  TPData d;
  d.vars = g.vars;
  const Eigen::Index D = g.xi.rows(), N = g.xi.cols();
  d.input = g.xi.row(0).transpose();
  d.X.assign(std::size_t(g.P), Eigen::MatrixXd(D, N));
  // Static frames repeat: cache the LU of the last A seen per frame.
  std::vector<Eigen::MatrixXd> lastA(std::size_t(g.P));
  std::vector<Eigen::PartialPivLU<Eigen::MatrixXd>> lu(std::size_t(g.P));
  for (Eigen::Index n = 0; n < N; ++n)
    for (int j = 0; j < g.P; ++j) {
      const TaskFrame& f = g.frames[std::size_t(n)][std::size_t(j)];
      if (lastA[std::size_t(j)].size() == 0 || lastA[std::size_t(j)] != f.A) {
        lastA[std::size_t(j)] = f.A;
        lu[std::size_t(j)].compute(f.A);
      }
      d.X[std::size_t(j)].col(n) = lu[std::size_t(j)].solve(g.xi.col(n) - f.b);
    }
  // Declared quaternion blocks continuous in time per demonstration (a block
  // turning beyond its reference's hemisphere flipped above).
  std::vector<std::vector<Eigen::Index>> cols(g.demo_ids.size());
  for (Eigen::Index n = 0; n < N; ++n) cols[std::size_t(g.demo_of[std::size_t(n)])].push_back(n);
  std::vector<int> starts;
  for (const GenericQuat& q : g.quats) starts.push_back(q.start);
  make_local_quats_continuous(d, starts, cols);
  return d;
}

ReproInput load_repro(const std::string& input_csv, const std::string& frames_csv, int D, int P,
                      const std::vector<int>& quat_starts) {
  const CsvTable in = CsvTable::read(input_csv);
  ReproInput r;
  r.input_name = in.header()[0];
  const int N = static_cast<int>(in.rows());
  for (int n = 0; n < N; ++n) {
    r.input.push_back(in.number(std::size_t(n), 0));
    r.line.push_back(in.line(std::size_t(n)));
  }
  const CsvTable f = CsvTable::read(frames_csv);
  const int fs = f.require("step"), ff = f.require("frame");
  std::vector<int> acol, bcol;
  frame_columns(f, {"step", "frame"}, D, "(the model's)", acol, bcol);
  std::vector<TaskFrame> storage;
  storage.reserve(f.rows());
  std::vector<std::map<int, std::size_t>> per(static_cast<std::size_t>(P));
  std::vector<bool> have_static(static_cast<std::size_t>(P), false);
  std::vector<std::size_t> stat_idx(static_cast<std::size_t>(P), 0);
  for (std::size_t row = 0; row < f.rows(); ++row) {
    const long st = integer_at(f, row, fs);
    const long fr = integer_at(f, row, ff);
    if (fr < 0 || fr >= P)
      throw InputError(f.where(row, ff) + "frame " + std::to_string(fr) + " but the model has " + std::to_string(P) +
                       " frame(s)");
    if (st < -1 || st >= N)
      throw InputError(f.where(row, fs) + "step " + std::to_string(st) + " outside " + input_csv + " (0.." +
                       std::to_string(N - 1) + ", or -1)");
    storage.push_back(frame_at(f, row, D, acol, bcol));
    for (const int q : quat_starts)
      check_quat_frame(storage.back(), q, "xi[" + std::to_string(q) + "]", f.where(row, acol[std::size_t(q * (D + 1))]));
    const std::size_t j = std::size_t(fr);
    if (have_static[j] || (st == -1 && !per[j].empty()) || (st >= 0 && per[j].count(static_cast<int>(st))))
      throw InputError(f.where(row) + "duplicate frame " + std::to_string(fr));
    if (st == -1) {
      have_static[j] = true;
      stat_idx[j] = storage.size() - 1;
    } else {
      per[j][static_cast<int>(st)] = storage.size() - 1;
    }
  }
  // Each frame's quaternion blocks in one hemisphere over its steps (any sign gives the same reproduction).
  for (const int q : quat_starts)
    for (int j = 0; j < P; ++j) {
      std::vector<std::vector<TaskFrame*>> stream(1);
      if (have_static[std::size_t(j)])
        stream[0].push_back(&storage[stat_idx[std::size_t(j)]]);
      else
        for (const auto& kv : per[std::size_t(j)]) stream[0].push_back(&storage[kv.second]);
      canonical_frame_blocks(stream, q);
    }
  r.frames.resize(std::size_t(N));
  for (int n = 0; n < N; ++n)
    for (int j = 0; j < P; ++j) {
      std::size_t idx;
      if (have_static[std::size_t(j)]) {
        idx = stat_idx[std::size_t(j)];
      } else {
        auto it = per[std::size_t(j)].find(n);
        if (it == per[std::size_t(j)].end())
          throw InputError(frames_csv + ": frame " + std::to_string(j) + " missing at step " + std::to_string(n));
        idx = it->second;
      }
      r.frames[std::size_t(n)].push_back(storage[idx]);
    }
  return r;
}

}  // namespace bipose::train
