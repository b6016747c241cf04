// Time alignment of single-arm pose recordings (docs/training.md "Pose
// recordings"): resampling onto one grid, and the four alignments of
// `--align`: none, scale (linear onto the mean duration), dtw (dynamic time
// warping to a reference demonstration) and phase (piecewise linear between the
// boundaries of a phase column). Host side; may allocate and throw InputError.
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <functional>
#include <string>
#include <utility>
#include <vector>

#include "bipose/core/quaternion.hpp"

namespace bipose::train {

enum class TimeAlign { scale, none, dtw, phase };
const char* align_name(TimeAlign a);

/// A run of rows with one label of the phase column.
struct PhaseSegment {
  long label = 0;
  std::size_t begin = 0;  // its first row
  std::string where;      // FILE:LINE:COLUMN of that row's label, with ": "
};

/// One recording as read: times from its first row, positions, quaternions
/// [w, x, y, z] made continuous; with a phase column, its runs of labels.
struct PoseRecording {
  std::string file;
  std::vector<double> t;
  std::vector<Eigen::Vector3d> p;
  std::vector<bipose::Quat<double>> q;
  std::vector<PhaseSegment> phases;
  std::string end_where;  // FILE:LINE:COLUMN of the last row's label (where a missing phase is reported)
  double duration() const { return t.back() - t.front(); }
};

/// Samples on an aligned grid k / rate, k = 0.. (positions linear, quaternions slerp).
struct Resampled {
  std::vector<double> t;
  std::vector<Eigen::Vector3d> p;
  std::vector<bipose::Quat<double>> q;
  double factor = 1.0;  // aligned duration / recorded duration
};
/// r's time scaled linearly onto `duration`, sampled at `rate`.
Resampled resample(const PoseRecording& r, double duration, double rate);

/// DTW's memory bound: one byte of path per stored cell of the N x M cost
/// table (the costs themselves are kept three rows at a time). 64 MiB holds the
/// whole table of 160 s against 160 s at the default 50 Hz; longer recordings
/// keep a band around the diagonal (Sakoe-Chiba window) of what fits, down to
/// +-1/kDtwMinBandFraction of the length (about 5.5 min at 50 Hz); beyond,
/// the alignment is refused.
constexpr std::size_t kMaxDtwCells = std::size_t(1) << 26;
constexpr int kDtwMinBandFraction = 8;
/// The band half-width dtw uses for N x M within max_cells (M: the whole
/// table); throws InputError beyond. max_cells is kMaxDtwCells but in tests.
int dtw_band(int N, int M, const std::string& what, std::size_t max_cells = kMaxDtwCells);

/// The optimal path of symmetric DTW with the Sakoe-Chiba slope constraint
/// P = 1 (Sakoe and Chiba 1978): each step is (1,1), or (1,2) / (2,1) through
/// the cell between, so the local slope stays within [1/2, 2] (a recording is
/// never sped up or slowed down more than 2 times, and never stands still or
/// jumps); g(i,j) = min(g(i-1,j-2) + 2d(i,j-1) + d(i,j), g(i-1,j-1) + 2d(i,j),
/// g(i-2,j-1) + 2d(i-1,j) + d(i,j)), g(0,0) = 2d(0,0). `dist(i, j)`: the local
/// distance of sample i of the sequence (N) to sample j of the reference (M).
/// Throws InputError (`what` names the pair) when no path satisfies the slope
/// (lengths more than 2 times apart) or the table does not fit (dtw_band).
struct DtwPath {
  std::vector<std::pair<int, int>> cells;  // (i, j) from (0, 0) to (N-1, M-1)
  double cost = 0.0;                       // g(N-1, M-1) / (N + M): the mean local distance
};
DtwPath dtw(int N, int M, const std::function<double(int, int)>& dist, const std::string& what,
            std::size_t max_cells = kMaxDtwCells);

/// What a set of training recordings is aligned to; the held-out recording of
/// a leave-one-out fold is aligned to its training set's target.
struct AlignTarget {
  TimeAlign align = TimeAlign::scale;
  double rate = 0.0;      // the grid's Hz
  double duration = 0.0;  // aligned duration (scale: the mean; dtw: the reference's; phase: the sum of the phase means)
  std::string reference_file;  // the median-duration recording (dtw's reference; the residual's)
  Resampled reference;         // that recording at its own duration
  double metres_per_radian = 0.0;    // dtw: the weight of an angle against a distance
  std::vector<long> phase_labels;    // phase: the order every recording must follow, the first one's
  std::string phase_file;            // phase: that first recording
  std::vector<double> phase_means;   // phase: the mean duration of each
};
/// Index (in recs) of the recording whose duration is the median (of an even
/// count, the shorter of the two middle ones; ties: the first in file order).
std::size_t median_duration_index(const std::vector<const PoseRecording*>& recs);
AlignTarget align_target(const std::vector<const PoseRecording*>& recs, TimeAlign align, double rate);
/// r aligned to the target on the grid k / target.rate.
Resampled align_recording(const PoseRecording& r, const AlignTarget& target);

}  // namespace bipose::train
