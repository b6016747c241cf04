// Eigen as core/ and runtime/ include it: the one place that includes
// <Eigen/Core>, so its configuration below precedes Eigen in every
// translation unit that reaches Eigen through bipose (docs/porting.md "Debug
// builds").
//
// Eigen's eigen_assert defaults to the C library's assert(). In a firmware
// build without NDEBUG (a debug build) that call reaches newlib's
// __assert_func, which links fiprintf, malloc, _sbrk and stdio: about 14 KB
// of flash and heap symbols in a no-heap image. On a Cortex-M target (or
// with BIPOSE_ASSERT_TRAP defined) a failed Eigen assertion traps instead
// (__builtin_trap: an undefined instruction, a HardFault the debugger stops
// at), so debug images keep the checks and link no heap. A translation unit
// that defines eigen_assert itself, or includes Eigen first, keeps its own.
#pragma once

#if !defined(eigen_assert) && !defined(NDEBUG) && \
    (defined(BIPOSE_ASSERT_TRAP) || (defined(__ARM_ARCH_PROFILE) && __ARM_ARCH_PROFILE == 'M'))
#define eigen_assert(x) (static_cast<bool>(x) ? static_cast<void>(0) : __builtin_trap())
#endif

#include <Eigen/Core>
