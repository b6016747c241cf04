// Demonstration generator; see demos.hpp.
#include "bipose/sim/demos.hpp"

#include "bipose/core/columns.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <ostream>
#include <random>
#include <sstream>
#include <string>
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

// n values evenly spread over [-1, 1], in a seeded order.
std::vector<double> spread(Rng& rng, int n) {
  std::vector<double> v(size_t(n), 0.0);
  for (int k = 0; k < n; ++k) v[size_t(k)] = n > 1 ? 2.0 * double(k) / double(n - 1) - 1.0 : 0.0;
  for (int k = n - 1; k > 0; --k) {  // Fisher-Yates with the portable draw
    const int j = std::min(k, int(rng.uniform() * double(k + 1)));
    std::swap(v[size_t(k)], v[size_t(j)]);
  }
  return v;
}

}  // namespace

std::vector<SweepVariation> demo_variations(const DemoConfig& config) {
  Rng rng(config.seed ^ 0xD3A05ull);
  const int n = config.count;
  const double deg = kPi / 180.0;
  const std::vector<double> length = spread(rng, n), direction = spread(rng, n), lateral = spread(rng, n),
                            forward = spread(rng, n), bow = spread(rng, n), tempo = spread(rng, n);
  std::vector<SweepVariation> out(static_cast<size_t>(n));
  for (size_t k = 0; k < size_t(n); ++k) {
    SweepVariation& v = out[k];
    v.amplitude_scale = 1.0 + config.stroke_length * length[k];
    v.direction = config.stroke_direction * deg * direction[k];
    v.centre = config.stroke_centre * deg * lateral[k];
    v.offset = Vec3<double>(config.placement * forward[k], config.placement * lateral[k], 0.0);
    v.curvature = config.stroke_curvature * deg * bow[k];
    v.time_scale = 1.0 + config.duration_var * tempo[k];
  }
  return out;
}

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

namespace {
// Sample n is taken at real time n * step: the nominal time axis (time
// aligned) runs at `rate` samples per second, real time at rate / scale.
double sample_step(const DemoConfig& config, const SweepVariation& variation) {
  const double scale = config.time_align ? variation.time_scale : 1.0;
  return scale / config.rate;
}
long last_sample(const DemoConfig& config, const SweepVariation& variation) {
  const SweepTask task(config.plant.geometry, variation);
  return std::lround(std::floor(task.duration() / sample_step(config, variation) + 1e-9));
}
}  // namespace

long demo_sample_count(const DemoConfig& config, const SweepVariation& variation) {
  return last_sample(config, variation) + 1;
}

double demo_written_duration(const DemoConfig& config, const SweepVariation& variation) {
  const SweepTask task(config.plant.geometry, variation);
  return config.time_align ? task.duration() / variation.time_scale : task.duration();
}

std::vector<Demo> generate_demos(const DemoConfig& config) {
  const std::vector<Pose<double>> objects = demo_object_frames(config);
  const std::vector<SweepVariation> variations = demo_variations(config);
  Rng rng(config.seed ^ 0x0015EDull);  // sensor noise
  // A separate stream, so the other draws do not depend on stance_yaw_var.
  Rng stance_rng(config.seed ^ 0x57A9CEull);
  std::vector<Demo> demos;
  const double tick = config.plant.tick;
  if (config.rate * tick > 1.0 + 1e-12) throw std::runtime_error("demos: rate above the control rate");
  for (int k = 0; k < config.count; ++k) {
    Demo d;
    d.object = objects[size_t(k)];
    d.variation = variations[size_t(k)];
    const SweepTask task(config.plant.geometry, d.variation);
    // Sample n is taken at real time n * step and written at n / rate (time
    // aligned) or at its real time; between two ticks the measured pose is
    // interpolated (1 ms apart: linear position, normalised linear quaternion).
    const double step = sample_step(config, d.variation);
    const long n_samples = last_sample(config, d.variation);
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
    const long n_ticks = std::lround(std::ceil(task.duration() / tick - 1e-9));
    Quat<double> prev[2] = {plant.arm(ArmId::left).q, plant.arm(ArmId::right).q};
    ArmState last[2] = {plant.arm(ArmId::left), plant.arm(ArmId::right)};
    long next = 0;
    for (long i = 0; i <= n_ticks; ++i) {
      const double t = double(i) * tick;
      const ArmState s[2] = {plant.arm(ArmId::left), plant.arm(ArmId::right)};
      const PoseRef r[2] = {task.reference(0, guided, t), task.reference(1, guided, t)};
      for (int a = 0; a < 2; ++a) d.max_tracking_error = std::max(d.max_tracking_error, (r[a].p - s[a].p).norm());
      while (next <= n_samples && double(next) * step <= t + 1e-9) {
        const double alpha = i == 0 ? 1.0 : std::clamp((double(next) * step - (t - tick)) / tick, 0.0, 1.0);
        DemoSample smp;
        smp.t = config.time_align ? double(next) / config.rate : double(next) * step;
        ++next;
        Pose<double>* dst[2] = {&smp.left, &smp.right};
        for (int a = 0; a < 2; ++a) {
          const Quat<double> q0 = align_hemisphere<double>(last[a].q, s[a].q);
          Pose<double> m{(1 - alpha) * last[a].p + alpha * s[a].p, ((1 - alpha) * q0 + alpha * s[a].q).normalized()};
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
      last[0] = s[0];
      last[1] = s[1];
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
  static const std::string h = [] {
    std::ostringstream os;
    columns::put(os, columns::kDemo);
    return os.str();
  }();
  return h.c_str();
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
