// Kinesthetic-like demonstrations of the sweeping task (docs/simulation.md).
//
// Each demonstration has its own object (sweep-area) frame: yaws evenly spread
// over `yaw_span_deg` (symmetric about the nominal area, so their mean is the
// nominal yaw) plus a small seeded jitter, positions within +-pos_spread of
// the nominal area. The compliant arms are guided through the sweep of
// sweep_task.hpp in that frame (a teacher's PD + feed-forward on the
// reference, realised by the plant's controller, at 1 kHz), and the MEASURED
// end-effector poses are recorded at `rate` Hz.
//
// The demonstrator's variability changes the sweep itself in the object frame
// (SweepVariation): stroke length, direction, curvature, where it is centred
// and placed, and its duration. Each is spread evenly over its +-range across
// the demonstrations, in a seeded order of its own (a few demonstrations then
// still span the range; a uniform draw of 4 often would not); the lateral
// centre and the lateral placement share one order (a stroke further left is
// done with the hands further left). The grip stays rigid. Time alignment:
// with `time_align` (default) every demonstration is recorded on the nominal
// time axis, its real time divided by its duration scale (the linear time
// normalisation of TP-GMM practice; it is exact here because the tempo changes
// uniformly); without, on its real time. The stance
// (`stance_yaw_var`, off by default) is where the demonstrator stands: the
// whole bimanual sweep turned by a seeded yaw about the vertical through the
// right end-effector's (Cardan's) start point, in the object frame; the broom
// keeps the hands' relative pose, so it varies the poses in the object frame
// and leaves them unchanged in the partner frame. Optional Gaussian
// sensor noise. Deterministic for a seed (mt19937_64 + Box-Muller, no
// implementation-defined distributions).
#pragma once

#include <cstdint>
#include <iosfwd>
#include <string>
#include <vector>

#include "bipose/sim/plant.hpp"

namespace bipose::sim {

struct DemoConfig {
  std::uint64_t seed = 1;
  int count = 4;
  double rate = 100.0;          // recorded samples per second
  double noise = 0.0;           // sensor noise sigma: positions [m]; orientations 5*noise [rad]
  double yaw_span_deg = 30.0;   // spread of the object yaws (first to last)
  double yaw_jitter_deg = 1.0;  // seeded, per demonstration
  double pos_spread = 0.03;     // [m], uniform in x1, x2
  // Human variability, each a +-half range (docs/simulation.md).
  double stroke_length = 0.15;    // swing amplitude, relative
  double stroke_direction = 15.0; // [deg] formation turned about the vertical through the Cardan
  double stroke_centre = 12.0;    // [deg] swing angle the stroke is centred on
  double stroke_curvature = 5.0;  // [deg] bow at full swing
  double placement = 0.03;        // [m] formation offset along the object's x1 and x2
  double duration_var = 0.10;     // duration, relative
  bool time_align = true;         // record on the nominal time axis
  double stance_yaw_var = 0.0;  // sigma of the stance yaw [deg] (own seeded stream)
  double guide_kp = 400.0;      // teacher's guidance gains (position, orientation)
  double guide_kv = 40.0;
  PlantConfig plant;
};

/// The per-demonstration variations the generator uses for config (no simulation).
std::vector<SweepVariation> demo_variations(const DemoConfig& config);

struct DemoSample {
  double t = 0;
  Pose<double> left, right;
};

struct Demo {
  Pose<double> object;
  SweepVariation variation;
  double stance_yaw = 0;            // [rad], see DemoConfig::stance_yaw_var
  std::vector<DemoSample> samples;
  double max_tracking_error = 0;    // reference vs measured, position [m]
  double max_constraint_error = 0;  // grip [m]
};

/// The object frames the generator uses for config (no simulation).
std::vector<Pose<double>> demo_object_frames(const DemoConfig& config);
/// The rows generate_demos records for a demonstration with `variation` (no
/// simulation), and its last time stamp: one sample every 1 / rate seconds of
/// the written time axis, from 0 to the end of the sweep.
long demo_sample_count(const DemoConfig& config, const SweepVariation& variation);
double demo_written_duration(const DemoConfig& config, const SweepVariation& variation);
/// Runs the plant; throws std::runtime_error when a demo's start is out of reach.
std::vector<Demo> generate_demos(const DemoConfig& config);

/// The bimanual demonstration CSV header (docs/data-formats.md), without newline.
const char* demo_csv_header() noexcept;
void write_demo_csv(std::ostream& os, const Demo& demo);

}  // namespace bipose::sim
