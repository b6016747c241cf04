#include "bipose/train/poses.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>

#include "bipose/train/csv.hpp"
#include "bipose/train/reproduce.hpp"

namespace bipose::train {

namespace {

std::string col_name(const CsvTable& t, int c) { return t.header()[std::size_t(c)]; }

// The four quaternion columns in w, x, y, z order.
std::array<int, 4> quat_columns(const CsvTable& t, QuatOrder order) {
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
    return {named[0], named[1], named[2], named[3]};
  }
  if (nnamed > 0) {
    const char* names[4] = {"qw", "qx", "qy", "qz"};
    for (int i = 0; i < 4; ++i)
      if (named[i] < 0) throw InputError(t.file() + ":1: missing column '" + names[i] + "' (the header has some of qw, qx, qy, qz)");
  }
  // Unlabelled components q0..q3 or q1..q4, in file order: the option says where the scalar is.
  for (int base = 0; base <= 1; ++base) {
    int c[4];
    bool all = true;
    for (int i = 0; i < 4; ++i) all = all && (c[i] = t.find("q" + std::to_string(base + i))) >= 0;
    if (!all) continue;
    if (order == QuatOrder::by_names)
      throw InputError(t.file() + ":1:" + std::to_string(c[0] + 1) + ": columns q" + std::to_string(base) + "..q" +
                       std::to_string(base + 3) + " do not say which component is the scalar; give --quat-order wxyz "
                       "(scalar first) or xyzw (scalar last)");
    if (order == QuatOrder::wxyz) return {c[0], c[1], c[2], c[3]};
    return {c[3], c[0], c[1], c[2]};
  }
  throw InputError(t.file() + ":1: missing quaternion columns: qw, qx, qy, qz (any order), or q0..q3 / q1..q4 with "
                   "--quat-order");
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
  const std::array<int, 4> qc = quat_columns(t, opt.quat_order);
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
    bipose::Quat<double> q(t.number(n, qc[0]), t.number(n, qc[1]), t.number(n, qc[2]), t.number(n, qc[3]));
    const double norm = q.norm();
    if (!(std::fabs(norm - 1.0) <= kQuatNormTol))
      throw InputError(t.where(n, qc[0]) + "quaternion (" + col_name(t, qc[0]) + ", " + col_name(t, qc[1]) + ", " +
                       col_name(t, qc[2]) + ", " + col_name(t, qc[3]) + ") has norm " + format_g6(norm) +
                       "; a unit quaternion is needed (within " + format_double(kQuatNormTol) + ")");
    q /= norm;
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

Resampled resample(const PoseRecording& r, double duration, double rate) {
  Resampled s;
  s.factor = duration / r.duration();
  const double step = 1.0 / rate;
  const long M = static_cast<long>(std::floor(duration * rate + 1e-9));
  std::size_t i = 0;
  for (long k = 0; k <= M; ++k) {
    const double ta = double(k) * step;
    const double tr = std::min(ta / s.factor, r.t.back());  // recorded time
    while (i + 2 < r.t.size() && r.t[i + 1] <= tr) ++i;
    const double u = std::clamp((tr - r.t[i]) / (r.t[i + 1] - r.t[i]), 0.0, 1.0);
    s.t.push_back(ta);
    s.p.push_back(r.p[i] + u * (r.p[i + 1] - r.p[i]));
    s.q.push_back(bipose::slerp(r.q[i], r.q[i + 1], u));
  }
  return s;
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

double aligned_duration(const std::vector<const PoseRecording*>& recs, const PoseOptions& opt) {
  if (opt.align == TimeAlign::none || recs.empty()) return 0.0;
  double sum = 0.0;
  for (const PoseRecording* r : recs) sum += r->duration();
  return sum / double(recs.size());
}

std::string AlignmentReport::text() const {
  char buf[512];
  if (align == TimeAlign::scale)
    std::snprintf(buf, sizeof buf,
                  "alignment scale: durations %.4g..%.4g s (recorded steps %.4g..%.4g ms) scaled to %.4g s (time "
                  "factors %.3g..%.3g), resampled at %g Hz; residual %.4g m (RMS distance of the aligned positions "
                  "from their mean)",
                  min_duration, max_duration, 1e3 * min_step, 1e3 * max_step, duration, min_factor, max_factor, rate,
                  residual);
  else
    std::snprintf(buf, sizeof buf,
                  "alignment none: durations %.4g..%.4g s (recorded steps %.4g..%.4g ms) kept, resampled at %g Hz; "
                  "residual %.4g m (RMS distance of the positions from their mean over the common %.4g s)",
                  min_duration, max_duration, 1e3 * min_step, 1e3 * max_step, rate, residual, min_duration);
  return buf;
}

GenericData pose_generic_data(const std::vector<const PoseRecording*>& recs, const PoseOptions& opt, double duration,
                              AlignmentReport* report) {
  if (duration <= 0.0) duration = aligned_duration(recs, opt);
  GenericData g;
  g.vars = {"t", "px", "py", "pz", "qw", "qx", "qy", "qz"};
  g.P = pose_frame_count(opt);
  g.quats.push_back({4, bipose::quat_identity<double>()});
  std::vector<Resampled> rs;
  std::size_t N = 0;
  for (const PoseRecording* r : recs) {
    rs.push_back(resample(*r, opt.align == TimeAlign::scale ? duration : r->duration(), opt.resample));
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
    a.align = opt.align;
    a.rate = opt.resample;
    a.duration = duration;
    a.min_duration = a.min_step = a.min_factor = 1e300;
    a.max_duration = a.max_step = a.max_factor = 0.0;
    std::size_t common = static_cast<std::size_t>(-1);
    for (std::size_t d = 0; d < recs.size(); ++d) {
      const double T = recs[d]->duration(), step = T / double(recs[d]->t.size() - 1);
      a.min_duration = std::min(a.min_duration, T), a.max_duration = std::max(a.max_duration, T);
      a.min_step = std::min(a.min_step, step), a.max_step = std::max(a.max_step, step);
      a.min_factor = std::min(a.min_factor, rs[d].factor), a.max_factor = std::max(a.max_factor, rs[d].factor);
      common = std::min(common, rs[d].t.size());
    }
    double sq = 0.0;
    for (std::size_t k = 0; k < common; ++k) {
      Eigen::Vector3d mean = Eigen::Vector3d::Zero();
      for (const Resampled& r : rs) mean += r.p[k];
      mean /= double(rs.size());
      for (const Resampled& r : rs) sq += (r.p[k] - mean).squaredNorm();
    }
    a.residual = std::sqrt(sq / double(common * rs.size()));
  }
  return g;
}

LooResult evaluate_loo(const std::vector<PoseRecording>& recs, const PoseOptions& opt, const EMOptions& em) {
  LooResult res;
  const bipose::ReproductionOrder orders[2] = {bipose::ReproductionOrder::product_then_gmr,
                                               bipose::ReproductionOrder::gmr_then_product};
  for (std::size_t h = 0; h < recs.size(); ++h) {
    std::vector<const PoseRecording*> train;
    for (std::size_t d = 0; d < recs.size(); ++d)
      if (d != h) train.push_back(&recs[d]);
    const double duration = aligned_duration(train, opt);
    const GenericData g = pose_generic_data(train, opt, duration);
    const TPData data = generic_tpdata(g);
    const EMResult r = train_tpgmm(data, em);
    // The held-out demonstration on the training set's time axis, with its own frames.
    const Resampled s = resample(recs[h], opt.align == TimeAlign::scale ? duration : recs[h].duration(), opt.resample);
    const std::vector<TaskFrame> frames = pose_frames(recs[h], opt);
    LooRow row;
    row.file = recs[h].file;
    row.samples = int(s.t.size());
    for (int o = 0; o < 2; ++o) {
      double sp = 0.0, sa = 0.0;
      for (std::size_t k = 0; k < s.t.size(); ++k) {
        const Reproduction rep = reproduce(r.model, s.t[k], frames, orders[o], {4});
        const Eigen::Vector3d p = rep.mu.segment<3>(0);
        const bipose::Quat<double> q = rep.mu.segment<4>(3);
        sp += (p - s.p[k]).squaredNorm();
        const double a = bipose::quat_angle(q, s.q[k]);
        sa += a * a;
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

}  // namespace bipose::train
