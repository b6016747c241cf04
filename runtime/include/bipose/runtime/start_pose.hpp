// Where a reproduction starts at rest: the model's own attractors at t = 0.
// With a partner frame each arm's attractor depends on the other arm's pose,
// so the map from poses to attractors is iterated towards its fixed point.
// Used by the Simbody reproduction (port/sim), the gain profile (train/) and
// the fault-injection rigs; it needs only a runtime, so it lives with it.
#pragma once

#include "bipose/core/frames.hpp"
#include "bipose/core/status.hpp"
#include "bipose/runtime/types.hpp"

namespace bipose {

constexpr int kStartIterations = 5;

/// l, r: a guess in (e.g. the demonstrations' first poses), the start poses out,
/// after `iterations` evaluations. Returns the last tick's status; l and r hold
/// the last valid attractors (unchanged if the first tick is not valid). The
/// runtime is reset before every tick and at the end, so the reproduction
/// starts afresh.
template <class Runtime, class S>
Status start_attractors(Runtime& rt, const Pose<S>& object, Pose<S>& l, Pose<S>& r,
                        int iterations = kStartIterations) noexcept {
  Status st = Status::ok;
  for (int it = 0; it < iterations; ++it) {
    TickInput<S> in;
    in.t = S(0);
    in.left.p = l.p;
    in.left.q = l.q;
    in.right.p = r.p;
    in.right.q = r.q;
    in.object = object;
    TickOutput<S> out;
    rt.reset();
    st = rt.tick(in, out);
    if (!outputs_valid(st)) break;
    l = Pose<S>{out.left.attractor_p, out.left.attractor_q.normalized()};
    r = Pose<S>{out.right.attractor_p, out.right.attractor_q.normalized()};
  }
  rt.reset();
  return st;
}

}  // namespace bipose
