// port/sim: the Simbody plant behind the HAL (bipose/port/hal.hpp). The clock
// is simulated time; the cycle counter is the host's steady clock in
// microseconds with a budget of one control period, so overruns mean "this
// tick's compute was slower than real time". Simbody-free (sim/plant.hpp).
#pragma once

#include <chrono>
#include <cstdint>

#include "bipose/port/hal.hpp"
#include "bipose/sim/plant.hpp"

namespace bipose::port {

class SimHal {
 public:
  using Scalar = double;

  SimHal(sim::Plant& plant, const Pose<double>& object) noexcept : plant_(plant), object_(object) {}

  double now() noexcept { return plant_.time(); }

  bool read_arms(ArmMeasurement<double>& left, ArmMeasurement<double>& right) noexcept {
    try {
      const sim::ArmState l = plant_.arm(sim::ArmId::left), r = plant_.arm(sim::ArmId::right);
      left = ArmMeasurement<double>{l.p, l.q, l.v, l.w};
      right = ArmMeasurement<double>{r.p, r.q, r.v, r.w};
      return true;
    } catch (...) {
      return false;
    }
  }

  bool read_object(Pose<double>& object) noexcept {
    object = object_;
    return true;
  }

  void write_command(const TickOutput<double>& c) noexcept {
    last_ = c;
    sim::ArmCommand l, r;
    l.acc_lin = c.left.acc_lin;
    l.acc_ang = c.left.acc_ang;
    r.acc_lin = c.right.acc_lin;
    r.acc_ang = c.right.acc_ang;
    plant_.set_command(l, r);
  }

  void report_fault(const FaultEvent& e) noexcept {
    ++faults_;
    last_fault_ = e;
  }

  std::uint32_t cycle_counter() noexcept {
    return static_cast<std::uint32_t>(
        std::chrono::duration_cast<std::chrono::microseconds>(std::chrono::steady_clock::now().time_since_epoch())
            .count());
  }
  std::uint32_t cycle_budget() const noexcept {
    return static_cast<std::uint32_t>(plant_.config().tick * 1e6 + 0.5);
  }

  void set_object(const Pose<double>& o) noexcept { object_ = o; }
  const TickOutput<double>& last_command() const noexcept { return last_; }
  std::uint32_t fault_count() const noexcept { return faults_; }
  const FaultEvent& last_fault() const noexcept { return last_fault_; }

 private:
  sim::Plant& plant_;
  Pose<double> object_;
  TickOutput<double> last_;
  std::uint32_t faults_ = 0;
  FaultEvent last_fault_;
};

}  // namespace bipose::port
