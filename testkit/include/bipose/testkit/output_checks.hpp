// Output checks of the tests and fuzzers: whether a tick's output is finite
// everywhere (attractors and commands of both arms), for any runtime's output
// in S (the float/double runtime, the fixed-point one behind its boundary).
#pragma once

#include "bipose/runtime/types.hpp"

namespace bipose_test {

template <class S>
bool output_finite(const bipose::TickOutput<S>& o) {
  const bipose::ArmOutput<S>* a[2] = {&o.left, &o.right};
  for (const bipose::ArmOutput<S>* x : a)
    if (!x->attractor_p.allFinite() || !x->attractor_q.allFinite() || !x->acc_lin.allFinite() ||
        !x->acc_ang.allFinite())
      return false;
  return true;
}

}  // namespace bipose_test
