// The variable-impedance policy's stiffness over a model's trained time range
// (docs/runtime.md "Variable impedance"): what `bipose inspect MODEL
// --gain-profile csv` prints and the Python package's Model.gain_profile
// returns, computed here only.
//
// Header-only: it runs the runtime (ImpedanceReproducer, runtime/start_pose.hpp),
// which bipose_train does not link; its users (the CLI, the Python package) do.
#pragma once

#include <array>
#include <cstdint>
#include <cstdio>
#include <memory>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "bipose/core/columns.hpp"
#include "bipose/runtime/impedance.hpp"
#include "bipose/runtime/start_pose.hpp"
#include "bipose/train/csv.hpp"
#include "bipose/train/model_io.hpp"
#include "bipose/train/relevance.hpp"

namespace bipose::train {

/// One row per profile time: the 12 stiffness eigenvalues [1/s^2] in
/// columns::kStiffness order (l_kp, l_ko, r_kp, r_ko; 3 each) and where the
/// gains came from.
struct GainProfile {
  std::vector<double> t;
  std::vector<std::array<double, 12>> stiffness;
  std::vector<GainSource> source;
};

/// Open loop, product-then-gmr, the policy parameters of `policy` (its period
/// and staging aside; default: the runtime's defaults): each arm at its
/// previous attractor (at its own attractor at t = 0 to start), the object
/// frame at the origin (the eigenvalues do not depend on where the whole scene
/// is: the attractors and their covariances move with it). `name` names the
/// model in errors (std::runtime_error).
inline GainProfile gain_profile(const std::vector<std::uint8_t>& bytes, const std::string& name,
                                const ProfileTimes& times,
                                const ImpedanceConfig<double>& policy = ImpedanceConfig<double>()) {
  const double step = times.step;
  constexpr int kFrames = 2;  // a bimanual model's frames: partner and object
  auto rt = std::make_unique<ImpedanceReproducer<double, kHostKMax, kFrames>>();
  if (rt->load(bytes.data(), bytes.size()) != Status::ok)
    throw std::runtime_error(name + ": the runtime refuses the model (capacities K <= " + std::to_string(kHostKMax) +
                             ", P <= " + std::to_string(kFrames) + ", bimanual)");
  ImpedanceConfig<double> cfg = policy;
  cfg.period = step;
  cfg.staged = false;  // every part at every step: the profile at the steps asked for, not staggered
  if (rt->configure(cfg) != Status::ok)
    throw std::runtime_error(name + ": a gain profile at a step of " + format_g6(step) + " s (trained range [" +
                             format_g6(times.begin) + ", " + format_g6(times.end) +
                             "]): the variable-gain policy refuses that period (at most 1 s, runtime/impedance.hpp)");
  // Each row one tick: a step above the tick's time-jump limit is no fault here.
  if (rt->reproducer().limits().max_time_step < step) rt->reproducer().limits().max_time_step = step;
  // The start: each arm at its own attractor at t = 0 (clamped by the runtime
  // into the trained range when 0 is outside it).
  TickInput<double> in;
  Pose<double> l, r;
  (void)start_attractors(*rt, in.object, l, r, 20);
  in.left.p = l.p;
  in.left.q = l.q;
  in.right.p = r.p;
  in.right.q = r.q;
  TickOutput<double> out;
  rt->set_variable(true);
  GainProfile g;
  g.t = times.t;
  for (std::size_t i = 0; i < times.t.size(); ++i) {
    in.t = times.t[i];
    rt->tick(in, out);
    std::array<double, 12> k{};
    for (int a = 0; a < 2; ++a)
      for (int p = 0; p < 2; ++p)
        for (int j = 0; j < 3; ++j) k[std::size_t(6 * a + 3 * p + j)] = rt->impedance().part[a][p].k[j];
    g.stiffness.push_back(k);
    g.source.push_back(rt->gain_source());
    in.left.p = out.left.attractor_p;
    in.left.q = out.left.attractor_q;
    in.right.p = out.right.attractor_p;
    in.right.q = out.right.attractor_q;
  }
  return g;
}

/// The CSV `bipose inspect --gain-profile csv` prints: t, columns::kStiffness
/// (six significant digits), one row per time.
inline std::string gain_profile_csv(const GainProfile& g) {
  std::ostringstream head;
  head << "t";
  columns::put(head, columns::kStiffness, 0, true);
  std::string s = head.str() + "\n";
  char buf[64];
  const std::vector<std::string> t_text = format_times(g.t);
  for (std::size_t i = 0; i < g.t.size(); ++i) {
    s += t_text[i];
    for (double k : g.stiffness[i]) {
      std::snprintf(buf, sizeof buf, ",%.6g", k);
      s += buf;
    }
    s += std::string(",") + gain_source_name(g.source[i]) + "\n";
  }
  return s;
}

}  // namespace bipose::train
