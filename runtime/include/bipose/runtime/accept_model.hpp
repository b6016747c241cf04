// Whether a reproducer may take a bimanual model file, written once for load()
// and swap() of both the float/double (reproducer.hpp) and the fixed-point
// (fixed/reproducer_q.hpp) reproducers. No heap, noexcept.
//
// Both reproducers take a file in the same order:
//   1. validate_bimanual_file: the whole file judged, nothing touched yet;
//   2. swap() only: restart the reproduction (load() restarted before 1, so a
//      file it refuses leaves no model);
//   3. precompute the model from the view (a failure leaves it unloaded);
//   4. on success the file's attractor bounds replace the limits'.
// Steps 2 to 4 stay in the reproducers: each precomputes and converts the
// bounds in its own arithmetic, and calling the precomputation from a shared
// function changes how GCC -Os compiles the firmware images around it.
#pragma once

#include <cstddef>
#include <cstdint>

#include "bipose/core/frames.hpp"
#include "bipose/core/linalg.hpp"
#include "bipose/core/model_file.hpp"
#include "bipose/core/status.hpp"

namespace bipose {
namespace rt {

/// Status::ok when `bytes` is a file a reproducer of capacities K_MAX, P_MAX
/// can run, with v its view; else, in this order, read_model's status (in S
/// arithmetic), bad_schema (not bimanual), unsupported_order (order_runs
/// false: the reproducer does not run the requested order).
/// Always inlined: as a call of its own it moves GCC -Os's inlining budget,
/// and the impedance image's tick compiled differently.
template <class S, int K_MAX, int P_MAX>
BIPOSE_ALWAYS_INLINE Status validate_bimanual_file(const std::uint8_t* bytes, std::size_t size, bool order_runs,
                                                   ModelView& v) noexcept {
  const Status read = read_model<bimanual::D, K_MAX, P_MAX, S>(bytes, size, v);
  if (read != Status::ok) return read;
  if (v.info.schema != Schema::bimanual) return Status::bad_schema;
  if (!order_runs) return Status::unsupported_order;
  return Status::ok;
}

}  // namespace rt
}  // namespace bipose
