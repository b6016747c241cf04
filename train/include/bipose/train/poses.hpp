// Single-arm pose recordings as they are recorded (docs/real-data.md,
// docs/data-formats.md "Pose recordings"): a folder of CSV files with columns
// found by name (t, px, py, pz and a unit quaternion, scalar first or last, or
// a rotation matrix r11..r33; optionally an integer phase column),
// each at its own sampling step or with jitter, trained as a generic pose model
// [t, px, py, pz, qw, qx, qy, qz] whose task frames are built here from each
// demonstration's first and/or last pose. Every refusal names FILE:LINE:COLUMN.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "bipose/core/model_file.hpp"
#include "bipose/core/order.hpp"
#include "bipose/core/quaternion.hpp"
#include "bipose/train/align.hpp"
#include "bipose/train/generic.hpp"
#include "bipose/train/tpgmm.hpp"

namespace bipose::train {

/// Where the quaternion's scalar is: by the column names qw, qx, qy, qz, or,
/// for columns q0..q3 (or q1..q4) that do not say, by --quat-order.
enum class QuatOrder { by_names, wxyz, xyzw };
/// The common grid every recording is resampled to, in Hz: well above the
/// bandwidth of hand-guided motion and at or below the rate of robot logs, so
/// no shape is lost and EM sees a few hundred samples per demonstration.
constexpr double kDefaultPoseRate = 50.0;

struct PoseOptions {
  QuatOrder quat_order = QuatOrder::by_names;
  double rate = 0.0;                 // Hz of files without a time column (0: a 't' column is needed)
  double resample = kDefaultPoseRate;  // Hz of the common grid
  TimeAlign align = TimeAlign::dtw;  // phase when phase_column is given (docs/training.md: why dtw)
  std::string phase_column;            // integer phase labels (empty: none)
  bool frame_start = true, frame_end = true;  // static frames at the first / last pose
  bool frame_world = false;                   // the identity frame (no task frame)
};

/// How far a rotation matrix read from r11..r33 may be from one: max |R^T R - I|
/// and |det R - 1|. The quaternion rule's tolerance (kQuatNormTol): a matrix
/// within it gives a quaternion as close to unit as an accepted quaternion.
constexpr double kRotationTol = kQuatNormTol;

PoseRecording load_pose_csv(const std::string& path, const PoseOptions& opt);
/// load_pose_csv of every demonstration_files(dir).
std::vector<PoseRecording> load_pose_dir(const std::string& dir, const PoseOptions& opt);

/// The static frames of a recording (opt's frames, in the order world, start, end):
/// A = blkdiag(1, R(q), E(q)), b = [0, p, 0]; built here, so every sign is consistent.
std::vector<TaskFrame> pose_frames(const PoseRecording& r, const PoseOptions& opt);
int pose_frame_count(const PoseOptions& opt);

/// What the alignment did (printed in the training summary).
struct AlignmentReport {
  TimeAlign align = TimeAlign::scale;
  double rate = 0.0, duration = 0.0;          // grid rate; aligned duration (none: the longest)
  double min_duration = 0.0, max_duration = 0.0;
  double min_step = 0.0, max_step = 0.0;      // recorded mean steps
  double min_factor = 1.0, max_factor = 1.0;  // aligned / recorded duration
  std::string reference;                      // the median-duration recording
  double metres_per_radian = 0.0;             // dtw
  std::size_t phases = 0;                     // phase
  // Residual: RMS distance (m) of the aligned positions to the reference's, and
  // RMS angle (degrees) of the orientations to its, sample by sample over the
  // common span, of every recording but the reference (the same measure for
  // every alignment, so they compare).
  double residual_pos = 0.0, residual_deg = 0.0;
  std::string text() const;
};

/// The generic training data of `recs` (their order = demo ids 0..), aligned to
/// `target` (align_target(recs) when null), with signs made consistent.
GenericData pose_generic_data(const std::vector<const PoseRecording*>& recs, const PoseOptions& opt,
                              const AlignTarget* target = nullptr, AlignmentReport* report = nullptr);

/// Leave-one-out over the recordings: for each one, a model trained on the
/// others (same options) reproduces it on that training set's time axis with
/// its own frames, in both orders; RMSE of position (m) and orientation
/// (degrees). The held-out recording's times: `aligned` to the training set's
/// target as a training recording would be (the model, given the timing; dtw
/// and phase use the held-out poses or labels for it), or `linear`, scaled onto
/// the aligned duration (only its duration is used: what a reproduction
/// running over that duration meets).
enum class HeldOutTiming { aligned, linear };
/// Columns of a held-out demonstration's reproductions (LooRow::table, written by
/// `bipose evaluate --reproductions DIR`, docs/real-data.md): t on the training
/// set's time axis, the held-out demonstration there (demo_), and the model's
/// reproduction of it in each order (pg_: product-then-gmr, gp_: gmr-then-product),
/// each quaternion in the demonstration's hemisphere; the RMSEs are of these columns.
constexpr int kLooColumnCount = 22;
constexpr const char* kLooColumns[kLooColumnCount] = {
    "t",     "demo_px", "demo_py", "demo_pz", "demo_qw", "demo_qx", "demo_qy", "demo_qz",
    "pg_px", "pg_py",   "pg_pz",   "pg_qw",   "pg_qx",   "pg_qy",   "pg_qz",   "gp_px",
    "gp_py", "gp_pz",   "gp_qw",   "gp_qx",   "gp_qy",   "gp_qz"};
struct LooRow {
  std::string file;
  int samples = 0;
  double pos_rmse[2] = {0, 0};  // [product_then_gmr, gmr_then_product]
  double ori_rmse_deg[2] = {0, 0};
  Eigen::MatrixXd table;  // samples x kLooColumnCount
};
/// A row's table as CSV: the kLooColumns header, then every value exactly (format_double).
std::string loo_csv(const LooRow& row);
struct LooResult {
  std::vector<LooRow> rows;
  double mean_pos[2] = {0, 0}, mean_ori[2] = {0, 0};  // means over the held-out demonstrations
};
LooResult evaluate_loo(const std::vector<PoseRecording>& recs, const PoseOptions& opt, const EMOptions& em,
                       HeldOutTiming timing = HeldOutTiming::aligned);

}  // namespace bipose::train
