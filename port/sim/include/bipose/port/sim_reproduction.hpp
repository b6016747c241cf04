// Closed-loop reproduction in the Simbody plant with the runtime in the loop:
// model file -> Reproducer<double> (or the fixed-point fx::ReproducerQ) ->
// ControlLoop<SimHal> at 1 kHz -> a per-tick log. This is what `bipose sim` runs and what the experiments call.
//
//   bipose::port::SimRunConfig cfg;
//   cfg.object = {p, q};                       // sweep area in W
//   cfg.perturbations = {{sim::ArmId::right, t0, t1, F, T, sim::PerturbMode::controller}};
//   cfg.order = bipose::ReproductionOrder::product_then_gmr;
//   auto res = bipose::port::run_sim_reproduction(bytes.data(), bytes.size(), cfg);
//   std::ofstream f("log.csv"); bipose::port::write_sim_log_csv(f, res);
//
// Start: the arms are placed (IK, chain closed, at rest) at the model's own
// start attractors: starting from the nominal sweep's start pose in the
// object frame, x <- attractor(x) at t = 0 a few times.
#pragma once

#include <array>
#include <cstdint>
#include <iosfwd>
#include <string>
#include <vector>

#include "bipose/port/control_loop.hpp"
#include "bipose/runtime/impedance.hpp"
#include "bipose/sim/plant.hpp"

namespace bipose::port {

/// Capacities of the reproducer used in the simulation.
constexpr int kSimMaxStates = 32;
constexpr int kSimMaxFrames = 2;

struct SimRunConfig {
  Pose<double> object;  // sweep-area frame in W (default: the nominal area)
  std::vector<sim::Perturbation> perturbations;
  ReproductionOrder order = ReproductionOrder::product_then_gmr;
  double duration = 8.0;  // simulated seconds
  int log_every = 1;      // ticks per log row (1 = every tick, 1 kHz)
  int start_iterations = 3;  // evaluations of start_attractors (runtime/start_pose.hpp) from the nominal start
  sim::PlantConfig plant;
  LoopConfig<double> loop;
  bool fixed_point = false;           // the fixed-point runtime (fx::ReproducerQ) in the loop: gmr-then-product, fixed gains
  bool variable_gains = false;        // the gain policy of impedance.hpp instead of the model's gains
  bool record_arm_points = false;     // SimRunResult::arm_points at every logged row (for drawing the arms)
  ImpedanceConfig<double> impedance;  // its parameters (used when variable_gains)
  SimRunConfig() { object = plant.geometry.nominal_object; }
};

struct SimLogRow {
  double t = 0;
  Pose<double> left, right, object;        // measured, W
  Pose<double> att_left, att_right;        // attractors (runtime output)
  Vec3<double> acc_lin[2], acc_ang[2];     // commanded accelerations (after the loop)
  Vec3<double> force = Vec3<double>::Zero(), torque = Vec3<double>::Zero();  // perturbation (sum over arms)
  int pert_arm = -1;                       // -1 none, 0 left, 1 right
  Status status = Status::ok;
  LoopState state = LoopState::running;
  double grip_error = 0;                   // grip constraint error [m]
  Vec3<double> k_pos[2], k_rot[2];         // stiffness eigenvalues (ascending) per arm [1/s^2]
  GainSource gains = GainSource::fixed;
};

struct SimRunResult {
  Status load_status = Status::no_model;
  bool start_reached = false;  // IK reached the start attractors
  std::vector<SimLogRow> rows;
  /// With record_arm_points, per row: sim::Plant::arm_points of the left [0] and right [1] arm.
  std::vector<std::array<std::array<Vec3<double>, sim::kArmPoints>, 2>> arm_points;
  LoopStats stats;
  double sim_seconds = 0, wall_seconds = 0;
  double max_grip_error = 0;
  std::int64_t integrator_steps = 0;
};

/// Why the plant cannot run `config`, or "" when it can: an object frame whose
/// nominal start poses (the sweep's, sim::SweepTask) are beyond an arm's reach
/// (sim::WamArm::reach) from its shoulder, a non-finite object pose, a
/// perturbation outside sim::kMaxPerturbForce / kMaxPerturbTorque or with a
/// non-finite or reversed [t0, t1). One line; `bipose sim` refuses such input
/// before the run.
std::string sim_config_error(const SimRunConfig& config);

/// Never throws for a bad model (load_status says why, rows empty); throws
/// std::invalid_argument when sim_config_error(config) is not "", and
/// std::runtime_error (or Simbody's exceptions) if the plant fails.
SimRunResult run_sim_reproduction(const std::uint8_t* model, std::size_t size, const SimRunConfig& config);

/// Log CSV: the 22 demonstration columns first (a log is a valid
/// demonstration), then attractors, commands, perturbation, status.
const char* sim_log_header() noexcept;
void write_sim_log_csv(std::ostream& os, const SimRunResult& result);

/// Arm points CSV (with record_arm_points): t, then l_pt0_x, l_pt0_y, l_pt0_z .. l_pt8_z,
/// r_pt0_x .. r_pt8_z in W [m] (sim::Plant::arm_points: base, link-frame origins, end-effector).
void write_sim_arm_points_csv(std::ostream& os, const SimRunResult& result);

}  // namespace bipose::port
