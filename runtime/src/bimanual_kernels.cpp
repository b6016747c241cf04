// The unrolled bimanual kernels, compiled once per scalar type for
// bipose::runtime_kernels (BIPOSE_RUNTIME_COMPILED_KERNELS; see
// bimanual_kernels.hpp). Same source as the header-only build.
#include "bipose/runtime/bimanual_kernels.hpp"
#include "bipose/runtime/bimanual_kernels_impl.hpp"

#if !defined(BIPOSE_RUNTIME_COMPILED_KERNELS)
#error "bimanual_kernels.cpp is the compiled-kernels variant: build it with BIPOSE_RUNTIME_COMPILED_KERNELS"
#endif

namespace bipose {
namespace rt {
#define BIPOSE_RT_INSTANTIATE(S)                                                                                   \
  template void packed_block_congruence_acc<0, S>(const BlockRotations<S>&, const S*, const S*, S*) noexcept;      \
  template void packed_block_congruence_acc<1, S>(const BlockRotations<S>&, const S*, const S*, S*) noexcept;      \
  template void packed_block_information_acc<S>(const BlockRotations<S>&, const Vec3<S>&, const Vec3<S>&, const S*, \
                                                const S*, S*) noexcept;                                            \
  template bool packed_condition_on_time<S>(S*, const S*, ConditionedComponent<S>&) noexcept;                      \
  template bool packed_condition_at_time<S>(S*, const S*, S, ConditionedComponent<S>&, S*) noexcept;               \
  template void packed_back_substitute<S>(const S*, const ConditionedComponent<S>&, S*) noexcept;
BIPOSE_RT_INSTANTIATE(float)
BIPOSE_RT_INSTANTIATE(double)
#undef BIPOSE_RT_INSTANTIATE
#if BIPOSE_RT_SOA
#define BIPOSE_RT_INSTANTIATE_LANES(S)                                                                             \
  template void lanes_block_congruence_acc<S>(const la::Lanes<S>* const*, const la::Lanes<S>*,                     \
                                              const la::Lanes<S>*, la::Lanes<S>*) noexcept;                        \
  template void lanes_block_information_acc<S>(const la::Lanes<S>* const*, const Vec3<S>&, const Vec3<S>&,         \
                                               const la::Lanes<S>*, const la::Lanes<S>*, la::Lanes<S>*) noexcept;  \
  template bool packed_condition_on_time<la::Lanes<S>>(la::Lanes<S>*, const la::Lanes<S>*,                         \
                                                       ConditionedComponent<la::Lanes<S>>&) noexcept;              \
  template bool packed_condition_at_time<la::Lanes<S>>(la::Lanes<S>*, const la::Lanes<S>*, S,                      \
                                                       ConditionedComponent<la::Lanes<S>>&, la::Lanes<S>*) noexcept; \
  template void packed_back_substitute<la::Lanes<S>>(const la::Lanes<S>*, const ConditionedComponent<la::Lanes<S>>&, \
                                                     la::Lanes<S>*) noexcept;
BIPOSE_RT_INSTANTIATE_LANES(float)
BIPOSE_RT_INSTANTIATE_LANES(double)
#undef BIPOSE_RT_INSTANTIATE_LANES
#endif
}  // namespace rt
}  // namespace bipose
