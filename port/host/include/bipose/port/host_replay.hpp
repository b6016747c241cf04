// port/host: replays a recorded pose CSV (a bimanual demonstration, or a
// `bipose sim` log: its first 22 columns are the same) through the SAME
// control loop as the boards, with a HAL whose clock and measurements come
// from the recording (velocities by central differences, one-sided at the
// ends; angular velocity 2 log(q[n+1] q[n-1]^-1) / (t[n+1] - t[n-1])) and whose
// command output is collected. Host only (heap, iostreams).
#pragma once

#include <cstdint>
#include <iosfwd>
#include <string>
#include <vector>

#include "bipose/port/control_loop.hpp"

namespace bipose::port {

struct RecordedPoses {
  std::vector<double> t;
  std::vector<Pose<double>> left, right, object;
};

/// Reads the demonstration columns (by name; extra columns ignored) with the
/// trainer's rule for pose files (train/include/bipose/train/bimanual.hpp:
/// unit quaternions, uniform sampling, t strictly increasing). Returns false
/// with "NAME:LINE:COLUMN: reason" on bad input.
bool read_poses_csv(std::istream& is, RecordedPoses& out, std::string& error,
                    const std::string& name = "(stream)");

/// HAL over a recording: tick n reads sample n.
class ReplayHal {
 public:
  using Scalar = double;
  explicit ReplayHal(const RecordedPoses& rec) noexcept : rec_(rec) {}

  double now() noexcept { return rec_.t.empty() ? 0.0 : rec_.t[idx()]; }
  bool read_arms(ArmMeasurement<double>& left, ArmMeasurement<double>& right) noexcept;
  bool read_object(Pose<double>& object) noexcept {
    if (rec_.t.empty()) return false;
    object = rec_.object[idx()];
    return true;
  }
  void write_command(const TickOutput<double>& c) noexcept;
  void report_fault(const FaultEvent&) noexcept { ++faults_; }
  std::uint32_t cycle_counter() noexcept;
  std::uint32_t cycle_budget() const noexcept { return budget_us_; }

  /// Moves to the next sample; false at the end.
  bool advance() noexcept {
    if (n_ + 1 >= rec_.t.size()) return false;
    ++n_;
    return true;
  }
  void set_budget_us(std::uint32_t b) noexcept { budget_us_ = b; }
  std::uint32_t faults() const noexcept { return faults_; }
  std::vector<TickOutput<double>> outputs;  // one per tick (reserved by replay())

 private:
  std::size_t idx() const noexcept { return n_ < rec_.t.size() ? n_ : rec_.t.size() - 1; }
  const RecordedPoses& rec_;
  std::size_t n_ = 0;
  std::uint32_t faults_ = 0;
  std::uint32_t budget_us_ = 1000;
};

struct ReplayResult {
  Status load_status = Status::no_model;
  std::vector<double> t;
  std::vector<TickOutput<double>> outputs;
  LoopStats stats;
};

/// Loop over every sample with any runtime (e.g. a Reproducer).
template <class Runtime>
ReplayResult replay_with(Runtime& runtime, const RecordedPoses& rec) {
  ReplayResult res;
  res.load_status = Status::ok;
  ReplayHal hal(rec);
  hal.outputs.reserve(rec.t.size());
  ControlLoop<ReplayHal, Runtime> loop(hal, runtime);
  loop.start();
  if (!rec.t.empty()) {
    do {
      loop.tick();
      res.t.push_back(loop.last_input().t + rec.t.front());
    } while (hal.advance());
  }
  res.outputs = std::move(hal.outputs);
  res.stats = loop.stats();
  return res;
}

/// Loads the model (capacity 32 states, 2 frames) and replays.
ReplayResult replay(const std::uint8_t* model, std::size_t size, const RecordedPoses& rec,
                    ReproductionOrder order = ReproductionOrder::product_then_gmr);

/// t, l_att_p*, l_att_q*, r_att_..., l_acc_x.., l_dw_x.., r_acc.., r_dw.., status
void write_replay_csv(std::ostream& os, const ReplayResult& r);

}  // namespace bipose::port
