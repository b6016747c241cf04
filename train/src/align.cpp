#include "bipose/train/align.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numeric>

#include "bipose/train/csv.hpp"

namespace bipose::train {

const char* align_name(TimeAlign a) {
  switch (a) {
    case TimeAlign::scale: return "scale";
    case TimeAlign::none: return "none";
    case TimeAlign::dtw: return "dtw";
    case TimeAlign::phase: return "phase";
  }
  return "?";
}

namespace {

// r at the recorded times `tr` (clamped to its span), placed at aligned times `ta`.
Resampled sample_at(const PoseRecording& r, const std::vector<double>& ta, const std::vector<double>& tr) {
  Resampled s;
  std::size_t i = 0;
  for (std::size_t k = 0; k < ta.size(); ++k) {
    const double t = std::clamp(tr[k], 0.0, r.t.back());
    if (k > 0 && t < tr[k - 1]) i = 0;  // not monotone (never in practice): search again
    while (i + 2 < r.t.size() && r.t[i + 1] <= t) ++i;
    const double u = std::clamp((t - r.t[i]) / (r.t[i + 1] - r.t[i]), 0.0, 1.0);
    s.t.push_back(ta[k]);
    s.p.push_back(r.p[i] + u * (r.p[i + 1] - r.p[i]));
    s.q.push_back(bipose::slerp(r.q[i], r.q[i + 1], u));
  }
  return s;
}

// The grid k / rate, k = 0..floor(duration * rate).
std::vector<double> grid(double duration, double rate) {
  const long M = static_cast<long>(std::floor(duration * rate + 1e-9));
  std::vector<double> g;
  for (long k = 0; k <= M; ++k) g.push_back(double(k) / rate);
  return g;
}

std::string phase_list(const std::vector<long>& labels) {
  std::string s;
  for (std::size_t i = 0; i < labels.size(); ++i) s += (i ? ", " : "") + std::to_string(labels[i]);
  return s;
}

// Every recording's phases in the target's order, each with a duration.
void check_phases(const PoseRecording& r, const std::vector<long>& labels, const std::string& first) {
  const std::string order = " (" + first + " has phases " + phase_list(labels) +
                            " in that order; every recording needs the same phases in the same order)";
  for (std::size_t k = 0; k < labels.size(); ++k) {
    if (k >= r.phases.size())
      throw InputError(r.end_where + "phase " + std::to_string(labels[k]) + " is missing" + order);
    if (r.phases[k].label != labels[k])
      throw InputError(r.phases[k].where + "phase " + std::to_string(r.phases[k].label) + " where phase " +
                       std::to_string(labels[k]) + " is expected" + order);
  }
  if (r.phases.size() > labels.size())
    throw InputError(r.phases[labels.size()].where + "phase " + std::to_string(r.phases[labels.size()].label) +
                     " after the last phase" + order);
  for (std::size_t k = 0; k < r.phases.size(); ++k) {
    const double end = k + 1 < r.phases.size() ? r.t[r.phases[k + 1].begin] : r.t.back();
    if (!(end > r.t[r.phases[k].begin]))
      throw InputError(r.phases[k].where + "phase " + std::to_string(r.phases[k].label) +
                       " has one row and no duration; a phase needs at least two rows to be scaled");
  }
}

// Phase k of r: [start, end) in recorded time.
double phase_start(const PoseRecording& r, std::size_t k) { return r.t[r.phases[k].begin]; }
double phase_end(const PoseRecording& r, std::size_t k) {
  return k + 1 < r.phases.size() ? r.t[r.phases[k + 1].begin] : r.t.back();
}

}  // namespace

Resampled resample(const PoseRecording& r, double duration, double rate) {
  const std::vector<double> ta = grid(duration, rate);
  const double factor = duration / r.duration();
  std::vector<double> tr;
  for (double t : ta) tr.push_back(t / factor);
  Resampled s = sample_at(r, ta, tr);
  s.factor = factor;
  return s;
}

int dtw_band(int N, int M, const std::string& what, std::size_t max_cells) {
  if (std::size_t(N) * std::size_t(M) <= max_cells) return M;
  const int r = int((max_cells / std::size_t(N) - 1) / 2);
  if (r < (std::max(N, M) + kDtwMinBandFraction - 1) / kDtwMinBandFraction)
    throw InputError(what + ": dynamic time warping of " + std::to_string(N) + " against " + std::to_string(M) +
                     " samples needs a band of at least +-1/" + std::to_string(kDtwMinBandFraction) +
                     " of the length, but only +-" + std::to_string(r) + " samples fit in " +
                     std::to_string(max_cells) +
                     " cells (one byte each); lower --resample, or align with --align scale or --phase-column");
  return r;
}

DtwPath dtw(int N, int M, const std::function<double(int, int)>& dist, const std::string& what,
            std::size_t max_cells) {
  // The slope constraint allows a path only when neither length is more than about twice the other.
  if (N < 1 || M < 1 || N - 1 > 2 * (M - 1) || M - 1 > 2 * (N - 1))
    throw InputError(what + ": " + std::to_string(N) + " against " + std::to_string(M) +
                     " samples: dynamic time warping with slope at most 2 cannot align lengths more than 2 times "
                     "apart; use --align scale or --phase-column");
  const int r = dtw_band(N, M, what, max_cells);
  const int W = std::min(M, 2 * r + 1);  // stored cells per row
  // Row i keeps the columns [lo(i), lo(i) + W) around the diagonal j = i (M-1)/(N-1).
  const auto lo = [&](int i) {
    const long c = N > 1 ? std::lround(double(i) * double(M - 1) / double(N - 1)) : 0;
    return int(std::clamp(c - long(r), 0L, long(M - W)));
  };
  constexpr double inf = std::numeric_limits<double>::infinity();
  // move: 0 diagonal from (i-1,j-1); 1 from (i-1,j-2) through (i,j-1); 2 from (i-2,j-1) through (i-1,j).
  std::vector<std::uint8_t> move(std::size_t(N) * std::size_t(W), 0);
  std::vector<double> g2(std::size_t(M), inf), g1(std::size_t(M), inf), g0(std::size_t(M), inf);
  std::vector<double> d1(std::size_t(M), inf), d0(std::size_t(M), inf);
  for (int i = 0; i < N; ++i) {
    const int j0 = lo(i), j1 = j0 + W;
    std::fill(g0.begin(), g0.end(), inf);
    std::fill(d0.begin(), d0.end(), inf);
    for (int j = j0; j < j1; ++j) d0[std::size_t(j)] = dist(i, j);
    for (int j = j0; j < j1; ++j) {
      const std::size_t J = std::size_t(j);
      double best = inf;
      std::uint8_t m = 0;
      if (i == 0 && j == 0) {
        best = 2.0 * d0[0];
      } else {
        if (i >= 1 && j >= 1 && g1[J - 1] < inf) best = g1[J - 1] + 2.0 * d0[J], m = 0;
        if (i >= 1 && j >= 2 && g1[J - 2] < inf && d0[J - 1] < inf) {
          const double c = g1[J - 2] + 2.0 * d0[J - 1] + d0[J];
          if (c < best) best = c, m = 1;
        }
        if (i >= 2 && j >= 1 && g2[J - 1] < inf && d1[J] < inf) {
          const double c = g2[J - 1] + 2.0 * d1[J] + d0[J];
          if (c < best) best = c, m = 2;
        }
      }
      g0[J] = best;
      move[std::size_t(i) * std::size_t(W) + std::size_t(j - j0)] = m;
    }
    std::swap(g2, g1);
    std::swap(g1, g0);
    std::swap(d1, d0);
  }
  DtwPath path;
  const double total = g1[std::size_t(M - 1)];
  if (!(total < inf))  // only with a band too narrow for the slope; never a made-up path
    throw InputError(what + ": no dynamic time warping path satisfies the slope constraint within the band");
  path.cost = total / double(N + M);
  int i = N - 1, j = M - 1;
  for (;;) {
    path.cells.emplace_back(i, j);
    if (i == 0 && j == 0) break;
    const std::uint8_t m = move[std::size_t(i) * std::size_t(W) + std::size_t(j - lo(i))];
    if (m == 0) {
      --i, --j;
    } else if (m == 1) {
      path.cells.emplace_back(i, j - 1);
      i -= 1, j -= 2;
    } else {
      path.cells.emplace_back(i - 1, j);
      i -= 2, j -= 1;
    }
  }
  std::reverse(path.cells.begin(), path.cells.end());
  return path;
}

std::size_t median_duration_index(const std::vector<const PoseRecording*>& recs) {
  std::vector<std::size_t> order(recs.size());
  std::iota(order.begin(), order.end(), std::size_t(0));
  std::stable_sort(order.begin(), order.end(),
                   [&recs](std::size_t a, std::size_t b) { return recs[a]->duration() < recs[b]->duration(); });
  return order[(order.size() - 1) / 2];
}

AlignTarget align_target(const std::vector<const PoseRecording*>& recs, TimeAlign align, double rate) {
  AlignTarget a;
  a.align = align;
  a.rate = rate;
  const PoseRecording& ref = *recs[median_duration_index(recs)];
  a.reference_file = ref.file;
  a.reference = resample(ref, ref.duration(), rate);
  if (align == TimeAlign::scale) {
    for (const PoseRecording* r : recs) a.duration += r->duration() / double(recs.size());
  } else if (align == TimeAlign::dtw) {
    a.duration = a.reference.t.back();
    // 1 rad of orientation counts as the reference's position spread (RMS
    // distance of its positions from their mean): across the task, both terms
    // then vary on the same scale, and neither the wiping strokes nor the
    // wrist's turns alone decide the path. A recording that does not move
    // weighs 1 rad as 1 m.
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    for (const Eigen::Vector3d& p : a.reference.p) mean += p;
    mean /= double(a.reference.p.size());
    double sq = 0.0;
    for (const Eigen::Vector3d& p : a.reference.p) sq += (p - mean).squaredNorm();
    const double spread = std::sqrt(sq / double(a.reference.p.size()));
    a.metres_per_radian = spread > 0.0 ? spread : 1.0;
  } else if (align == TimeAlign::phase) {
    // The order is the first recording's; every recording (and a held-out one) must follow it.
    const PoseRecording& first = *recs.front();
    a.phase_file = first.file;
    for (const PhaseSegment& s : first.phases) a.phase_labels.push_back(s.label);
    a.phase_means.assign(a.phase_labels.size(), 0.0);
    for (const PoseRecording* r : recs) {
      check_phases(*r, a.phase_labels, first.file);
      for (std::size_t k = 0; k < r->phases.size(); ++k)
        a.phase_means[k] += (phase_end(*r, k) - phase_start(*r, k)) / double(recs.size());
    }
    for (double m : a.phase_means) a.duration += m;
  }
  return a;
}

Resampled align_recording(const PoseRecording& r, const AlignTarget& a) {
  switch (a.align) {
    case TimeAlign::none: return resample(r, r.duration(), a.rate);
    case TimeAlign::scale: return resample(r, a.duration, a.rate);
    case TimeAlign::phase: {
      check_phases(r, a.phase_labels, a.phase_file);
      const std::vector<double> ta = grid(a.duration, a.rate);
      std::vector<double> tr;
      std::size_t k = 0;
      double start = 0.0;  // aligned start of phase k
      for (double t : ta) {
        while (k + 1 < a.phase_means.size() && t >= start + a.phase_means[k]) start += a.phase_means[k++];
        const double own = phase_end(r, k) - phase_start(r, k);
        tr.push_back(phase_start(r, k) + (t - start) * own / a.phase_means[k]);
      }
      Resampled s = sample_at(r, ta, tr);
      s.factor = a.duration / r.duration();
      return s;
    }
    case TimeAlign::dtw: {
      // Scaled onto the reference's duration first: the lengths then match, so
      // the slope bounds the warp relative to the linear one (any duration
      // ratio aligns), and the band, when one is needed, follows the diagonal.
      const Resampled own = resample(r, a.reference.t.back(), a.rate);
      const Resampled& ref = a.reference;
      const double w = a.metres_per_radian;
      const DtwPath path = dtw(
          int(own.t.size()), int(ref.t.size()),
          [&](int i, int j) {
            const double ang = w * bipose::quat_angle(own.q[std::size_t(i)], ref.q[std::size_t(j)]);
            return std::sqrt((own.p[std::size_t(i)] - ref.p[std::size_t(j)]).squaredNorm() + ang * ang);
          },
          r.file + " against " + a.reference_file);
      // Reference sample j <- the mean recorded time of the samples the path matches to it.
      std::vector<double> sum(ref.t.size(), 0.0), count(ref.t.size(), 0.0);
      for (const auto& c : path.cells)
        sum[std::size_t(c.second)] += own.t[std::size_t(c.first)] / own.factor, count[std::size_t(c.second)] += 1.0;
      std::vector<double> tr;
      for (std::size_t j = 0; j < ref.t.size(); ++j) tr.push_back(sum[j] / count[j]);
      Resampled s = sample_at(r, ref.t, tr);
      s.factor = ref.t.back() / r.duration();
      return s;
    }
  }
  return {};
}

}  // namespace bipose::train
