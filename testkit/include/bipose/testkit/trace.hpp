// The replay image's input trace (generated: scripts/gen-target-data.sh, by
// tools/scripts/trace_to_cpp.py) and its one reader. Row layout (kTraceCols
// floats): t, left {p(3), q(4) [w,x,y,z], v(3), w(3)}, right {same},
// object {p(3), q(4)}; world frame, SI units. Every user (the replay HAL, the
// instruction-count gate, the fixed-point image and tests) reads rows through
// trace_input, so the layout lives here only.
#pragma once

#include "bipose/runtime/types.hpp"

namespace bipose_target {
constexpr int kTraceCols = 34;
extern const int kTraceRows;
extern const float kTrace[];

constexpr int kTraceTime = 0, kTraceLeft = 1, kTraceRight = 14, kTraceObject = 27;

/// Row `i` as the runtime's input, in scalar S, as stored (not renormalised).
template <class S>
inline bipose::TickInput<S> trace_input(int i) noexcept {
  const float* v = kTrace + static_cast<long>(i) * kTraceCols;
  auto arm = [](const float* a, bipose::ArmMeasurement<S>& m) noexcept {
    m.p = bipose::Vec3<S>(S(a[0]), S(a[1]), S(a[2]));
    m.q = bipose::Quat<S>(S(a[3]), S(a[4]), S(a[5]), S(a[6]));
    m.v = bipose::Vec3<S>(S(a[7]), S(a[8]), S(a[9]));
    m.w = bipose::Vec3<S>(S(a[10]), S(a[11]), S(a[12]));
  };
  bipose::TickInput<S> in;
  in.t = S(v[kTraceTime]);
  arm(v + kTraceLeft, in.left);
  arm(v + kTraceRight, in.right);
  const float* o = v + kTraceObject;
  in.object.p = bipose::Vec3<S>(S(o[0]), S(o[1]), S(o[2]));
  in.object.q = bipose::Quat<S>(S(o[3]), S(o[4]), S(o[5]), S(o[6]));
  return in;
}
}  // namespace bipose_target
