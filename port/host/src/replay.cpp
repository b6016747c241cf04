// Host replay port; see host_replay.hpp.
#include "bipose/port/host_replay.hpp"

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <istream>
#include <memory>
#include <ostream>
#include <sstream>

#include "bipose/core/columns.hpp"
#include "bipose/runtime/reproducer.hpp"
#include "bipose/train/bimanual.hpp"

namespace bipose::port {

bool read_poses_csv(std::istream& is, RecordedPoses& out, std::string& error, const std::string& name) {
  out = RecordedPoses{};
  std::ostringstream text;
  text << is.rdbuf();
  // The trainer's pose reader (train/include/bipose/train/bimanual.hpp): one
  // rule for every pose file, whichever tool reads it.
  try {
    train::Warnings warnings;
    const train::BimanualDemo d = train::parse_bimanual_csv(name, text.str(), warnings);
    out.t.reserve(d.size());
    for (double t : d.t) out.t.push_back(d.t0 + t);
    out.left = d.left;
    out.right = d.right;
    out.object = d.object;
  } catch (const std::exception& e) {
    error = e.what();
    return false;
  }
  return true;
}

bool ReplayHal::read_arms(ArmMeasurement<double>& left, ArmMeasurement<double>& right) noexcept {
  const std::size_t n = rec_.t.size();
  if (n == 0) return false;
  const std::size_t i = idx();
  const std::size_t a = i > 0 ? i - 1 : i, b = i + 1 < n ? i + 1 : i;
  const double dt = rec_.t[b] - rec_.t[a];
  const std::vector<Pose<double>>* src[2] = {&rec_.left, &rec_.right};
  ArmMeasurement<double>* dst[2] = {&left, &right};
  for (int k = 0; k < 2; ++k) {
    const std::vector<Pose<double>>& s = *src[k];
    dst[k]->p = s[i].p;
    dst[k]->q = s[i].q;
    if (dt > 0) {
      dst[k]->v = (s[b].p - s[a].p) / dt;
      dst[k]->w = quat_error<double>(s[b].q, s[a].q) / dt;
    } else {
      dst[k]->v.setZero();
      dst[k]->w.setZero();
    }
  }
  return true;
}

void ReplayHal::write_command(const TickOutput<double>& c) noexcept {
  if (outputs.size() < outputs.capacity()) outputs.push_back(c);  // reserved: never reallocates in the loop
}

std::uint32_t ReplayHal::cycle_counter() noexcept {
  return static_cast<std::uint32_t>(
      std::chrono::duration_cast<std::chrono::microseconds>(std::chrono::steady_clock::now().time_since_epoch())
          .count());
}

ReplayResult replay(const std::uint8_t* model, std::size_t size, const RecordedPoses& rec, ReproductionOrder order) {
  auto rt = std::make_unique<Reproducer<double, 32, 2>>();
  const Status st = rt->load(model, size, order);
  if (st != Status::ok) {
    ReplayResult r;
    r.load_status = st;
    return r;
  }
  return replay_with(*rt, rec);
}

void write_replay_csv(std::ostream& os, const ReplayResult& r) {
  columns::put(os, columns::kAttractor);
  columns::put(os, columns::kAcceleration, 0, true);
  os << ",status\n";
  char buf[48];
  for (size_t i = 0; i < r.outputs.size() && i < r.t.size(); ++i) {
    std::snprintf(buf, sizeof buf, "%.9g", r.t[i]);
    os << buf;
    const ArmOutput<double>* a[2] = {&r.outputs[i].left, &r.outputs[i].right};
    for (const auto* o : a) {
      for (int k = 0; k < 3; ++k) os << ',' << (std::snprintf(buf, sizeof buf, "%.9g", o->attractor_p[k]), buf);
      for (int k = 0; k < 4; ++k) os << ',' << (std::snprintf(buf, sizeof buf, "%.9g", o->attractor_q[k]), buf);
    }
    for (const auto* o : a) {
      for (int k = 0; k < 3; ++k) os << ',' << (std::snprintf(buf, sizeof buf, "%.9g", o->acc_lin[k]), buf);
      for (int k = 0; k < 3; ++k) os << ',' << (std::snprintf(buf, sizeof buf, "%.9g", o->acc_ang[k]), buf);
    }
    os << ',' << status_name(r.outputs[i].status) << '\n';
  }
}

}  // namespace bipose::port
