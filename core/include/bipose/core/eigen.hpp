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
//
// In a size-optimised build (-Os: the Cortex-M images) GCC keeps Eigen's
// small fixed-size operations (a 4-vector copy, a 4 x 4 product's
// coefficient) as calls, one per coefficient: about a tenth of the M4F tick.
// EIGEN_STRONG_INLINE, which Eigen lets a user predefine, then forces them
// inline (docs/porting.md "Compilers"). Other builds keep Eigen's default.
#pragma once

#if defined(__OPTIMIZE_SIZE__) && !defined(EIGEN_STRONG_INLINE)
#define EIGEN_STRONG_INLINE inline __attribute__((always_inline))
#endif

#if !defined(eigen_assert) && !defined(NDEBUG) && \
    (defined(BIPOSE_ASSERT_TRAP) || (defined(__ARM_ARCH_PROFILE) && __ARM_ARCH_PROFILE == 'M'))
#define eigen_assert(x) (static_cast<bool>(x) ? static_cast<void>(0) : __builtin_trap())
#endif

#include <Eigen/Core>
