// A tick's input in another scalar type: the tests that run the double and the
// float runtime on the same scene.
#pragma once

#include "bipose/runtime/types.hpp"

namespace bipose_test {

/// `in`, every field cast to S.
template <class S>
bipose::TickInput<S> cast_input(const bipose::TickInput<double>& in) {
  bipose::TickInput<S> o;
  o.t = static_cast<S>(in.t);
  const bipose::ArmMeasurement<double>* a[2] = {&in.left, &in.right};
  bipose::ArmMeasurement<S>* b[2] = {&o.left, &o.right};
  for (int i = 0; i < 2; ++i) {
    b[i]->p = a[i]->p.template cast<S>();
    b[i]->q = a[i]->q.template cast<S>();
    b[i]->v = a[i]->v.template cast<S>();
    b[i]->w = a[i]->w.template cast<S>();
  }
  o.object.p = in.object.p.template cast<S>();
  o.object.q = in.object.q.template cast<S>();
  return o;
}

}  // namespace bipose_test
