# The per-tick reproducer: header-only templates on Scalar and capacities.
include(${PROJECT_SOURCE_DIR}/cmake/BiposeHeaderLibrary.cmake)
bipose_header_library(runtime LINKS bipose_core)

# Optional: the unrolled bimanual kernels compiled once per scalar type
# (float, double) instead of in every translation unit that ticks a model
# (bimanual_kernels.hpp). Same code; links like bipose::runtime. The tests
# use it; firmware images and the benchmarks stay header-only.
if(CMAKE_CROSSCOMPILING)
  return()
endif()
add_library(bipose_runtime_kernels STATIC src/bimanual_kernels.cpp)
add_library(bipose::runtime_kernels ALIAS bipose_runtime_kernels)
set_target_properties(bipose_runtime_kernels PROPERTIES EXPORT_NAME runtime_kernels)
target_compile_definitions(bipose_runtime_kernels PUBLIC BIPOSE_RUNTIME_COMPILED_KERNELS)
target_link_libraries(bipose_runtime_kernels PUBLIC bipose_runtime PRIVATE bipose_warnings)
install(TARGETS bipose_runtime_kernels EXPORT biposeTargets ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
