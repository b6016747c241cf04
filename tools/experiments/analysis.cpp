#include "analysis.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>

#include "bipose/core/columns.hpp"
#include "bipose/train/csv.hpp"

namespace bipose::cli::exp {

namespace {

constexpr double kPi = 3.14159265358979323846;
double deg(double rad) { return rad * 180.0 / kPi; }
double rad(double d) { return d * kPi / 180.0; }

/// A pose's fields: the demonstration columns of the left pose without "l_".
std::vector<std::string> pose_fields() {
  std::vector<std::string> f;
  for (const char* c : bipose::columns::kDemo)
    if (std::string(c).rfind("l_", 0) == 0) f.push_back(std::string(c).substr(2));
  return f;
}

/// Linear interpolation of x(t_src) at t, held at the ends (numpy's interp).
double interp1(const std::vector<double>& ts, const std::vector<double>& x, double t) {
  if (t <= ts.front()) return x.front();
  if (t >= ts.back()) return x.back();
  const std::size_t j = std::size_t(std::upper_bound(ts.begin(), ts.end(), t) - ts.begin());
  const double t0 = ts[j - 1], t1 = ts[j];
  if (t1 == t0) return x[j];
  return x[j - 1] + (t - t0) / (t1 - t0) * (x[j] - x[j - 1]);
}

/// Componentwise linear interpolation of the rows x(ts) at t (V: Eigen fixed vector).
template <class V>
std::vector<V> interp_rows(const std::vector<double>& ts, const std::vector<V>& x, const std::vector<double>& t) {
  constexpr int N = int(V::RowsAtCompileTime);
  std::vector<double> c[std::size_t(N)];
  for (int k = 0; k < N; ++k)
    for (const V& v : x) c[k].push_back(v[k]);
  std::vector<V> out(t.size());
  for (std::size_t i = 0; i < t.size(); ++i)
    for (int k = 0; k < N; ++k) out[i][k] = interp1(ts, c[k], t[i]);
  return out;
}

std::vector<V3> interp_p(const std::vector<double>& ts, const std::vector<V3>& p, const std::vector<double>& t) {
  return interp_rows(ts, p, t);
}

/// Sign-continuous quaternion sequence.
std::vector<Q> continuous(std::vector<Q> q) {
  for (std::size_t i = 1; i < q.size(); ++i)
    if (q[i].dot(q[i - 1]) < 0) q[i] = -q[i];
  return q;
}

/// Componentwise interpolation of the sign-continuous sequence, normalised.
std::vector<Q> interp_q(const std::vector<double>& ts, const std::vector<Q>& q_src, const std::vector<double>& t) {
  std::vector<Q> out = interp_rows(ts, continuous(q_src), t);
  for (Q& q : out) q /= q.norm();
  return out;
}

Q hemi(const Q& q, const Q& ref) { return q.dot(ref) < 0 ? Q(-q) : q; }

/// Pose in the object frame (op, oq).
void in_object(const V3& p, const Q& q, const V3& op, const Q& oq, V3& lp, Q& lq) {
  const Q c = bipose::qconj(oq);
  lp = bipose::qrotate(c, V3(p - op));
  lq = bipose::qmul(c, q);
}

double yaw_of(const Q& q) {
  const double w = q[0], x = q[1], y = q[2], z = q[3];
  return std::atan2(2 * (x * y + w * z), 1 - 2 * (y * y + z * z));
}

/// The first n times of t that are <= t_max (the logs' times increase).
std::size_t prefix_upto(const std::vector<double>& t, double t_max) {
  std::size_t n = 0;
  while (n < t.size() && t[n] <= t_max) ++n;
  return n;
}

double rms(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x * x;
  return v.empty() ? std::nan("") : std::sqrt(s / double(v.size()));
}

const char* const kArms[2][2] = {{"l", "left"}, {"r", "right"}};

/// numpy's unwrap of one angle sequence.
void unwrap(std::vector<double>& e) {
  double correction = 0;
  for (std::size_t i = 1; i < e.size(); ++i) {
    const double d = e[i] - (e[i - 1] - correction);
    double dd = std::fmod(d + kPi, 2 * kPi);
    if (dd < 0) dd += 2 * kPi;
    dd -= kPi;
    if (dd == -kPi && d > 0) dd = kPi;
    if (std::fabs(d) >= kPi) correction += dd - d;
    e[i] += correction;
  }
}

}  // namespace

void put_coverage(Json& res, const std::vector<double>& log_t, const std::vector<double>& task_t) {
  const double t0 = task_t.front(), t1 = task_t.back();
  const double span = std::min(log_t.back(), t1) - std::max(log_t.front(), t0);
  res["coverage"] = t1 > t0 ? std::clamp(span / (t1 - t0), 0.0, 1.0) : (span >= 0 ? 1.0 : 0.0);
  auto step = [](const std::vector<double>& t) { return t.size() > 1 ? (t.back() - t.front()) / double(t.size() - 1) : 0.0; };
  const double tol = std::max(step(log_t), step(task_t)) * (1 + bipose::train::kUniformDtTol);
  res["covers_task"] = Json::boolean(log_t.front() <= t0 + tol && log_t.back() >= t1 - tol);
}

bool covers_task(const Json& metrics) {
  const Json* c = metrics.at("covers_task");
  return c != nullptr && c->kind() == Json::Kind::boolean && c->truth();
}

const std::vector<double>& Log::col(const std::string& name) const {
  const auto it = num.find(name);
  if (it == num.end()) throw std::runtime_error(file + ": missing column '" + name + "'");
  return it->second;
}

Log load_log(const std::string& path, bipose::train::Warnings* warnings, int min_rows) {
  bipose::train::Warnings dropped;
  Log log;
  static_cast<bipose::train::ColumnFile&>(log) = bipose::train::read_columns(path, warnings ? *warnings : dropped, min_rows);
  return log;
}

PoseSeries pose(const Log& log, const std::string& prefix) {
  static const std::vector<std::string> f = pose_fields();
  std::vector<const std::vector<double>*> c;
  for (const std::string& name : f) c.push_back(&log.col(prefix + "_" + name));
  PoseSeries s;
  s.p.resize(log.rows);
  s.q.resize(log.rows);
  for (std::size_t i = 0; i < log.rows; ++i) {
    s.p[i] = V3((*c[0])[i], (*c[1])[i], (*c[2])[i]);
    s.q[i] = Q((*c[3])[i], (*c[4])[i], (*c[5])[i], (*c[6])[i]);
  }
  return s;
}

void object_pose(const Log& log, V3& p, Q& q) {
  const PoseSeries o = pose(log, "o");
  p = o.p[0];
  q = o.q[0];
}

V3 euler_zyx(const Q& q) {
  const double w = q[0], x = q[1], y = q[2], z = q[3];
  return V3(std::atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z)),
            std::asin(std::clamp(2 * (w * y - z * x), -1.0, 1.0)),
            std::atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y)));
}

Json nominal_metrics(const Log& log, const Log& demo) {
  const std::vector<double>& t = log.t();
  const std::vector<double>& td = demo.t();
  const std::size_t n = prefix_upto(t, td.back());
  const std::vector<double> tm(t.begin(), t.begin() + long(n));
  V3 op;
  Q oq;
  object_pose(demo, op, oq);
  Json res = Json::object();
  for (const auto& arm : kArms) {
    const PoseSeries s = pose(log, arm[0]), d = pose(demo, arm[0]);
    const std::vector<V3> dpi = interp_p(td, d.p, tm);
    const std::vector<Q> dqi = interp_q(td, d.q, tm);
    std::vector<double> dist(n), ang(n);
    for (std::size_t i = 0; i < n; ++i) {
      V3 lp, rp;
      Q lq, rq;
      in_object(s.p[i], s.q[i], op, oq, lp, lq);
      in_object(dpi[i], dqi[i], op, oq, rp, rq);
      dist[i] = (lp - rp).norm();
      ang[i] = bipose::quat_angle(s.q[i], dqi[i]);
    }
    res[std::string(arm[1]) + "_pos_rmse_m"] = rms(dist);
    res[std::string(arm[1]) + "_ang_err_deg"] = deg(rms(ang));
  }
  return res;
}

DemoSpread demos_in_object(const std::vector<Log>& demos, const std::string& arm) {
  DemoSpread s;
  std::size_t n = demos.front().rows;
  for (const Log& d : demos) n = std::min(n, d.rows);
  for (const Log& d : demos) {
    V3 op;
    Q oq;
    object_pose(d, op, oq);
    const PoseSeries ps = pose(d, arm);
    std::vector<V3> P(n);
    std::vector<Q> Qv(n);
    for (std::size_t i = 0; i < n; ++i) in_object(ps.p[i], ps.q[i], op, oq, P[i], Qv[i]);
    s.P.push_back(std::move(P));
    s.Qs.push_back(continuous(std::move(Qv)));
  }
  // Each stream is continuous; a whole demonstration takes the sign that agrees
  // with the first one over the common rows (a per-sample alignment to one
  // reference would split a stream that turns further than a hemisphere).
  for (std::vector<Q>& qs : s.Qs) {
    double agree = 0.0;
    for (std::size_t i = 0; i < n; ++i) agree += qs[i].dot(s.Qs[0][i]);
    if (agree < 0.0)
      for (Q& q : qs) q = -q;
  }
  const std::size_t nd = demos.size();
  s.t.assign(demos[0].t().begin(), demos[0].t().begin() + long(n));
  s.mu_p.assign(n, V3::Zero());
  s.sd_p.assign(n, V3::Zero());
  s.mu_q.assign(n, Q::Zero());
  s.sd_a.assign(n, 0.0);
  for (std::size_t i = 0; i < n; ++i) {
    for (std::size_t d = 0; d < nd; ++d) {
      s.mu_p[i] += s.P[d][i];
      s.mu_q[i] += s.Qs[d][i];
    }
    s.mu_p[i] /= double(nd);
    s.mu_q[i] /= double(nd);
    s.mu_q[i] /= s.mu_q[i].norm();
    V3 var = V3::Zero();
    double a2 = 0;
    for (std::size_t d = 0; d < nd; ++d) {
      var += (s.P[d][i] - s.mu_p[i]).cwiseAbs2();
      const double a = bipose::quat_angle(s.Qs[d][i], s.mu_q[i]);
      a2 += a * a;
    }
    s.sd_p[i] = (var / double(nd > 1 ? nd - 1 : 1)).cwiseSqrt();
    s.sd_a[i] = std::sqrt(a2 / double(std::max<std::size_t>(1, nd - 1)));
  }
  return s;
}

Json spread_metrics(const Log& log, const V3& op, const Q& oq, const std::vector<Log>& demos) {
  Json res = Json::object();
  for (const auto& arm : kArms) {
    const DemoSpread s = demos_in_object(demos, arm[0]);
    put_coverage(res, log.t(), s.t);
    const std::size_t n = prefix_upto(s.t, log.t().back());
    const std::vector<double> tm(s.t.begin(), s.t.begin() + long(n));
    const PoseSeries ps = pose(log, arm[0]);
    const std::vector<V3> pi = interp_p(log.t(), ps.p, tm);
    const std::vector<Q> qi = interp_q(log.t(), ps.q, tm);
    std::vector<double> dist(n), ang(n);
    double inside = 0;
    for (std::size_t i = 0; i < n; ++i) {
      V3 lp;
      Q lq;
      in_object(pi[i], qi[i], op, oq, lp, lq);
      const V3 d = lp - s.mu_p[i];
      bool in_p = true;
      for (int k = 0; k < 3; ++k) in_p = in_p && std::fabs(d[k]) <= std::max(2 * s.sd_p[i][k], kEnvelopeFloorM);
      ang[i] = bipose::quat_angle(lq, s.mu_q[i]);
      const bool in_q = ang[i] <= std::max(2 * s.sd_a[i], rad(kEnvelopeFloorDeg));
      inside += in_p && in_q ? 1.0 : 0.0;
      dist[i] = d.norm();
    }
    double demo2 = 0;
    std::size_t count = 0;
    for (const std::vector<V3>& P : s.P)
      for (std::size_t i = 0; i < P.size(); ++i, ++count) demo2 += (P[i] - s.mu_p[i]).squaredNorm();
    const std::string h = arm[1];
    res[h + "_in_envelope_share"] = n ? inside / double(n) : std::nan("");
    res[h + "_to_mean_rmse_m"] = rms(dist);
    res[h + "_to_mean_ang_deg"] = deg(rms(ang));
    res[h + "_demos_to_mean_rmse_m"] = std::sqrt(demo2 / double(count));
  }
  return res;
}

Json perturbation_metrics(const Log& a, const Log& b, const Log& ref, double t0, double t1) {
  const std::vector<double>& t = b.t();
  const std::size_t n = std::min(a.rows, b.rows);
  const PoseSeries ra = pose(a, "r"), rb = pose(b, "r"), la = pose(a, "l_att"), lb = pose(b, "l_att");
  std::size_t best = 0;
  double best_v = -2;
  for (std::size_t i = 0; i < n; ++i) {
    const double v = t[i] >= t0 && t[i] < t1 ? std::fabs(rb.p[i][1] - ra.p[i][1]) : -1.0;
    if (v > best_v) {
      best_v = v;
      best = i;
    }
  }
  const double d_right = rb.p[best][1] - ra.p[best][1], d_left = lb.p[best][1] - la.p[best][1];
  const PoseSeries bl = pose(b, "l"), br = pose(b, "r"), dl = pose(ref, "l"), dr = pose(ref, "r");
  std::vector<Q> drel(ref.rows);
  for (std::size_t i = 0; i < ref.rows; ++i) drel[i] = bipose::qmul(bipose::qconj(dl.q[i]), dr.q[i]);
  const std::size_t m = prefix_upto(std::vector<double>(t.begin(), t.begin() + long(n)), ref.t().back());
  const std::vector<Q> drel_i = interp_q(ref.t(), drel, std::vector<double>(t.begin(), t.begin() + long(m)));
  double drift = 0;
  for (std::size_t i = 0; i < m; ++i)
    drift = std::max(drift, bipose::quat_angle(bipose::qmul(bipose::qconj(bl.q[i]), br.q[i]), drel_i[i]));
  Json res = Json::object();
  put_coverage(res, a.t().back() < b.t().back() ? a.t() : b.t(), ref.t());
  res["left_shift_ratio"] = std::fabs(d_right) > 1e-6 ? d_left / d_right : std::nan("");
  res["right_displacement_m"] = d_right;
  res["left_attractor_shift_m"] = d_left;
  res["rel_orient_drift_rad"] = drift;
  return res;
}

Json extrapolation_metrics(const Log& log, const std::vector<Log>& demos, const Q& oq0, const V3& opx, const Q& oqx) {
  Json res = Json::object();
  for (const auto& arm : kArms) {
    const DemoSpread s = demos_in_object(demos, arm[0]);
    put_coverage(res, log.t(), s.t);
    const std::size_t n = prefix_upto(s.t, log.t().back());
    const std::vector<Q> q =
        interp_q(log.t(), pose(log, arm[0]).q, std::vector<double>(s.t.begin(), s.t.begin() + long(n)));
    double yaw = 0;
    std::vector<double> ang(n);
    for (std::size_t i = 0; i < n; ++i) {
      const Q ref_w = bipose::qmul(oq0, s.mu_q[i]);
      yaw += yaw_of(hemi(bipose::qmul(q[i], bipose::qconj(ref_w)), Q(1, 0, 0, 0)));
      V3 lp;
      Q lq;
      in_object(V3::Zero(), q[i], opx, oqx, lp, lq);
      ang[i] = bipose::quat_angle(lq, s.mu_q[i]);
    }
    res[std::string(arm[1]) + "_yaw_offset_rad"] = yaw / double(n);
    res[std::string(arm[1]) + "_ang_err_obj_deg"] = deg(rms(ang));
  }
  return res;
}

Json agreement_metrics(const Log& a, const Log& b) {
  const std::size_t n = std::min(a.rows, b.rows);
  Json res = Json::object();
  put_coverage(res, a.t().back() < b.t().back() ? a.t() : b.t(), a.t().back() < b.t().back() ? b.t() : a.t());
  for (const char* what : {"att", "ee"}) {
    double dp = 0, da = 0;
    for (const auto& arm : kArms) {
      const std::string prefix = std::string(what) == "att" ? std::string(arm[0]) + "_att" : std::string(arm[0]);
      const PoseSeries pa = pose(a, prefix), pb = pose(b, prefix);
      for (std::size_t i = 0; i < n; ++i) {
        dp = std::max(dp, (pa.p[i] - pb.p[i]).norm());
        da = std::max(da, bipose::quat_angle(pa.q[i], pb.q[i]));
      }
    }
    res[std::string(what) + "_pos_max_mm"] = 1000.0 * dp;
    res[std::string(what) + "_ang_max_deg"] = deg(da);
  }
  return res;
}

std::vector<double> mean_stiffness(const Log& log, const std::string& arm, const std::string& part) {
  std::vector<double> k(log.rows, 0.0);
  for (int i = 0; i < 3; ++i) {
    const std::vector<double>& c = log.col(arm + "_" + part + "_" + std::to_string(i));
    for (std::size_t r = 0; r < log.rows; ++r) k[r] += c[r];
  }
  for (double& v : k) v /= 3.0;
  return k;
}

std::vector<double> right_spread(const DemoSpread& s) {
  std::vector<double> out(s.t.size());
  for (std::size_t i = 0; i < s.t.size(); ++i) {
    double sum = 0;
    for (const std::vector<V3>& P : s.P) sum += (P[i] - s.mu_p[i]).squaredNorm();
    out[i] = std::sqrt(sum / double(s.P.size()));
  }
  return out;
}

ViewRefs view_refs(const Log& demo0) {
  ViewRefs r;
  V3 op;
  Q oq;
  object_pose(demo0, op, oq);
  for (int a = 0; a < 2; ++a) {
    const PoseSeries s = pose(demo0, kArms[a][0]);
    V3 lp;
    Q lq;
    in_object(s.p[0], s.q[0], op, oq, lp, lq);
    r.ref_q[a] = lq;
    r.euler_w[a] = euler_zyx(s.q[0]);
    r.euler_o[a] = euler_zyx(lq);
  }
  r.have_euler = true;
  return r;
}

std::string plot_view_csv(const Log& log, const V3& op, const Q& oq, const ViewRefs& refs) {
  struct Block {
    std::string prefix;
    int arm;
  };
  std::vector<Block> blocks;
  for (int a = 0; a < 2; ++a) {
    blocks.push_back({kArms[a][0], a});
    if (log.has(std::string(kArms[a][0]) + "_att_px")) blocks.push_back({std::string(kArms[a][0]) + "_att", a});
  }
  const std::size_t n = log.rows;
  std::vector<std::string> head{"t"};
  std::vector<std::vector<double>> cols{log.t()};
  auto add = [&](const std::string& name, std::vector<double> v) {
    head.push_back(name);
    cols.push_back(std::move(v));
  };
  const char* pc = "xyz";
  const char* qc = "wxyz";
  const char* ec[3] = {"alpha", "beta", "gamma"};
  for (const Block& b : blocks) {
    const PoseSeries s = pose(log, b.prefix);
    std::vector<V3> lp(n);
    std::vector<Q> lq(n);
    for (std::size_t i = 0; i < n; ++i) in_object(s.p[i], s.q[i], op, oq, lp[i], lq[i]);
    lq = continuous(lq);
    // The whole stream in the sign that agrees best with the model's reference
    // (per sample, a stream turning further than a hemisphere would jump).
    double agree = 0.0;
    for (const Q& q : lq) agree += q.dot(refs.ref_q[b.arm]);
    if (agree < 0.0)
      for (Q& q : lq) q = -q;
    for (int k = 0; k < 3; ++k) {
      std::vector<double> v(n);
      for (std::size_t i = 0; i < n; ++i) v[i] = lp[i][k];
      add(b.prefix + "_obj_p" + pc[k], std::move(v));
    }
    for (int k = 0; k < 4; ++k) {
      std::vector<double> v(n);
      for (std::size_t i = 0; i < n; ++i) v[i] = lq[i][k];
      add(b.prefix + "_obj_q" + qc[k], std::move(v));
    }
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) {
        std::vector<double> v(n);
        for (std::size_t i = 0; i < n; ++i) v[i] = bipose::quat_to_rotation(s.q[i])(r, c);
        add(b.prefix + "_R" + std::to_string(r) + std::to_string(c), std::move(v));
      }
    for (int frame = 0; frame < 2; ++frame) {
      std::vector<double> e[3];
      for (std::size_t i = 0; i < n; ++i) {
        const V3 a = euler_zyx(frame == 0 ? s.q[i] : lq[i]);
        for (int k = 0; k < 3; ++k) e[k].push_back(a[k]);
      }
      const V3& ref = frame == 0 ? refs.euler_w[b.arm] : refs.euler_o[b.arm];
      for (int k = 0; k < 3; ++k) {
        unwrap(e[k]);
        if (refs.have_euler && n > 0) {
          const double shift = 2 * kPi * std::nearbyint((e[k][0] - ref[k]) / (2 * kPi));
          for (double& x : e[k]) x -= shift;
        }
        add(b.prefix + (frame == 0 ? "_euler_w_" : "_euler_o_") + ec[k], std::move(e[k]));
      }
    }
  }
  if (log.has("o_qw")) {  // the object frame's axes in the world
    const PoseSeries o = pose(log, "o");
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) {
        std::vector<double> v(n);
        for (std::size_t i = 0; i < n; ++i) v[i] = bipose::quat_to_rotation(o.q[i])(r, c);
        add("o_R" + std::to_string(r) + std::to_string(c), std::move(v));
      }
  }
  {  // the relative orientation of the hands, conj(q_L) q_R
    const PoseSeries l = pose(log, "l"), r = pose(log, "r");
    std::vector<double> e[3];
    for (std::size_t i = 0; i < n; ++i) {
      const V3 a = euler_zyx(bipose::qmul(bipose::qconj(l.q[i]), r.q[i]));
      for (int k = 0; k < 3; ++k) e[k].push_back(a[k]);
    }
    for (int k = 0; k < 3; ++k) {
      unwrap(e[k]);
      add(std::string("rel_euler_") + ec[k], std::move(e[k]));
    }
  }
  std::string s;
  for (std::size_t c = 0; c < head.size(); ++c) s += (c ? "," : "") + head[c];
  s += "\n";
  char buf[32];
  for (std::size_t i = 0; i < n; ++i) {
    for (std::size_t c = 0; c < cols.size(); ++c) {
      std::snprintf(buf, sizeof buf, "%s%.9g", c ? "," : "", cols[c][i]);
      s += buf;
    }
    s += "\n";
  }
  return s;
}

}  // namespace bipose::cli::exp
