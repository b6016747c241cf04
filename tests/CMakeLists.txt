# Catch2 tests, one executable per room. Property tests take
# `--prop-count N --prop-seed S` (tests/support/property.hpp).
if(CMAKE_CROSSCOMPILING)
  # Target builds: freestanding compile checks and the images of tests/target.
  add_subdirectory(target)
  return()
endif()

find_package(Catch2 2 REQUIRED)
include(Catch)

add_library(bipose_test_support STATIC support/test_main.cpp)
target_include_directories(bipose_test_support PUBLIC support)
target_link_libraries(bipose_test_support PUBLIC Catch2::Catch2 bipose_alloc_counter bipose_testkit)
target_compile_features(bipose_test_support PUBLIC cxx_std_17)

# Where the reference data of ../shared lives (tests skip when it is absent).
get_filename_component(BIPOSE_SHARED_DIR "${PROJECT_SOURCE_DIR}/../shared" ABSOLUTE)

# One precompiled header for every test executable: Catch2, Eigen as bipose
# configures it (core/eigen.hpp first) and the standard headers most tests
# include, parsed once per build instead of once per file (1-3 s of each test
# unit's compile, measured at -O3); the units' own macros
# (BIPOSE_*) do not reach these headers, so one header serves the scalar and
# the vector-kernel tests alike.
add_library(bipose_test_pch STATIC support/pch.cpp)
target_link_libraries(bipose_test_pch PUBLIC Catch2::Catch2 bipose_core PRIVATE bipose_warnings)
target_compile_features(bipose_test_pch PUBLIC cxx_std_17)
target_precompile_headers(bipose_test_pch PRIVATE
  <catch2/catch.hpp> "${PROJECT_SOURCE_DIR}/core/include/bipose/core/eigen.hpp" <Eigen/Dense>
  <algorithm> <cmath> <cstdint> <cstdio> <cstdlib> <cstring> <fstream> <functional> <limits>
  <memory> <random> <sstream> <string> <vector>)

# The runtime's unrolled kernels are compiled once per scalar type
# (bipose_runtime_kernels, runtime/CMakeLists.txt), not again in every test
# file; the vector-free variant serves the tests of the targets' scalar path.
add_library(bipose_runtime_kernels_scalar STATIC ${PROJECT_SOURCE_DIR}/runtime/src/bimanual_kernels.cpp)
target_compile_definitions(bipose_runtime_kernels_scalar PUBLIC BIPOSE_RUNTIME_COMPILED_KERNELS BIPOSE_NO_SIMD)
target_link_libraries(bipose_runtime_kernels_scalar PUBLIC bipose_runtime PRIVATE bipose_warnings)

# Test units of one executable are compiled together, up to 8 per unit (CMake's
# unity build): they share the runtime's templates, which each file otherwise
# instantiates again (two of tests/runtime's files: 50 CPU-s apart, 33 s as
# one). Names at file scope must therefore be unique within an executable.
# Turn it off to iterate on one test file (-DBIPOSE_UNITY_TESTS=OFF).
option(BIPOSE_UNITY_TESTS "Compile each test executable's files together (unity build)" ON)

# bipose_add_test(name SOURCES ... LIBS ... [SCALAR_KERNELS] [SEPARATE_UNITS])
# SEPARATE_UNITS: files that must stay separate translation units.
function(bipose_add_test name)
  cmake_parse_arguments(T "SCALAR_KERNELS;SEPARATE_UNITS" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  if(T_SCALAR_KERNELS)
    set(_kernels bipose_runtime_kernels_scalar)
  else()
    set(_kernels bipose_runtime_kernels)
  endif()
  target_link_libraries(${name} PRIVATE bipose_test_support bipose_warnings ${_kernels} ${T_LIBS})
  target_precompile_headers(${name} REUSE_FROM bipose_test_pch)
  if(BIPOSE_UNITY_TESTS AND NOT T_SEPARATE_UNITS)
    set_target_properties(${name} PROPERTIES UNITY_BUILD ON UNITY_BUILD_BATCH_SIZE 8)
  endif()
  target_compile_definitions(${name} PRIVATE
    BIPOSE_SHARED_DIR="${BIPOSE_SHARED_DIR}"
    BIPOSE_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    BIPOSE_BINARY_DIR="${PROJECT_BINARY_DIR}")
  # --warn NoTests: a CTest entry whose filter matches no test case fails
  # instead of passing with "No tests ran" (Catch2's CMake discovery splits a
  # test case name at a semicolon, so such a name must not reach it: it fails).
  catch_discover_tests(${name} TEST_PREFIX "${name}:" DISCOVERY_TIMEOUT 60 EXTRA_ARGS --warn NoTests)
endfunction()

# Host twin of the firmware replay image (compared with its QEMU output).
add_subdirectory(target/replay)

# Debian's interpreter, where python3-numpy/matplotlib are installed (a PATH
# python3, e.g. pyenv's, may lack them): the Python checks of tools/ and experiments/.
find_program(BIPOSE_DEBIAN_PYTHON NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH)
if(NOT BIPOSE_DEBIAN_PYTHON)
  find_program(BIPOSE_DEBIAN_PYTHON python3 REQUIRED)
endif()

foreach(room core runtime train sim port tools experiments reliability docs)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${room}/CMakeLists.txt)
    add_subdirectory(${room})
  endif()
endforeach()
# Fixed-point runtime tests (docs/fixed-point.md).
add_subdirectory(fixed_point)
