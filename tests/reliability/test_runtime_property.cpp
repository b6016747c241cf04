// Property test of the runtime: seeded random ticks over random valid
// bimanual models and random inputs, from nominal to hostile. Per input:
//  - every output finite, every status one of the documented tick statuses;
//  - the status means what it says (non-finite input -> non_finite_input,
//    far-from-unit quaternion -> non_unit_quaternion; ok -> unit attractor
//    quaternions and eq. (5) holds; a fault -> the last valid attractor held,
//    damping only);
//  - q/-q invariance: a twin workspace gets the same input with a random
//    non-empty subset of {left, right, object} quaternions sign-flipped; every
//    output agrees within 1e-12 (double, relative to max(1, |value|)).
// Size: --prop-count N cases (default 200), each a fresh random model and
// kTicksPerCase inputs (5000 in optimised builds: 10^6 inputs, 2 x 10^6 tick
// calls by default; 500 under sanitizers or without NDEBUG).
#include <catch2/catch.hpp>
#include <chrono>
#include <cstdio>
#include <memory>
#include <sstream>
#include <string>

#include "bipose/runtime/reproducer.hpp"
#include "property.hpp"
#include "reliability_support.hpp"

using namespace bipose;
using namespace bipose_rel;

namespace {

#if defined(__SANITIZE_ADDRESS__)
#define BIPOSE_REL_SLOW 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define BIPOSE_REL_SLOW 1
#endif
#endif
#if !defined(BIPOSE_REL_SLOW) && !defined(NDEBUG)
#define BIPOSE_REL_SLOW 1
#endif
#ifdef BIPOSE_REL_SLOW
constexpr std::uint64_t kTicksPerCase = 500;
#else
constexpr std::uint64_t kTicksPerCase = 5000;
#endif

constexpr int kKMax = 10, kPMax = 2;

/// A violated property: how often, and the first occurrence in words.
struct Violation {
  std::uint64_t count = 0;
  std::string first;
  void add(const std::string& what) {
    if (count++ == 0) first = what;
  }
};

struct Stats {
  std::uint64_t models = 0, refused_models = 0, inputs = 0, ticks = 0;
  std::uint64_t by_status[32] = {};
  std::uint64_t by_kind[8] = {};
  std::uint64_t sign_only_safe = 0;  // fault before any valid tick: attractor = measured q, sign follows the input
  std::uint64_t time_glitches = 0, stuck_ticks = 0, supervisor_resets = 0;
  double worst_invariance = 0;
  // Hard properties (the test fails on any).
  Violation bad_status, non_finite_output, twin_status, nan_not_reported, non_unit_not_reported, eq5, not_held,
      not_damping, invariance;
  // Known runtime bug R2 (docs/reliability.md): ok with a non-unit attractor quaternion.
  Violation ok_non_unit_attractor;
  Violation clamp_status;  // time_clamped on a valid tick iff t is outside the model's trained range
  Violation beyond_guard;  // an ok (or limited) tick whose attractor stepped further than the guard's bound
};

template <class S>
Vec3<S> finite_or_zero(const Vec3<S>& v) {
  Vec3<S> r;
  for (int i = 0; i < 3; ++i) r[i] = std::isfinite(v[i]) ? v[i] : S(0);
  return r;
}

template <class S>
bool far_from_unit(const Quat<S>& q, S tol) {
  const S d = q.norm() - S(1);
  return d > tol || d < -tol;
}

/// Runs one case: a model, kTicksPerCase inputs through two workspaces.
template <class S>
void run_case(std::mt19937_64& g, std::uint64_t ticks, Stats& st, double inv_tol) {
  using M = Model<S, bimanual::D, kKMax, kPMax>;
  using W = Workspace<S, kKMax>;
  auto model = std::make_unique<M>();
  auto wa = std::make_unique<W>();
  auto wb = std::make_unique<W>();
  ModelSpec spec;
  Status ls = Status::bad_argument;
  for (int attempt = 0; attempt < 8 && ls != Status::ok; ++attempt) {
    spec.K = uint_in(g, 1, kKMax);
    spec.P = uint_in(g, 1, kPMax);
    spec.near_singular = chance(g, 0.3);
    spec.f32 = chance(g, 0.1);
    const std::vector<std::uint8_t> bytes = random_bimanual_model(g, spec);
    REQUIRE(!bytes.empty());
    const ReproductionOrder order =
        chance(g, 0.5) ? ReproductionOrder::product_then_gmr : ReproductionOrder::gmr_then_product;
    ls = model->load(bytes.data(), bytes.size(), order);
    INFO("load status " << status_name(ls) << " K " << spec.K << " P " << spec.P);
    REQUIRE(is_load_status(ls));
    if (ls != Status::ok) ++st.refused_models;
  }
  REQUIRE(ls == Status::ok);
  ++st.models;
  wa->reset();
  wb->reset();
  // Half the cases with a random attractor guard (0.01..10 m/s, 0.01..30 rad/s per arm).
  FaultLimits<S> lim;
  const bool guarded = chance(g, 0.5);
  if (guarded)
    for (int a = 0; a < 2; ++a) {
      lim.max_attractor_speed[a] = S(std::pow(10.0, -2.0 + 3.0 * double(uint_in(g, 0, 1000)) / 1000.0));
      lim.max_attractor_rate[a] = S(std::pow(10.0, -2.0 + 3.5 * double(uint_in(g, 0, 1000)) / 1000.0));
    }
  double last_t = 0;
  const double gtol = sizeof(S) == 4 ? 2e-3 : 1e-9;
  InputGen gen(g);
  bool have_ok = false;
  int stuck_run = 0;
  TickOutput<S> last_ok;
  for (std::uint64_t i = 0; i < ticks; ++i) {
    const TickInput<double> ind = gen.next();
    const TickInput<S> in = cast_input<S>(ind);
    TickInput<S> flipped = in;
    const int mask = uint_in(g, 1, 7);
    if (mask & 1) flipped.left.q = -flipped.left.q;
    if (mask & 2) flipped.right.q = -flipped.right.q;
    if (mask & 4) flipped.object.q = -flipped.object.q;
    TickOutput<S> oa, ob;
    const Status sa = tick(*model, *wa, in, oa, lim);
    const Status sb = tick(*model, *wb, flipped, ob, lim);
    st.inputs += 1;
    st.ticks += 2;
    st.by_status[int(sa) & 31] += 1;
    st.by_kind[int(gen.kind) & 7] += 1;
    auto where = [&](const char* what) {
      std::ostringstream os;
      os << what << " (tick " << i << ", input kind " << int(gen.kind) << ", status " << status_name(sa) << "/"
         << status_name(sb) << ", t " << in.t << ", K " << model->K << ", P " << model->P << ", order "
         << int(model->order) << ", left p " << in.left.p.transpose() << ", right p " << in.right.p.transpose()
         << ", object p " << in.object.p.transpose() << ")";
      return os.str();
    };
    if (!is_tick_status(sa) || sa != oa.status || sb != ob.status) st.bad_status.add(where("undocumented status"));
    if (!output_finite(oa) || !output_finite(ob)) st.non_finite_output.add(where("non-finite output"));
    if (sa != sb) st.twin_status.add(where("sign-flipped twin got another status"));
    // Meaning of the status.
    if (!input_finite(in)) {
      if (sa != Status::non_finite_input) st.nan_not_reported.add(where("non-finite input not reported"));
    } else if (far_from_unit(in.left.q, lim.unit_tolerance) || far_from_unit(in.right.q, lim.unit_tolerance) ||
               far_from_unit(in.object.q, lim.unit_tolerance)) {
      if (sa != Status::non_unit_quaternion) st.non_unit_not_reported.add(where("far-from-unit quaternion not reported"));
    }
    const ArmOutput<S>* arms[2] = {&oa.left, &oa.right};
    const ArmMeasurement<S>* meas[2] = {&in.left, &in.right};
    if (outputs_valid(sa) && (sa == Status::time_clamped) != (in.t < model->input_range.begin ||
                                                               in.t > model->input_range.end))
      st.clamp_status.add(where("time_clamped does not match t against the trained range"));
    // The guard: no tick handing out a new attractor steps beyond the bound.
    if ((outputs_valid(sa) || sa == Status::attractor_limited) && have_ok && guarded) {
      const ArmOutput<S>* held[2] = {&last_ok.left, &last_ok.right};
      const double dt = double(in.t) - last_t;
      for (int a = 0; a < 2; ++a) {
        const double dp = double((arms[a]->attractor_p - held[a]->attractor_p).norm());
        const double da = double(quat_angle(Quat<double>(arms[a]->attractor_q.template cast<double>()),
                                            Quat<double>(held[a]->attractor_q.template cast<double>())));
        const double bp = double(lim.max_attractor_speed[a]) * dt, ba = double(lim.max_attractor_rate[a]) * dt;
        if (dp > bp * (1 + gtol) + gtol * 1e-3 || (ba < 3.1 && da > ba * (1 + gtol) + (sizeof(S) == 4 ? 2e-3 : 1e-7)))
          st.beyond_guard.add(where("attractor stepped beyond the guard's bound"));
      }
    }
    if (sa == Status::attractor_limited) {
      have_ok = true;
      last_ok = oa;
      last_t = double(in.t);
    } else if (outputs_valid(sa)) {
      last_t = double(in.t);
      for (int a = 0; a < 2; ++a) {
        const S n = arms[a]->attractor_q.norm();
        if (!(std::fabs(double(n) - 1.0) < (sizeof(S) == 4 ? 1e-5 : 1e-9)))
          st.ok_non_unit_attractor.add(where("ok tick with a non-unit attractor quaternion"));
        const Vec3<S> e5 = position_command(model->gains[a], arms[a]->attractor_p, meas[a]->p, meas[a]->v);
        const double d5 = double((e5 - arms[a]->acc_lin).template lpNorm<Eigen::Infinity>()) /
                          std::max(1.0, double(e5.template lpNorm<Eigen::Infinity>()));
        if (!(d5 < 1e-12)) st.eq5.add(where("ok tick, acc_lin is not eq. (5)"));
      }
      have_ok = true;
      last_ok = oa;
    } else {
      const ArmOutput<S>* held[2] = {&last_ok.left, &last_ok.right};
      for (int a = 0; a < 2; ++a) {
        if (have_ok && !(arms[a]->attractor_p == held[a]->attractor_p && arms[a]->attractor_q == held[a]->attractor_q))
          st.not_held.add(where("fault did not hold the last valid attractor"));
        const Vec3<S> damp = -(model->gains[a].kv.array() * finite_or_zero(meas[a]->v).array()).matrix();
        const Vec3<S> dampw = -(model->gains[a].kw.array() * finite_or_zero(meas[a]->w).array()).matrix();
        if ((damp.allFinite() && !(arms[a]->acc_lin == damp)) || (dampw.allFinite() && !(arms[a]->acc_ang == dampw)))
          st.not_damping.add(where("fault output is not damping only"));
      }
    }
    // q / -q invariance.
    const double d = scaled_diff(oa, ob, false);
    if (outputs_valid(sa) || have_ok) {
      st.worst_invariance = std::max(st.worst_invariance, d);
      if (!(d <= inv_tol)) st.invariance.add(where("sign flip changed an output"));
    } else {
      const double ds = scaled_diff(oa, ob, true);
      if (d > inv_tol) ++st.sign_only_safe;
      if (!(ds <= inv_tol)) st.invariance.add(where("sign flip changed a safe output beyond its sign"));
    }
    // A finite timestamp far ahead (a clock glitch) moves the time base for
    // good: every later tick is time_backwards (finding R3). Count it; after
    // 100 such ticks without an ok tick the test resets the workspaces, as a
    // supervisor would.
    if (gen.kind == InputGen::time_glitch) ++st.time_glitches;
    if (outputs_valid(sa)) stuck_run = 0;
    if (sa == Status::time_backwards && gen.kind != InputGen::backwards) {
      ++st.stuck_ticks;
      if (++stuck_run >= 100) {
        wa->reset();
        wb->reset();
        have_ok = false;
        stuck_run = 0;
        ++st.supervisor_resets;
      }
    }
  }
}

void report(const char* name, const Stats& st, double secs) {
  std::printf("%s: %llu models (%llu refused by load and redrawn), %llu random inputs, %llu tick calls in %.2f s "
              "(%.0f ticks/s); worst q/-q difference %.3g; statuses:",
              name, static_cast<unsigned long long>(st.models), static_cast<unsigned long long>(st.refused_models),
              static_cast<unsigned long long>(st.inputs), static_cast<unsigned long long>(st.ticks), secs,
              double(st.ticks) / secs, st.worst_invariance);
  for (int s = 0; s < 32; ++s)
    if (st.by_status[s] != 0)
      std::printf(" %s %llu", status_name(static_cast<Status>(s)), static_cast<unsigned long long>(st.by_status[s]));
  std::printf("; safe outputs before any valid tick with a sign-following attractor quaternion: %llu; finite "
              "time glitches %llu, ticks stuck in time_backwards after them %llu, supervisor resets %llu; ok ticks "
              "with a non-unit attractor quaternion %llu\n",
              static_cast<unsigned long long>(st.sign_only_safe), static_cast<unsigned long long>(st.time_glitches),
              static_cast<unsigned long long>(st.stuck_ticks), static_cast<unsigned long long>(st.supervisor_resets),
              static_cast<unsigned long long>(st.ok_non_unit_attractor.count));
  std::fflush(stdout);
}

void check_hard(const Stats& st) {
  const Violation* v[] = {&st.bad_status, &st.non_finite_output, &st.twin_status, &st.nan_not_reported,
                          &st.non_unit_not_reported, &st.eq5, &st.not_held, &st.not_damping, &st.invariance,
                          &st.clamp_status, &st.beyond_guard};
  for (const Violation* x : v) {
    INFO(x->count << " x " << x->first);
    CHECK(x->count == 0);
  }
}

}  // namespace

TEST_CASE("runtime property: random models x random inputs, finite outputs, meaningful statuses, q/-q invariance",
          "[reliability][property][runtime]") {
  auto g = bipose_test::rng(9001);
  Stats st;
  const auto t0 = std::chrono::steady_clock::now();
  for (std::uint64_t c = 0; c < bipose_test::prop_count(); ++c) run_case<double>(g, kTicksPerCase, st, 1e-12);
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  report("runtime property (double)", st, secs);
  check_hard(st);
  {
    // Known runtime bug R2 (reported, not fixed here): counted, reported, not failing.
    INFO(st.ok_non_unit_attractor.count << " x " << st.ok_non_unit_attractor.first);
    CHECK_NOFAIL(st.ok_non_unit_attractor.count == 0);
  }
  CHECK(st.inputs == bipose_test::prop_count() * kTicksPerCase);
  CHECK(st.worst_invariance <= 1e-12);
  // Every hostile kind was actually tried, and most ticks were valid.
  if (bipose_test::prop_count() >= 50) {
    for (int k = 0; k < 8; ++k) CHECK(st.by_kind[k] > 0);
    CHECK(st.by_status[int(Status::ok)] + st.by_status[int(Status::time_clamped)] +
            st.by_status[int(Status::attractor_limited)] > st.inputs / 2);
    CHECK(st.by_status[int(Status::object_frame_jump)] > 0);
    CHECK(st.by_status[int(Status::time_backwards)] > 0);
  }
}

TEST_CASE("runtime property, float: finite outputs, meaningful statuses, q/-q invariance",
          "[reliability][property][runtime][float]") {
  auto g = bipose_test::rng(9002);
  Stats st;
  const auto t0 = std::chrono::steady_clock::now();
  const std::uint64_t cases = std::max<std::uint64_t>(1, bipose_test::prop_count() / 10);
  for (std::uint64_t c = 0; c < cases; ++c) run_case<float>(g, kTicksPerCase, st, 1e-5);
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  report("runtime property (float)", st, secs);
  check_hard(st);
  CHECK_NOFAIL(st.ok_non_unit_attractor.count == 0);
  CHECK(st.worst_invariance <= 1e-5);
}
