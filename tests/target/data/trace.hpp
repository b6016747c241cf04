// The replay image's input trace (generated: scripts/gen-target-data.sh).
// Row layout (kTraceCols floats): t, left {p(3), q(4) [w,x,y,z], v(3), w(3)},
// right {same}, object {p(3), q(4)}; world frame, SI units.
#pragma once

namespace bipose_target {
constexpr int kTraceCols = 34;
extern const int kTraceRows;
extern const float kTrace[];
}  // namespace bipose_target
