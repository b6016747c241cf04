// The measurements of `bipose experiments` and `bipose score` on the CSV files
// the tools write (demonstrations, sim logs): poses in a task frame, the
// demonstrations' spread, tracking, perturbation, extrapolation, variable
// impedance and fixed-point agreement. Definitions: docs/results.md and the
// comments below; the one implementation (plots only draw what this writes).
#pragma once

#include <map>
#include <string>
#include <vector>

#include "bipose/core/quaternion.hpp"
#include "bipose/train/bimanual.hpp"
#include "json.hpp"

namespace bipose::cli::exp {

using V3 = bipose::Vec3<double>;
using Q = bipose::Quat<double>;

/// A CSV file by column (numbers, and word columns as text), read by the one
/// reader of every tool, bipose::train::read_columns: a pose file (a
/// demonstration, a sim log) by the rule `bipose train` applies (t from 0,
/// uniform sampling, unit quaternions; train/include/bipose/train/bimanual.hpp).
struct Log : bipose::train::ColumnFile {
  bool has(const std::string& name) const { return num.count(name) != 0; }
  /// The numeric column `name`; throws "FILE: missing column 'name'".
  const std::vector<double>& col(const std::string& name) const;
  const std::vector<double>& t() const { return col("t"); }
};
/// `warnings` (renormalised quaternions, implausible units) are dropped when null;
/// `min_rows` as load_bimanual_csv's (3 for a demonstration, as `bipose train`).
Log load_log(const std::string& path, bipose::train::Warnings* warnings = nullptr, int min_rows = 1);

/// A pose over time: positions and unit quaternions [w, x, y, z].
struct PoseSeries {
  std::vector<V3> p;
  std::vector<Q> q;
};
/// The pose whose columns start with prefix ("l", "r", "o", "l_att", "r_att";
/// fields as the demonstration columns, core/columns.hpp).
PoseSeries pose(const Log& log, const std::string& prefix);
/// The object (task area) pose of row 0.
void object_pose(const Log& log, V3& p, Q& q);

/// (alpha, beta, gamma): rotations about x3, x2, x1 (the paper's Fig. 5).
V3 euler_zyx(const Q& q);

// Thresholds of the nominal goals (docs/results.md): a reproduction stays
// within these of the demonstrations' mean in its object frame.
constexpr double kNominalPosRmseMaxM = 0.01;
constexpr double kNominalAngMaxDeg = 2.0;
// Where the demonstrations coincide (the start and end marks) their +-2 sigma
// envelope has no width; it is at least this wide.
constexpr double kEnvelopeFloorM = 0.01;
constexpr double kEnvelopeFloorDeg = 2.0;

/// How much of the task a log covers, in every metric object computed from a
/// log over a time axis (spread, extrapolation, perturbation, agreement):
/// "coverage", the fraction of the task's time span [first, last sample] the
/// log spans, and "covers_task", whether the log starts and ends within one
/// sampling step of the task (the coarser of the two files' steps, each within
/// kUniformDtTol): a log sampled no more densely cannot end closer. A goal is
/// met only on a log that covers the task (report.cpp, cmd_score.cpp).
void put_coverage(Json& res, const std::vector<double>& log_t, const std::vector<double>& task_t);
/// The "covers_task" of a metric object (false when absent).
bool covers_task(const Json& metrics);

/// Tracking of one demonstration over its duration, in its object frame:
/// {left,right}_pos_rmse_m, {left,right}_ang_err_deg.
Json nominal_metrics(const Log& log, const Log& demo);
/// The reproduction in the object frame (op, oq) against the spread of
/// `demos`: share of time inside the +-2 sigma envelope (every position
/// coordinate and the angle to the mean orientation), RMS distance and angle
/// to their mean, and the demonstrations' own RMS distance to it.
Json spread_metrics(const Log& log, const V3& op, const Q& oq, const std::vector<Log>& demos);

/// The demonstrations in their own object frames on their common time axis:
/// positions [demo][i], quaternions (one hemisphere), their mean and standard
/// deviation per coordinate, mean orientation and RMS angle to it.
struct DemoSpread {
  std::vector<double> t;
  std::vector<std::vector<V3>> P;
  std::vector<std::vector<Q>> Qs;
  std::vector<V3> mu_p, sd_p;
  std::vector<Q> mu_q;
  std::vector<double> sd_a;
};
DemoSpread demos_in_object(const std::vector<Log>& demos, const std::string& arm);

/// Perturbation: the left attractor's shift over the right hand's (at the
/// right hand's largest displacement inside the force window) and the largest
/// drift of the relative orientation from demonstration `ref`'s.
Json perturbation_metrics(const Log& unperturbed, const Log& perturbed, const Log& ref, double t0, double t1);

/// Extrapolation into the area (opx, oqx): each hand's yaw in the world
/// relative to the demonstrations' mean orientation placed in the nominal
/// area oq0 (the area's turn), and the RMS angle in the new area's frame.
Json extrapolation_metrics(const Log& log, const std::vector<Log>& demos, const Q& oq0, const V3& opx, const Q& oqx);

/// Worst tick-by-tick distance of two runs of one scene: attractors and
/// end-effector poses, both arms.
Json agreement_metrics(const Log& a, const Log& b);

/// Mean of the three stiffness eigenvalues of `arm` ("l", "r"), part "kp"/"ko".
std::vector<double> mean_stiffness(const Log& log, const std::string& arm, const std::string& part = "kp");
/// The right hand's RMS distance to the demonstrations' mean over time (object frame).
std::vector<double> right_spread(const DemoSpread& right);

/// The world positions and unit vectors of a log for plotting (plot/*.csv):
/// per pose prefix the pose in the object frame (op, oq) with its quaternion
/// on the hemisphere of ref_q, its rotation matrix, its Euler angles in the
/// world and in the object frame (unwrapped, on the 2 pi branch nearest to
/// euler_ref at t = 0), the object frame's rotation (o_R*, when the log has
/// it), and the relative orientation of the hands.
struct ViewRefs {
  Q ref_q[2];                  ///< hemisphere reference per arm (left, right)
  V3 euler_w[2], euler_o[2];   ///< branch references per arm
  bool have_euler = false;
};
std::string plot_view_csv(const Log& log, const V3& op, const Q& oq, const ViewRefs& refs);
/// The references of the first demonstration (for every other view).
ViewRefs view_refs(const Log& demo0);

}  // namespace bipose::cli::exp
