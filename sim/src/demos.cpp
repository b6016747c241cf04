// Demonstration generator; see demos.hpp.
#include "bipose/sim/demos.hpp"

#include <cmath>
#include <cstdio>
#include <ostream>
#include <random>
#include <stdexcept>

namespace bipose::sim {

namespace {
constexpr double kPi = 3.14159265358979323846;

// Portable, deterministic draws from mt19937_64 (whose output is standardised).
struct Rng {
  std::mt19937_64 g;
  explicit Rng(std::uint64_t s) : g(s * 0x9E3779B97F4A7C15ull + 0x5EEDull) {}
  double uniform() { return double(g() >> 11) * (1.0 / 9007199254740992.0); }  // [0, 1)
  double symmetric() { return 2.0 * uniform() - 1.0; }                            // [-1, 1)
  double normal() {
    const double u1 = 1.0 - uniform(), u2 = uniform();
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(2 * kPi * u2);
  }
};

Quat<double> yaw_quat(double yaw) { return Quat<double>(std::cos(yaw / 2), 0, 0, std::sin(yaw / 2)); }

ArmCommand guide(const PoseRef& r, const ArmState& s, double kp, double kv) {
  ArmCommand c;
  c.acc_lin = r.a + kp * (r.p - s.p) + kv * (r.v - s.v);
  c.acc_ang = r.dw + kp * quat_error<double>(r.q, s.q) + kv * (r.w - s.w);
  return c;
}

}  // namespace

std::vector<Pose<double>> demo_object_frames(const DemoConfig& config) {
  Rng rng(config.seed);
  std::vector<Pose<double>> out;
  const Pose<double> O = config.plant.geometry.nominal_object;
  for (int k = 0; k < config.count; ++k) {
    const double f = config.count > 1 ? double(k) / double(config.count - 1) - 0.5 : 0.0;
    const double yaw = (config.yaw_span_deg * f + config.yaw_jitter_deg * rng.symmetric()) * kPi / 180.0;
    Pose<double> o;
    o.p = O.p + Vec3<double>(config.pos_spread * rng.symmetric(), config.pos_spread * rng.symmetric(), 0.0);
    o.q = qmul(yaw_quat(yaw), O.q);
    out.push_back(o);
  }
  return out;
}

std::vector<Demo> generate_demos(const DemoConfig& config) {
  const std::vector<Pose<double>> objects = demo_object_frames(config);
  Rng rng(config.seed ^ 0xD3A05ull);
  // A separate stream, so the other draws do not depend on stance_yaw_var.
  Rng stance_rng(config.seed ^ 0x57A9CEull);
  std::vector<Demo> demos;
  const double tick = config.plant.tick;
  const long every = std::lround(1.0 / (config.rate * tick));
  if (every < 1) throw std::runtime_error("demos: rate above the control rate");
  for (int k = 0; k < config.count; ++k) {
    Demo d;
    d.object = objects[size_t(k)];
    d.variation.amplitude_scale = 1.0 + config.amplitude_var * rng.normal();
    d.variation.offset = Vec3<double>(rng.normal(), rng.normal(), rng.normal()) * config.offset_var;
    const SweepTask task(config.plant.geometry, d.variation);
    // The stance: the sweep is performed in `guided` = object * S, S a turn
    // about the object's x3 through the Cardan's start point C; the recorded
    // object frame stays d.object.
    const double stance = config.stance_yaw_var * stance_rng.normal() * kPi / 180.0;
    d.stance_yaw = stance;
    const Vec3<double> C = task.pose_in_object(1, 0.0).p;
    Pose<double> S;
    S.q = yaw_quat(stance);
    S.p = C - qrotate(S.q, C);
    const Pose<double> guided = compose(d.object, S);
    Plant plant(config.plant);
    Vec7 ql, qr;
    if (!task.start_configuration(guided, ql, qr) || !plant.set_configuration(ql, qr))
      throw std::runtime_error("demos: start of demonstration " + std::to_string(k + 1) + " out of reach");
    const long n_ticks = std::lround(task.duration() / tick);
    Quat<double> prev[2] = {plant.arm(ArmId::left).q, plant.arm(ArmId::right).q};
    for (long i = 0; i <= n_ticks; ++i) {
      const double t = double(i) * tick;
      const ArmState s[2] = {plant.arm(ArmId::left), plant.arm(ArmId::right)};
      const PoseRef r[2] = {task.reference(0, guided, t), task.reference(1, guided, t)};
      for (int a = 0; a < 2; ++a) d.max_tracking_error = std::max(d.max_tracking_error, (r[a].p - s[a].p).norm());
      if (i % every == 0) {
        DemoSample smp;
        smp.t = t;
        Pose<double>* dst[2] = {&smp.left, &smp.right};
        for (int a = 0; a < 2; ++a) {
          Pose<double> m{s[a].p, s[a].q};
          if (config.noise > 0) {
            m.p += config.noise * Vec3<double>(rng.normal(), rng.normal(), rng.normal());
            const Vec3<double> rv = 5.0 * config.noise * Vec3<double>(rng.normal(), rng.normal(), rng.normal());
            m.q = qmul(qexp<double>(0.5 * rv), m.q).normalized();
          }
          m.q = align_hemisphere<double>(m.q, prev[a]);
          prev[a] = m.q;
          *dst[a] = m;
        }
        d.samples.push_back(smp);
      }
      if (i == n_ticks) break;
      plant.set_command(guide(r[0], s[0], config.guide_kp, config.guide_kv),
                        guide(r[1], s[1], config.guide_kp, config.guide_kv));
      plant.step();
      d.max_constraint_error = std::max(d.max_constraint_error, plant.constraint_error());
    }
    demos.push_back(std::move(d));
  }
  return demos;
}

const char* demo_csv_header() noexcept {
  return "t,l_px,l_py,l_pz,l_qw,l_qx,l_qy,l_qz,r_px,r_py,r_pz,r_qw,r_qx,r_qy,r_qz,o_px,o_py,o_pz,o_qw,o_qx,o_qy,o_qz";
}

void write_demo_csv(std::ostream& os, const Demo& demo) {
  os << demo_csv_header() << '\n';
  char buf[64];
  // Quaternions with all 17 digits: their norms stay within 1e-15 of 1.
  auto put = [&](double v, const char* fmt, bool last = false) {
    std::snprintf(buf, sizeof buf, fmt, v);
    os << buf << (last ? '\n' : ',');
  };
  for (const DemoSample& s : demo.samples) {
    put(s.t, "%.9g");
    for (const Pose<double>* p : {&s.left, &s.right, &demo.object}) {
      for (int i = 0; i < 3; ++i) put(p->p[i], "%.12g");
      for (int i = 0; i < 4; ++i) put(p->q[i], "%.17g", p == &demo.object && i == 3);
    }
  }
}

}  // namespace bipose::sim
