// Bimanual preprocessing (paper section V; docs/conventions.md):
//   1. load_bimanual_csv / load_bimanual_dir: header names, numbers, t strictly
//      increasing and uniformly sampled, quaternion norms (renormalised with a
//      warning within 1e-3 of unit, refused beyond), durations (warning > 20%).
//   2. make_hemisphere_consistent: every measured quaternion stream (left,
//      right, object) made continuous in time, demonstrations aligned to each
//      other, then every sample put in the hemisphere of a reference (the
//      normalised mean), which the model file keeps for the runtime (a stream
//      turning beyond that hemisphere flips sign there, as the runtime's inputs do).
//   3. differentiate / angular_velocity (central differences inside, one-sided
//      at the ends; omega_n = 2 log(e_{n+1} e-bar_{n-1}) / (t_{n+1} - t_{n-1})),
//      optional Savitzky-Golay smoothing of the arm poses (off by default),
//      then the attractors of eqs. (6) and (8) with per-arm gains.
//   4. bimanual_tpdata: task frames {partner, object} (P = 2) or {object}
//      (P = 1) from the measured poses at each step; the frame-local data are
//      A^T (xi - b) (every bimanual A is orthogonal), their quaternion blocks
//      then made sign-continuous per demonstration (make_local_quats_continuous).
// Time is taken relative to the first row of each file.
#pragma once

#include <map>
#include <string>
#include <vector>

#include "bipose/core/attractor.hpp"
#include "bipose/core/frames.hpp"
#include "bipose/core/model_file.hpp"
#include "bipose/train/tpgmm.hpp"

namespace bipose::train {

using Warnings = std::vector<std::string>;

/// The 22 required columns of a demonstration / poses CSV.
const std::vector<std::string>& bimanual_columns();
/// The 15 variable names of the bimanual data vector (t, l_att_px, ...).
const std::vector<std::string>& bimanual_vars();

struct BimanualDemo {
  std::string file;
  std::vector<int> line;  // source line of each row
  std::vector<double> t;  // seconds since the first row
  double t0 = 0.0;        // the first row's t as written (a log's clock)
  std::vector<bipose::Pose<double>> left, right, object;
  double step = 0.0;  // nominal (median) sampling step [s]; 0 with one row
  std::size_t size() const { return t.size(); }
};

// The one rule of every pose file, whichever tool reads it (train, regress, view, score,
// experiments): each quaternion's norm within kQuatNormTol of 1 (renormalised; refused
// beyond), every sampling step within kUniformDtTol of the median step.
constexpr double kQuatNormTol = 1e-3;      // renormalise within, refuse beyond
constexpr double kQuatNormQuiet = 1e-7;    // renormalised without a warning: the rounding of a
                                           // CSV written with 9 significant digits (bipose's own logs)
constexpr double kUniformDtTol = 0.01;     // |dt - median dt| <= 1% of median dt
constexpr double kDurationWarnRatio = 1.2;  // longest / shortest demonstration
// Plausibility (a warning on stderr with the file and a hint, training goes on;
// docs/data-formats.md): what reads one way but is unlikely in metres, seconds
// and w-first quaternions.
constexpr double kPlausibleReach = 10.0;     // m: a position farther from the origin (millimetres?)
constexpr double kPlausibleStepMax = 1.0;    // s: a longer sampling step, below 1 Hz (milliseconds?)
constexpr double kPlausibleStepMin = 1e-4;   // s: a shorter one, above 10 kHz
constexpr double kRateMismatchWarn = 0.05;   // demonstrations whose sampling steps differ by more than 5%

/// Loads one demonstration (or poses) file; `min_rows` rows at least. Warns
/// on implausible units (a position beyond kPlausibleReach, a sampling step
/// outside [kPlausibleStepMin, kPlausibleStepMax], no row whose quaternions
/// have w as their largest component).
/// The fewest rows of a demonstration `bipose train` reads (and `bipose demos` writes).
constexpr int kMinDemoRows = 3;
BimanualDemo load_bimanual_csv(const std::string& path, Warnings& warnings, int min_rows = kMinDemoRows);
/// load_bimanual_csv of `text` as if it were the file `name` (a pose log read
/// from a stream, as the host replay port reads one): the same rule, the same messages.
BimanualDemo parse_bimanual_csv(const std::string& name, const std::string& text, Warnings& warnings,
                                int min_rows = 1);

/// A CSV file by column: numbers, and the word columns (a sim log's status,
/// loop_state, gain_source) as text.
struct ColumnFile {
  std::string file;
  std::vector<std::string> header;
  std::map<std::string, std::vector<double>> num;
  std::map<std::string, std::vector<std::string>> text;
  std::size_t rows = 0;
  bool pose_file = false;  ///< it has the measured poses (the demonstration columns)
};
/// How `view`, `score` and `experiments` read a file (a demonstration, a sim
/// log, a regress output, a gain profile): every column by name (a duplicate
/// is refused), t strictly increasing. A file with any measured-pose column
/// (l_*, r_*, o_* of core/columns.hpp) is a pose file and is read by
/// load_bimanual_csv's rule (`min_rows`): its t and pose columns hold what
/// that read (t from 0, quaternions renormalised). Every other pose block
/// present (the attractors l_att_*, r_att_*) obeys the same quaternion rule.
ColumnFile read_columns(const std::string& path, Warnings& warnings, int min_rows = 1);

/// The paths of the demonstrations in `dir`, sorted by name: the entries
/// whose name ends in ".csv" and does not start with '.' (hidden files are
/// not demonstrations, as for the shell's `*.csv` and `ls`). Refuses
/// (InputError) entries that look like demonstrations but would not be read
/// as one: a name ending in .csv in another case (.CSV), a broken symbolic
/// link, a directory or other non-regular file named *.csv; and a directory
/// with none. Other files are not demonstrations and are left alone.
std::vector<std::string> demonstration_files(const std::string& dir);
/// The one rule for names (demonstration_files): 1 for a demonstration, -1 for
/// a name that looks like one in another case (refused), 0 for anything else.
int demonstration_name(const std::string& filename);
/// load_bimanual_csv of every demonstration_files(dir). Warns when sampling
/// rates differ between demonstrations.
std::vector<BimanualDemo> load_bimanual_dir(const std::string& dir, Warnings& warnings);

/// The runtime's attractor guard as measured on the demonstrations
/// (docs/training.md "Attractor guard"): per arm (0 left, 1 right) the
/// largest speed [m/s] and angular rate [rad/s] the model file stores; 0 = no guard.
struct AttractorGuard {
  double speed[2] = {0.0, 0.0};
  double rate[2] = {0.0, 0.0};
};

/// What preprocessing found that the model header holds: the hemisphere
/// references and (preprocess_bimanual) the attractor guard.
struct HemisphereRefs {
  bipose::Quat<double> left = bipose::quat_identity<double>();
  bipose::Quat<double> right = bipose::quat_identity<double>();
  bipose::Quat<double> object = bipose::quat_identity<double>();
  AttractorGuard guard;
};
HemisphereRefs make_hemisphere_consistent(std::vector<BimanualDemo>& demos);
/// Step 2 for one quaternion stream per demonstration (docs/training.md): each
/// made continuous in time, whole streams aligned to the first, the reference =
/// the normalised mean in its canonical sign, every sample put in its
/// hemisphere (any range of orientations is fine: the frame-local data are
/// made continuous after the frames). Returns the reference.
bipose::Quat<double> consistent_quaternion_streams(std::vector<std::vector<bipose::Quat<double>>>& streams);

/// d/dt of x: central differences inside, one-sided at both ends.
std::vector<bipose::Vec3<double>> differentiate(const std::vector<double>& t, const std::vector<bipose::Vec3<double>>& x);
/// World-frame angular velocity of a hemisphere-consistent quaternion stream.
std::vector<bipose::Vec3<double>> angular_velocity(const std::vector<double>& t,
                                                   const std::vector<bipose::Quat<double>>& q);
/// Savitzky-Golay (least-squares polynomial of `order` over `window` samples,
/// window shifted inside at the ends) applied to each column of `x` (rows = samples).
Eigen::MatrixXd savgol(const Eigen::MatrixXd& x, int window, int order);
/// Smooths the left and right poses of a demo (quaternions renormalised).
void smooth_arm_poses(BimanualDemo& demo, int window, int order);

/// Safety factor of the attractor guard over the demonstrations' fastest motion.
constexpr double kDefaultGuardFactor = 3.0;
/// The largest factor `bipose train --guard-factor` takes: far beyond any
/// useful margin, and a bound the model file can still hold for any real motion.
constexpr double kMaxGuardFactor = 1e6;
/// The quantile of the attractor samples' speeds taken as their robust
/// maximum (the largest 1% are differentiation noise as often as motion).
constexpr double kGuardQuantile = 0.99;
/// The time over which a sample's speed is measured [s]: long enough to
/// average the noise of the attractors' second derivatives, short against a
/// task's motions.
constexpr double kGuardWindow = 0.1;

/// The smallest robust maximum of speed [m/s] and rate [rad/s] the guard takes
/// (a slow hand-guided motion): an arm held still has speeds of rounding size,
/// a bound float arithmetic alone exceeds, and its regression still moves a
/// little (seen through a turning partner frame: 3 cm/s in tests/train/test_any_range.cpp).
constexpr double kGuardMinSpeed = 0.05;
constexpr double kGuardMinRate = 0.5;

/// The guard of attractor samples (xi of attractor_samples, one matrix per
/// demonstration): factor times the kGuardQuantile quantile of each arm's
/// speed |x^_m - x^_n| / (t_m - t_n) and angular rate angle(e^_m, e^_n) /
/// (t_m - t_n), m the first sample kGuardWindow after n; each at least
/// kGuardMinSpeed, kGuardMinRate (times factor).
AttractorGuard attractor_guard(const std::vector<Eigen::MatrixXd>& samples, double factor);

struct BimanualOptions {
  int frames = 2;            // 2: {partner, object}; 1: {object}
  int smooth_window = 0;     // 0: no smoothing
  int smooth_order = 2;
  bipose::ArmGains<double> left = bipose::paper_gains_left<double>();
  bipose::ArmGains<double> right = bipose::paper_gains_right<double>();
  /// The attractor guard: this factor times the robust maximum of the
  /// demonstrated attractors' speed and rate (docs/training.md); 0 = no guard.
  double guard_factor = kDefaultGuardFactor;
};

/// xi (15 x N) of one demonstration: [t, attractor of the left arm, of the right arm].
Eigen::MatrixXd attractor_samples(const BimanualDemo& demo, const BimanualOptions& opt, const HemisphereRefs& refs);
/// Frame-local training data of all demonstrations; with guard, the attractor
/// guard of their samples (attractor_guard, opt.guard_factor) too.
TPData bimanual_tpdata(const std::vector<BimanualDemo>& demos, const BimanualOptions& opt, const HemisphereRefs& refs,
                       AttractorGuard* guard = nullptr);
/// Steps 2-4 (smoothing, hemisphere, attractors, frames) in place on loaded
/// demos; refs gets the references and the attractor guard. `warnings`
/// receives nothing today (orientations of any range are handled).
TPData preprocess_bimanual(std::vector<BimanualDemo>& demos, const BimanualOptions& opt, HemisphereRefs& refs,
                           Warnings& warnings);
/// Model-file header of a bimanual model (schema, frame kinds, references, gains, attractor guard).
bipose::ModelInfo bimanual_info(const BimanualOptions& opt, const HemisphereRefs& refs);

}  // namespace bipose::train
