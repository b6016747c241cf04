// The options `bipose train-poses` and `bipose evaluate` share: how the pose
// recordings read (columns, time), how they are aligned and resampled, the
// task frames built from them, and the EM states and regulariser.
#pragma once

#include <string>

#include "bipose/train/model_io.hpp"
#include "bipose/train/poses.hpp"
#include "bipose/train/tpgmm.hpp"
#include "cli.hpp"

namespace bipose::cli {

inline std::string pose_options_help() {
  const bipose::train::PoseOptions po;
  const bipose::train::EMOptions em;
  return "  --quat-order wxyz|xyzw  where the quaternion's scalar is, for columns q0..q3 / q1..q4 (default: by\n"
         "                        the names qw, qx, qy, qz, which decide; the option must then agree)\n"
         "  --rate HZ             sampling rate of recordings without a time column 't' (default: a 't' column)\n" +
         format("  --resample HZ         the one rate every recording is resampled to (positions linear,\n"
                "                        quaternions slerp), (0, 10000] (default %s)\n", format_number(po.resample).c_str()) +
         "  --align scale|none|dtw time alignment: scale = each duration linearly onto the mean duration,\n"
         "                        none = recorded times, dtw = dynamic time warping of positions and\n"
         "                        orientations onto the median-duration recording (default " +
         std::string(bipose::train::align_name(po.align)) + ")\n"
         "  --phase-column NAME   align piecewise linearly between the phases of the integer column NAME,\n"
         "                        each phase scaled to its mean duration (the same phases, in the same\n"
         "                        order, in every recording)\n" +
         "  --frames-from LIST    task frames, a comma list of start, end (static frames at each\n"
         "                        demonstration's first / last pose) and world (identity) (default start,end)\n" +
         format("  --states K            number of states 1..%d (default %d)\n", bipose::train::kHostKMax, em.K) +
         format("  --reg R               variance added to every covariance, [0, %s] (default %s)\n",
                format_number(bipose::kMaxReg).c_str(), format_number(em.reg).c_str());
}

/// Reads the shared options (throws UsageError).
inline void parse_pose_options(ArgParser& ap, bipose::train::PoseOptions& po, bipose::train::EMOptions& em) {
  std::string v;
  if (ap.option("--quat-order", v)) {
    if (v == "wxyz")
      po.quat_order = bipose::train::QuatOrder::wxyz;
    else if (v == "xyzw")
      po.quat_order = bipose::train::QuatOrder::xyzw;
    else
      throw UsageError("--quat-order must be wxyz (scalar first) or xyzw (scalar last), got '" + v + "'");
  }
  constexpr double kMaxRate = 10000.0;  // Hz; beyond, a typo (a step in ms?) rather than a recording
  if (ap.option("--rate", v)) {
    po.rate = parse_double("--rate", v);
    if (!(po.rate > 0.0 && po.rate <= kMaxRate)) throw_outside("--rate", po.rate, 0.0, kMaxRate, " Hz (above 0)");
  }
  if (ap.option("--resample", v)) {
    po.resample = parse_double("--resample", v);
    if (!(po.resample > 0.0 && po.resample <= kMaxRate))
      throw_outside("--resample", po.resample, 0.0, kMaxRate, " Hz (above 0)");
  }
  std::string align;
  const bool align_given = ap.option("--align", align);
  if (!align_given)
    ;
  else if (align == "scale")
    po.align = bipose::train::TimeAlign::scale;
  else if (align == "none")
    po.align = bipose::train::TimeAlign::none;
  else if (align == "dtw")
    po.align = bipose::train::TimeAlign::dtw;
  else
    throw UsageError("--align must be scale, none or dtw, got '" + align + "'");
  if (ap.option("--phase-column", po.phase_column)) {
    if (po.phase_column.empty()) throw UsageError("--phase-column: empty column name");
    if (align_given)
      throw UsageError("--phase-column aligns piecewise between the phases; it replaces --align " + align +
                       " (drop one)");
    po.align = bipose::train::TimeAlign::phase;
  }
  if (ap.option("--frames-from", v)) {
    po.frame_start = po.frame_end = po.frame_world = false;
    std::size_t start = 0;
    for (;;) {
      const std::size_t c = v.find(',', start);
      const std::string w = v.substr(start, c == std::string::npos ? std::string::npos : c - start);
      bool* f = w == "start" ? &po.frame_start : w == "end" ? &po.frame_end : w == "world" ? &po.frame_world : nullptr;
      if (!f) throw UsageError("--frames-from: '" + w + "' is not start, end or world");
      if (*f) throw UsageError("--frames-from: '" + w + "' twice");
      *f = true;
      if (c == std::string::npos) break;
      start = c + 1;
    }
  }
  if (ap.option("--states", v)) em.K = static_cast<int>(parse_int("--states", v, 1, bipose::train::kHostKMax));
  if (ap.option("--reg", v)) {
    em.reg = parse_double("--reg", v);
    if (!(em.reg >= 0.0 && em.reg <= bipose::kMaxReg))
      throw_outside("--reg", em.reg, 0.0, bipose::kMaxReg, "(the range a model file may carry)");
  }
}

}  // namespace bipose::cli
