#include "bipose/train/poses.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <limits>
#include <optional>

#include "bipose/train/csv.hpp"
#include "bipose/train/reproduce.hpp"

namespace bipose::train {

namespace {

std::string col_name(const CsvTable& t, int c) { return t.header()[std::size_t(c)]; }

// The nine rotation-matrix columns r11..r33 (row-major), or none (all -1).
std::array<int, 9> rotation_columns(const CsvTable& t) {
  std::array<int, 9> c{};
  int found = 0;
  for (int i = 0; i < 9; ++i) found += int((c[std::size_t(i)] = t.find("r" + std::to_string(11 + 10 * (i / 3) + i % 3))) >= 0);
  if (found > 0 && found < 9)
    for (int i = 0; i < 9; ++i)
      if (c[std::size_t(i)] < 0)
        throw InputError(t.file() + ":1: missing column 'r" + std::to_string(11 + 10 * (i / 3) + i % 3) +
                         "' (the header has some of the rotation matrix r11..r33)");
  if (found == 0) c.fill(-1);
  return c;
}

// The unit quaternion of the rotation matrix at row n, refused at its first
// column unless orthonormal with det +1 within kRotationTol.
bipose::Quat<double> rotation_quat(const CsvTable& t, std::size_t n, const std::array<int, 9>& rc) {
  bipose::Mat3<double> R;
  for (int i = 0; i < 9; ++i) R(i / 3, i % 3) = t.number(n, rc[std::size_t(i)]);
  const double ortho = (R.transpose() * R - bipose::Mat3<double>::Identity()).cwiseAbs().maxCoeff();
  const double det = R.col(0).dot(bipose::cross3<double>(R.col(1), R.col(2)));  // core has no Eigen/LU
  if (!(ortho <= kRotationTol) || !(std::fabs(det - 1.0) <= kRotationTol))
    throw InputError(t.where(n, rc[0]) + "r11..r33 is not a rotation matrix: max |R^T R - I| = " + format_g6(ortho) +
                     ", det = " + format_g6(det) + " (a rotation needs both within " + format_double(kRotationTol) +
                     " of orthonormal and +1" + (det < 0.0 ? "; a negative determinant is a reflection" : "") + ")");
  return bipose::rotation_to_quat(R);
}

[[noreturn]] void missing_orientation(const CsvTable& t) {
  throw InputError(t.file() + ":1: missing orientation columns: qw, qx, qy, qz (any order), q0..q3 / q1..q4 with "
                   "--quat-order, or a rotation matrix r11..r33");
}

// The four quaternion columns in w, x, y, z order, or none when the header has
// no quaternion column (none of qw, qx, qy, qz, and no q0 or q1 to start q0..q3
// or q1..q4); some of them but not a whole quaternion is refused.
std::optional<std::array<int, 4>> quat_columns(const CsvTable& t, QuatOrder order) {
  const int named[4] = {t.find("qw"), t.find("qx"), t.find("qy"), t.find("qz")};
  const int nnamed = int(named[0] >= 0) + int(named[1] >= 0) + int(named[2] >= 0) + int(named[3] >= 0);
  if (nnamed == 4) {
    // The names say the order; an option that says otherwise is a mistake about the file.
    if (order != QuatOrder::by_names) {
      const bool scalar_first = named[0] < named[1] && named[0] < named[2] && named[0] < named[3];
      const bool scalar_last = named[0] > named[1] && named[0] > named[2] && named[0] > named[3];
      if ((order == QuatOrder::wxyz && !scalar_first) || (order == QuatOrder::xyzw && !scalar_last))
        throw InputError(t.file() + ":1:" + std::to_string(named[0] + 1) + ": --quat-order " +
                         (order == QuatOrder::wxyz ? "wxyz" : "xyzw") + " but the header names the scalar 'qw' " +
                         (scalar_first ? "first" : scalar_last ? "last" : "between x, y and z") +
                         "; the names decide, drop --quat-order");
    }
    return std::array<int, 4>{named[0], named[1], named[2], named[3]};
  }
  if (nnamed > 0) {
    const char* names[4] = {"qw", "qx", "qy", "qz"};
    for (int i = 0; i < 4; ++i)
      if (named[i] < 0) throw InputError(t.file() + ":1: missing column '" + names[i] + "' (the header has some of qw, qx, qy, qz)");
  }
  // Unlabelled components q0..q3 or q1..q4, in file order: the option says where the scalar is.
  bool started = false;
  for (int base = 0; base <= 1; ++base) {
    int c[4];
    bool all = true;
    for (int i = 0; i < 4; ++i) all = all && (c[i] = t.find("q" + std::to_string(base + i))) >= 0;
    started = started || c[0] >= 0;
    if (!all) continue;
    if (order == QuatOrder::by_names)
      throw InputError(t.file() + ":1:" + std::to_string(c[0] + 1) + ": columns q" + std::to_string(base) + "..q" +
                       std::to_string(base + 3) + " do not say which component is the scalar; give --quat-order wxyz "
                       "(scalar first) or xyzw (scalar last)");
    if (order == QuatOrder::wxyz) return std::array<int, 4>{c[0], c[1], c[2], c[3]};
    return std::array<int, 4>{c[3], c[0], c[1], c[2]};
  }
  if (!started) return std::nullopt;
  missing_orientation(t);
}

}  // namespace

PoseRecording load_pose_csv(const std::string& path, const PoseOptions& opt) {
  const CsvTable t = CsvTable::read(path);
  PoseRecording r;
  r.file = path;
  const int tc = t.find("t");
  if (tc >= 0 && opt.rate > 0.0)
    throw InputError(path + ":1:" + std::to_string(tc + 1) +
                     ": the file has a time column 't'; --rate is for recordings without one (drop it)");
  if (tc < 0 && !(opt.rate > 0.0))
    throw InputError(path + ":1: missing column 't' (seconds); for a recording without times give its rate, --rate HZ");
  const int pc[3] = {t.require("px"), t.require("py"), t.require("pz")};
  // Quaternion columns when there are any (the names decide), else a rotation matrix.
  const std::optional<std::array<int, 4>> quat = quat_columns(t, opt.quat_order);
  const std::array<int, 9> rc = quat ? std::array<int, 9>{-1, -1, -1, -1, -1, -1, -1, -1, -1} : rotation_columns(t);
  if (rc[0] >= 0 && opt.quat_order != QuatOrder::by_names)
    throw InputError(t.file() + ":1:" + std::to_string(rc[0] + 1) +
                     ": the orientation is a rotation matrix r11..r33; --quat-order is for quaternion columns (drop it)");
  if (!quat && rc[0] < 0) missing_orientation(t);
  const std::array<int, 4> qc = quat ? *quat : std::array<int, 4>{-1, -1, -1, -1};
  const int phc = opt.phase_column.empty() ? -1 : t.require(opt.phase_column);
  const std::size_t N = t.rows();
  if (N < std::size_t(kMinDemoRows))
    throw InputError(path + ": " + std::to_string(N) + " data row(s), at least " + std::to_string(kMinDemoRows) +
                     " are needed");
  for (std::size_t n = 0; n < N; ++n) {
    const double tn = tc >= 0 ? t.number(n, tc) : double(n) / opt.rate;
    if (n > 0 && !(tn > r.t.back()))
      throw InputError(t.where(n, tc) + "t is not strictly increasing (" + format_g6(tn) + " after " +
                       format_g6(r.t.back()) + ")");
    r.t.push_back(tn);
    r.p.emplace_back(t.number(n, pc[0]), t.number(n, pc[1]), t.number(n, pc[2]));
    bipose::Quat<double> q;
    if (rc[0] >= 0) {
      q = rotation_quat(t, n, rc);
    } else {
      q = bipose::Quat<double>(t.number(n, qc[0]), t.number(n, qc[1]), t.number(n, qc[2]), t.number(n, qc[3]));
      const double norm = q.norm();
      if (!(std::fabs(norm - 1.0) <= kQuatNormTol))
        throw InputError(t.where(n, qc[0]) + "quaternion (" + col_name(t, qc[0]) + ", " + col_name(t, qc[1]) + ", " +
                         col_name(t, qc[2]) + ", " + col_name(t, qc[3]) + ") has norm " + format_g6(norm) +
                         "; a unit quaternion is needed (within " + format_double(kQuatNormTol) + ")");
      q /= norm;
    }
    if (phc >= 0) {
      const double v = t.number(n, phc);
      if (!(v == std::floor(v) && std::fabs(v) <= double(std::numeric_limits<int>::max())))
        throw InputError(t.where(n, phc) + "phase label " + t.field(n, phc) + " is not an integer (column '" +
                         opt.phase_column + "')");
      if (r.phases.empty() || r.phases.back().label != long(v)) r.phases.push_back({long(v), n, t.where(n, phc)});
      if (n + 1 == N) r.end_where = t.where(n, phc);
    }
    r.q.push_back(n > 0 ? bipose::align_hemisphere(q, r.q.back()) : q);
  }
  const double t0 = r.t.front();
  for (double& v : r.t) v -= t0;
  return r;
}

std::vector<PoseRecording> load_pose_dir(const std::string& dir, const PoseOptions& opt) {
  std::vector<PoseRecording> out;
  for (const std::string& f : demonstration_files(dir)) out.push_back(load_pose_csv(f, opt));
  if (out.size() < 2) throw InputError(dir + ": " + std::to_string(out.size()) + " recording(s); at least 2 are needed");
  return out;
}

int pose_frame_count(const PoseOptions& opt) {
  return int(opt.frame_world) + int(opt.frame_start) + int(opt.frame_end);
}

std::vector<TaskFrame> pose_frames(const PoseRecording& r, const PoseOptions& opt) {
  std::vector<TaskFrame> fs;
  auto add = [&fs](const Eigen::Vector3d& p, const bipose::Quat<double>& q) {
    TaskFrame f;
    f.A = Eigen::MatrixXd::Identity(8, 8);
    f.b = Eigen::VectorXd::Zero(8);
    f.A.block<3, 3>(1, 1) = bipose::quat_to_rotation(q);
    f.A.block<4, 4>(4, 4) = bipose::qmatrix(q);
    f.b.segment<3>(1) = p;
    fs.push_back(std::move(f));
  };
  if (opt.frame_world) add(Eigen::Vector3d::Zero(), bipose::quat_identity<double>());
  if (opt.frame_start) add(r.p.front(), r.q.front());
  if (opt.frame_end) add(r.p.back(), r.q.back());
  return fs;
}

std::string AlignmentReport::text() const {
  char head[256], tail[256];
  std::snprintf(head, sizeof head, "alignment %s: durations %.4g..%.4g s (recorded steps %.4g..%.4g ms) ",
                align_name(align), min_duration, max_duration, 1e3 * min_step, 1e3 * max_step);
  std::string s = head;
  const std::string ref = reference.substr(reference.find_last_of('/') + 1);
  if (align == TimeAlign::none)
    s += "kept";
  else if (align == TimeAlign::scale)
    s += "scaled to their mean, " + format_g6(duration) + " s";
  else if (align == TimeAlign::dtw)
    s += "warped (DTW, Sakoe-Chiba slope P = 1, 1 rad as " + format_g6(metres_per_radian) + " m) onto " + ref + ", " +
         format_g6(duration) + " s";
  else
    s += "piecewise linear between " + std::to_string(phases) + " phases, each scaled to its mean duration, " +
         format_g6(duration) + " s";
  std::snprintf(tail, sizeof tail,
                " (time factors %.3g..%.3g), resampled at %g Hz; residual %.4g m, %.4g deg (RMS distance and angle "
                "of the aligned poses to the median-duration recording %s)",
                min_factor, max_factor, rate, residual_pos, residual_deg, ref.c_str());
  return s + tail;
}

GenericData pose_generic_data(const std::vector<const PoseRecording*>& recs, const PoseOptions& opt,
                              const AlignTarget* target, AlignmentReport* report) {
  AlignTarget own;
  if (!target) {
    own = align_target(recs, opt.align, opt.resample);
    target = &own;
  }
  GenericData g;
  g.vars = {"t", "px", "py", "pz", "qw", "qx", "qy", "qz"};
  g.P = pose_frame_count(opt);
  g.quats.push_back({4, bipose::quat_identity<double>()});
  std::vector<Resampled> rs;
  std::size_t N = 0;
  for (const PoseRecording* r : recs) {
    rs.push_back(align_recording(*r, *target));
    N += rs.back().t.size();
  }
  g.xi.resize(8, Eigen::Index(N));
  Eigen::Index n = 0;
  for (std::size_t d = 0; d < recs.size(); ++d) {
    g.demo_ids.push_back(long(d));
    const std::vector<TaskFrame> fs = pose_frames(*recs[d], opt);
    for (std::size_t k = 0; k < rs[d].t.size(); ++k, ++n) {
      g.demo_of.push_back(int(d));
      g.xi(0, n) = rs[d].t[k];
      g.xi.col(n).segment<3>(1) = rs[d].p[k];
      g.xi.col(n).segment<4>(4) = rs[d].q[k];
      g.frames.push_back(fs);
    }
  }
  make_generic_signs_consistent(g, nullptr);
  if (report) {
    AlignmentReport& a = *report;
    a.align = target->align;
    a.rate = target->rate;
    a.duration = target->duration;
    a.reference = target->reference_file;
    a.metres_per_radian = target->metres_per_radian;
    a.phases = target->phase_labels.size();
    a.min_duration = a.min_step = a.min_factor = 1e300;
    a.max_duration = a.max_step = a.max_factor = 0.0;
    const std::size_t ref = median_duration_index(recs);
    double sp = 0.0, sa = 0.0;
    std::size_t count = 0;
    for (std::size_t d = 0; d < recs.size(); ++d) {
      const double T = recs[d]->duration(), step = T / double(recs[d]->t.size() - 1);
      a.min_duration = std::min(a.min_duration, T), a.max_duration = std::max(a.max_duration, T);
      a.min_step = std::min(a.min_step, step), a.max_step = std::max(a.max_step, step);
      a.min_factor = std::min(a.min_factor, rs[d].factor), a.max_factor = std::max(a.max_factor, rs[d].factor);
      if (d == ref) continue;
      for (std::size_t k = 0; k < std::min(rs[d].t.size(), rs[ref].t.size()); ++k, ++count) {
        sp += (rs[d].p[k] - rs[ref].p[k]).squaredNorm();
        const double ang = bipose::quat_angle(rs[d].q[k], rs[ref].q[k]);
        sa += ang * ang;
      }
    }
    if (a.align == TimeAlign::none) a.duration = a.max_duration;
    a.residual_pos = count ? std::sqrt(sp / double(count)) : 0.0;
    a.residual_deg = count ? std::sqrt(sa / double(count)) * 180.0 / M_PI : 0.0;
  }
  return g;
}

LooResult evaluate_loo(const std::vector<PoseRecording>& recs, const PoseOptions& opt, const EMOptions& em,
                       HeldOutTiming timing) {
  LooResult res;
  const bipose::ReproductionOrder orders[2] = {bipose::ReproductionOrder::product_then_gmr,
                                               bipose::ReproductionOrder::gmr_then_product};
  for (std::size_t h = 0; h < recs.size(); ++h) {
    std::vector<const PoseRecording*> train;
    for (std::size_t d = 0; d < recs.size(); ++d)
      if (d != h) train.push_back(&recs[d]);
    const AlignTarget target = align_target(train, opt.align, opt.resample);
    const GenericData g = pose_generic_data(train, opt, &target);
    const TPData data = generic_tpdata(g);
    const EMResult r = train_tpgmm(data, em);
    // The held-out demonstration on the training set's time axis (aligned to its target, or scaled
    // linearly onto its duration), with its own frames.
    const Resampled s = timing == HeldOutTiming::aligned || target.align == TimeAlign::none
                            ? align_recording(recs[h], target)
                            : resample(recs[h], target.duration, target.rate);
    const std::vector<TaskFrame> frames = pose_frames(recs[h], opt);
    LooRow row;
    row.file = recs[h].file;
    row.samples = int(s.t.size());
    row.table.resize(Eigen::Index(s.t.size()), kLooColumnCount);
    for (std::size_t k = 0; k < s.t.size(); ++k) {
      row.table(Eigen::Index(k), 0) = s.t[k];
      row.table.row(Eigen::Index(k)).segment<3>(1) = s.p[k].transpose();
      row.table.row(Eigen::Index(k)).segment<4>(4) = s.q[k].transpose();
    }
    for (int o = 0; o < 2; ++o) {
      double sp = 0.0, sa = 0.0;
      for (std::size_t k = 0; k < s.t.size(); ++k) {
        const Reproduction rep = reproduce(r.model, s.t[k], frames, orders[o], {4});
        const Eigen::Vector3d p = rep.mu.segment<3>(0);
        const bipose::Quat<double> q = rep.mu.segment<4>(3);
        sp += (p - s.p[k]).squaredNorm();
        const double a = bipose::quat_angle(q, s.q[k]);
        sa += a * a;
        row.table.row(Eigen::Index(k)).segment<3>(8 + 7 * o) = p.transpose();
        row.table.row(Eigen::Index(k)).segment<4>(11 + 7 * o) = bipose::align_hemisphere(q, s.q[k]).transpose();
      }
      row.pos_rmse[o] = std::sqrt(sp / double(s.t.size()));
      row.ori_rmse_deg[o] = std::sqrt(sa / double(s.t.size())) * 180.0 / M_PI;
      res.mean_pos[o] += row.pos_rmse[o] / double(recs.size());
      res.mean_ori[o] += row.ori_rmse_deg[o] / double(recs.size());
    }
    res.rows.push_back(row);
  }
  return res;
}

std::string loo_csv(const LooRow& row) {
  std::string s;
  for (int c = 0; c < kLooColumnCount; ++c) s += std::string(c ? "," : "") + kLooColumns[c];
  s += "\n";
  for (Eigen::Index k = 0; k < row.table.rows(); ++k) {
    for (int c = 0; c < kLooColumnCount; ++c) s += (c ? "," : "") + format_double(row.table(k, c));
    s += "\n";
  }
  return s;
}

}  // namespace bipose::train
