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

namespace bipose::port {

bool read_poses_csv(std::istream& is, RecordedPoses& out, std::string& error) {
  const auto& names = columns::kDemo;
  out = RecordedPoses{};
  std::string line;
  if (!std::getline(is, line)) {
    error = "line 1: empty file";
    return false;
  }
  std::vector<std::string> head;
  {
    std::stringstream ss(line);
    std::string c;
    while (std::getline(ss, c, ',')) {
      while (!c.empty() && (c.back() == '\r' || c.back() == ' ')) c.pop_back();
      while (!c.empty() && c.front() == ' ') c.erase(c.begin());
      head.push_back(c);
    }
  }
  int col[columns::kDemoCount];
  for (int k = 0; k < columns::kDemoCount; ++k) {
    col[k] = -1;
    for (size_t i = 0; i < head.size(); ++i)
      if (head[i] == names[k]) col[k] = int(i);
    if (col[k] < 0) {
      error = std::string("line 1: missing column '") + names[k] + "'";
      return false;
    }
  }
  int ln = 1;
  std::vector<double> v;
  while (std::getline(is, line)) {
    ++ln;
    if (line.empty() || line == "\r") continue;
    v.clear();
    std::stringstream ss(line);
    std::string c;
    int ci = 0;
    while (std::getline(ss, c, ',')) {
      ++ci;
      char* end = nullptr;
      const double x = std::strtod(c.c_str(), &end);
      const bool needed = [&] {
        for (int k = 0; k < columns::kDemoCount; ++k)
          if (col[k] == ci - 1) return true;
        return false;
      }();
      if (needed && (c.empty() || (*end != '\0' && *end != '\r'))) {
        error = "line " + std::to_string(ln) + ", column " + std::to_string(ci) + ": not a number '" + c + "'";
        return false;
      }
      v.push_back(x);
    }
    double x[columns::kDemoCount];
    for (int k = 0; k < columns::kDemoCount; ++k) {
      if (col[k] >= int(v.size())) {
        error = "line " + std::to_string(ln) + ": too few columns";
        return false;
      }
      x[k] = v[size_t(col[k])];
    }
    if (!out.t.empty() && !(x[0] > out.t.back())) {
      error = "line " + std::to_string(ln) + ", column " + std::to_string(col[0] + 1) + ": t not increasing";
      return false;
    }
    out.t.push_back(x[0]);
    out.left.push_back(Pose<double>{Vec3<double>(x[1], x[2], x[3]), Quat<double>(x[4], x[5], x[6], x[7])});
    out.right.push_back(Pose<double>{Vec3<double>(x[8], x[9], x[10]), Quat<double>(x[11], x[12], x[13], x[14])});
    out.object.push_back(Pose<double>{Vec3<double>(x[15], x[16], x[17]), Quat<double>(x[18], x[19], x[20], x[21])});
  }
  if (out.t.empty()) {
    error = "line 2: no samples";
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
