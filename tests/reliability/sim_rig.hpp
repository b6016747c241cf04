// The Simbody plant of sim/ as a plant of the fault rig (fault_rig.hpp), and
// the start of a sweep for an object frame (as port/sim does it).
#pragma once

#include "bipose/sim/plant.hpp"
#include "bipose/sim/sweep_task.hpp"
#include "fault_scenarios.hpp"

namespace bipose_rel {

struct SimPlant {
  bipose::sim::Plant plant;
  explicit SimPlant(const bipose::sim::PlantConfig& c = {}) : plant(c) {}
  ArmMeasurement<double> measure(int a) const {
    const bipose::sim::ArmState s = plant.arm(a == 0 ? bipose::sim::ArmId::left : bipose::sim::ArmId::right);
    ArmMeasurement<double> m;
    m.p = s.p;
    m.q = s.q;
    m.v = s.v;
    m.w = s.w;
    return m;
  }
  void command(const TickOutput<double>& c) {
    bipose::sim::ArmCommand l, r;
    l.acc_lin = c.left.acc_lin;
    l.acc_ang = c.left.acc_ang;
    r.acc_lin = c.right.acc_lin;
    r.acc_ang = c.right.acc_ang;
    plant.set_command(l, r);
  }
  void step() { plant.step(); }
  double time() const { return plant.time(); }
  double grip_error() const { return plant.constraint_error(); }
  /// The nominal sweep's start poses in the object frame (guesses for the start attractors).
  void start_guess(const Pose<double>& object, Pose<double>& l, Pose<double>& r) const {
    const bipose::sim::SweepTask task(plant.config().geometry);
    l = compose(object, task.pose_in_object(0, 0.0));
    r = compose(object, task.pose_in_object(1, 0.0));
  }
  bool place(const Pose<double>& l, const Pose<double>& r) { return plant.place(l, r); }
};

struct SimSession {
  SimPlant plant;
  std::unique_ptr<Session<SimPlant>> s;
  explicit SimSession(const Pose<double>& object = bipose::sim::SweepGeometry{}.nominal_object) {
    Pose<double> l, r;
    plant.start_guess(object, l, r);
    s = std::make_unique<Session<SimPlant>>(plant, object, l, r,
                                            [&](const Pose<double>& a, const Pose<double>& b) { return plant.place(a, b); });
  }
  double max_grip() const {
    double m = 0;
    for (const TickRecord& r : s->rec) m = std::max(m, r.grip_err);
    return m;
  }
};

}  // namespace bipose_rel
