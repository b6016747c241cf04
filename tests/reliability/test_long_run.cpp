// The long run (not in CI: hidden tag [.long]):
//   test_reliability_sim "[long]"            10 simulated minutes
//   BIPOSE_LONG_MINUTES=1 test_reliability_sim "[long]" --prop-seed 7
// Repeated 8 s sweeps of the trained K = 10, P = 2 model in the Simbody plant,
// each with a random object (sweep-area) pose and a random perturbation of the
// right end-effector inside the controller's envelope (the paper's: a force
// along -x2 and a torque about x3, via the controller; up to 10 N, 30 N m), plus random injected
// faults (NaN readings, sensor dropouts, overruns, one-tick object glitches,
// frozen readings). Checked: no NaN command ever, no latched fault, the grip
// constraint holds, tracking error bounded. Prints the figures of
// docs/reliability.md and writes a per-sweep CSV to BIPOSE_LONG_CSV if set.
#include <catch2/catch.hpp>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <stdexcept>

#include "property.hpp"
#include "sim_rig.hpp"

using namespace bipose;
using namespace bipose_rel;

namespace {

struct LongStats {
  std::uint64_t sweeps = 0, ticks = 0, ok_ticks = 0, fault_ticks = 0, latched_ticks = 0, nan_commands = 0;
  std::uint64_t injected[6] = {};  // nan, dropout, overrun, object glitch, frozen, perturbation windows
  std::uint64_t bad_inputs = 0;    // ticks whose input was corrupted on purpose
  std::uint64_t loop_faults = 0, runtime_faults = 0, overruns_counted = 0, place_failures = 0, plant_failures = 0;
  double max_grip = 0, max_track = 0, max_track_clean = 0, sim_seconds = 0;
  std::uint64_t by_status[32] = {};
};

}  // namespace

TEST_CASE("long run: 10 simulated minutes of perturbed sweeps with injected faults", "[.long][reliability][sim]") {
  const char* env = std::getenv("BIPOSE_LONG_MINUTES");
  const double minutes = env ? std::atof(env) : 10.0;
  const char* csv_path = std::getenv("BIPOSE_LONG_CSV");
  // BIPOSE_LONG_SWEEP=N: simulate only sweep N (same random draws), to reproduce one.
  const char* only_env = std::getenv("BIPOSE_LONG_SWEEP");
  const std::uint64_t only = only_env ? std::strtoull(only_env, nullptr, 10) : 0;
  std::uint64_t index = 0;
  // BIPOSE_LONG_TRACE=FILE (with BIPOSE_LONG_SWEEP): per-tick tracking error, status, state, grip error.
  const char* trace_path = std::getenv("BIPOSE_LONG_TRACE");
  std::FILE* trace = trace_path && only ? std::fopen(trace_path, "w") : nullptr;
  std::FILE* csv = csv_path ? std::fopen(csv_path, "w") : nullptr;
  if (csv)
    std::fprintf(csv, "sweep,obj_px,obj_py,yaw_deg,pert_t0,pert_t1,pert_fy,pert_tz,faults_injected,fault_ticks,"
                      "max_grip_err,max_track_err,max_track_err_clean\n");
  auto g = bipose_test::rng(9301);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  SimPlant plant;
  const Pose<double> nominal = plant.plant.config().geometry.nominal_object;
  // One session object for its loaded models; the rig is restarted per sweep.
  Pose<double> l0, r0;
  plant.start_guess(nominal, l0, r0);
  Session<SimPlant> s(plant, nominal, l0, r0, [&](const Pose<double>& a, const Pose<double>& b) { return plant.place(a, b); });
  LongStats st;
  const auto w0 = std::chrono::steady_clock::now();
  const int ticks_per_sweep = 8000;
  while (only ? index < only : st.sim_seconds < 60.0 * minutes) {
    ++index;
    // The sweep: object pose inside the demonstrations' spread, a perturbation.
    Pose<double> obj = nominal;
    obj.p += Vec3<double>(0.06 * (u(g) - 0.5), 0.06 * (u(g) - 0.5), 0.0);
    const double yaw = (-5.0 + 20.0 * u(g)) * 3.14159265358979 / 180.0;
    obj.q = qexp<double>(Vec3<double>(0, 0, 0.5 * yaw));
    bipose::sim::Perturbation pert;
    pert.arm = bipose::sim::ArmId::right;
    pert.t0 = 1.5 + 3.5 * u(g);
    pert.t1 = pert.t0 + 0.3 + 1.2 * u(g);
    // The controller's envelope (docs/reliability.md, R8): force up to 10 N,
    // torque up to 30 N m, via the controller (m/s^2, rad/s^2 on the unit
    // mass/inertia: static offsets 10/250 m, 30/250 rad at Kp = Ko = 250).
    // Beyond it, a yaw torque of 35 N m held over 4.5-6.0 s (sweep 49 of the
    // default seed) turns the right hand far enough that the two arms'
    // partner frames hold each other's attractors still; the left attractor
    // then catches up with a 0.15 m jump at 6.73 s (32.5 N m: no jump).
    pert.force = Vec3<double>(0, -10.0 * u(g), 0);
    pert.torque = Vec3<double>(0, 0, 30.0 * u(g));
    // Faults of this sweep: 0..4 events at random ticks.
    struct Event {
      int kind, at, len;
    };
    std::vector<Event> ev;
    const int nev = int(u(g) * 5.0);
    for (int e = 0; e < nev; ++e) {
      const int kind = int(u(g) * 5.0);
      const int len = kind == 0 ? 1 + int(u(g) * 5) : kind == 1 ? 1 + int(u(g) * 20) : kind == 2 ? 1 + int(u(g) * 3)
                                                      : kind == 3 ? 1 : 1 + int(u(g) * 10);
      ev.push_back(Event{kind, 500 + int(u(g) * 7000), len});
    }
    if (only && index != only) continue;
    if (std::getenv("BIPOSE_LONG_NOFAULTS")) ev.clear();
    if (std::getenv("BIPOSE_LONG_NOPERTURB")) pert.force.setZero(), pert.torque.setZero();
    for (const Event& e : ev) ++st.injected[e.kind];
    char desc[512];
    int n = std::snprintf(desc, sizeof desc, "sweep %llu: object (%.4f, %.4f) yaw %.2f deg, perturbation [%.3f, %.3f) s fy %.3f N tz %.3f N m, faults:",
                          static_cast<unsigned long long>(index), obj.p[0], obj.p[1], yaw * 180.0 / 3.14159265358979,
                          pert.t0, pert.t1, pert.force[1], pert.torque[2]);
    const char* kname[] = {"nan", "dropout", "overrun", "object-glitch", "frozen"};
    for (const Event& e : ev)
      if (n > 0 && n < int(sizeof desc)) n += std::snprintf(desc + n, sizeof desc - size_t(n), " %s@%d+%d", kname[e.kind], e.at, e.len);
    s.rig.hal.set_object(obj);
    Pose<double> l, r;
    plant.start_guess(obj, l, r);
    REQUIRE(start_attractors(*s.rig.rt, obj, l, r) == Status::ok);
    if (only) std::printf("%s\n", desc);
    if (!plant.place(l, r)) {
      ++st.place_failures;
      continue;
    }
    plant.plant.set_perturbations({pert});
    ++st.injected[5];
    s.rig.rt->reset();
    s.rig.loop.start();
    double sweep_grip = 0, sweep_track = 0, sweep_clean = 0;
    std::uint64_t sweep_fault_ticks = 0;
    const std::uint64_t nan0 = s.rig.hal.nan_commands;
    Pose<double> glitch_back;
    bool glitched = false;
    int last_fault_tick = -100000;
    s.rec.clear();
    int ticks_done = 0;
    for (int i = 0; i < ticks_per_sweep; ++i, ++ticks_done) {
      if (glitched) {
        s.rig.hal.set_object(glitch_back);
        glitched = false;
      }
      for (const Event& e : ev)
        if (i >= e.at && i < e.at + e.len) {
          ++st.bad_inputs;
          switch (e.kind) {
            case 0:
              s.rig.hal.inject.nan = true;
              s.rig.hal.inject.nan_field = i;
              break;
            case 1: s.rig.hal.inject.dropout = true; break;
            case 2: s.rig.hal.inject.overrun = true; break;
            case 3: {
              glitch_back = s.rig.hal.object();
              Pose<double> o = glitch_back;
              o.p[0] += 0.2;
              s.rig.hal.set_object(o);
              glitched = true;
              break;
            }
            default: s.rig.hal.inject.frozen = true; break;
          }
        }
      TickRecord rec;
      try {
        rec = s.rig.step();
      } catch (const std::exception& e) {
        ++st.plant_failures;
        std::printf("PLANT FAILURE at tick %d of %s\n  %s\n", i, desc, e.what());
        std::fflush(stdout);
        break;
      }
      ++st.ticks;
      if (trace) std::fprintf(trace, "%d,%.6g,%s,%s,%.3g\n", i, rec.track_err, status_name(rec.status), port::loop_state_name(rec.state), rec.grip_err);
      st.by_status[int(rec.status) & 31] += 1;
      if (rec.state == LoopState::faulted) ++st.latched_ticks;
      if (rec.status == Status::ok && rec.state == LoopState::running) {
        ++st.ok_ticks;
      } else {
        ++st.fault_ticks;
        ++sweep_fault_ticks;
        last_fault_tick = i;
      }
      sweep_grip = std::max(sweep_grip, rec.grip_err);
      sweep_track = std::max(sweep_track, rec.track_err);
      // "Clean": no fault within the last 0.5 s and no perturbation acting.
      const double t = plant.time();
      if (i - last_fault_tick > 500 && !(t >= pert.t0 && t < pert.t1 + 0.5)) sweep_clean = std::max(sweep_clean, rec.track_err);
    }
    const bipose::port::LoopStats& ls = s.rig.loop.stats();
    st.runtime_faults += ls.runtime_faults;
    st.overruns_counted += ls.overruns;
    st.loop_faults += ls.runtime_faults + ls.sensor_faults + ls.object_faults;
    st.nan_commands += s.rig.hal.nan_commands - nan0;
    st.max_grip = std::max(st.max_grip, sweep_grip);
    st.max_track = std::max(st.max_track, sweep_track);
    st.max_track_clean = std::max(st.max_track_clean, sweep_clean);
    st.sim_seconds += double(ticks_done) * 1e-3;
    ++st.sweeps;
    if (csv)
      std::fprintf(csv, "%llu,%.4f,%.4f,%.2f,%.3f,%.3f,%.3f,%.3f,%d,%llu,%.3g,%.4g,%.4g\n",
                   static_cast<unsigned long long>(st.sweeps), obj.p[0], obj.p[1], yaw * 180.0 / 3.14159265358979,
                   pert.t0, pert.t1, pert.force[1], pert.torque[2], nev,
                   static_cast<unsigned long long>(sweep_fault_ticks), sweep_grip, sweep_track, sweep_clean);
  }
  if (csv) std::fclose(csv);
  if (trace) std::fclose(trace);
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - w0).count();
  std::printf(
      "long run: %.1f simulated s (%llu sweeps, %llu ticks) in %.1f s wall (%.2fx real time)\n"
      "  perturbation windows %llu; injected faults: NaN bursts %llu, dropouts %llu, overruns %llu, object glitches %llu, "
      "frozen readings %llu; corrupted input ticks %llu\n"
      "  ok ticks %llu, fault ticks %llu (runtime faults %llu, loop fault events %llu, overruns counted %llu), latched "
      "ticks %llu, NaN commands %llu, place failures %llu, plant (integrator) failures %llu\n"
      "  max grip constraint error %.3g m; max tracking error %.4f m (all ticks), %.4f m (clean: no fault in the last "
      "0.5 s, no perturbation)\n  statuses:",
      st.sim_seconds, static_cast<unsigned long long>(st.sweeps), static_cast<unsigned long long>(st.ticks), wall,
      st.sim_seconds / wall, static_cast<unsigned long long>(st.injected[5]),
      static_cast<unsigned long long>(st.injected[0]), static_cast<unsigned long long>(st.injected[1]),
      static_cast<unsigned long long>(st.injected[2]), static_cast<unsigned long long>(st.injected[3]),
      static_cast<unsigned long long>(st.injected[4]), static_cast<unsigned long long>(st.bad_inputs),
      static_cast<unsigned long long>(st.ok_ticks), static_cast<unsigned long long>(st.fault_ticks),
      static_cast<unsigned long long>(st.runtime_faults), static_cast<unsigned long long>(st.loop_faults),
      static_cast<unsigned long long>(st.overruns_counted), static_cast<unsigned long long>(st.latched_ticks),
      static_cast<unsigned long long>(st.nan_commands), static_cast<unsigned long long>(st.place_failures),
      static_cast<unsigned long long>(st.plant_failures),
      st.max_grip, st.max_track, st.max_track_clean);
  for (int k = 0; k < 32; ++k)
    if (st.by_status[k] != 0)
      std::printf(" %s %llu", status_name(static_cast<Status>(k)), static_cast<unsigned long long>(st.by_status[k]));
  std::printf("\n");
  std::fflush(stdout);
  CHECK(st.nan_commands == 0);
  CHECK(st.latched_ticks == 0);
  CHECK(st.place_failures == 0);
  CHECK(st.plant_failures == 0);
  CHECK(st.max_grip < 1e-6);
  CHECK(st.max_track_clean < 0.05);
}
