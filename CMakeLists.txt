cmake_minimum_required(VERSION 3.25)
project(bipose VERSION 0.1.0 LANGUAGES C CXX)

# Layout and dependency arrows: see docs/architecture.md. Each folder is one room:
#   core <- runtime <- port ; core <- train ; core <- sim ; tools -> everything.
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

# A cross build (Cortex-M) only has the freestanding halves.
if(CMAKE_CROSSCOMPILING)
  set(_host_default OFF)
else()
  set(_host_default ON)
endif()
option(BIPOSE_BUILD_HOST  "Build the host halves (train, tools)" ${_host_default})
option(BIPOSE_BUILD_SIM   "Build the Simbody plant (slow to compile)" ${_host_default})
option(BIPOSE_BUILD_TESTS "Build the tests" ${PROJECT_IS_TOP_LEVEL})
option(BIPOSE_BUILD_BENCH "Build the Google Benchmark suites" ${_host_default})
option(BIPOSE_WERROR      "Treat warnings as errors in project code" ${PROJECT_IS_TOP_LEVEL})
option(BIPOSE_X86_64_V3   "Host build for x86-64-v3 (AVX2, FMA): 32-byte lanes in the runtime (docs/runtime.md)" OFF)
# The Python package (python/, docs/python.md): on by default where Debian's python3-dev,
# pybind11-dev and python3-numpy are installed; never in a cross build.
set(_python_default OFF)
if(BIPOSE_BUILD_HOST AND NOT CMAKE_CROSSCOMPILING)
  if(NOT DEFINED Python_EXECUTABLE AND EXISTS /usr/bin/python3)
    set(Python_EXECUTABLE /usr/bin/python3)  # Debian's, where python3-numpy is (a PATH python3 may lack it)
  endif()
  find_package(Python 3 COMPONENTS Interpreter Development.Module QUIET)
  find_package(pybind11 2.6 CONFIG QUIET)
  if(Python_FOUND AND pybind11_FOUND)
    execute_process(COMMAND ${Python_EXECUTABLE} -c "import numpy" RESULT_VARIABLE _numpy_rc OUTPUT_QUIET ERROR_QUIET)
    if(_numpy_rc EQUAL 0)
      set(_python_default ON)
    endif()
  endif()
endif()
option(BIPOSE_BUILD_PYTHON "Build the bipose Python package (pybind11)" ${_python_default})

# Opt-in: the binaries then need an x86-64-v3 CPU (Haswell, 2013, or later).
if(BIPOSE_X86_64_V3 AND NOT CMAKE_CROSSCOMPILING)
  add_compile_options(-march=x86-64-v3)
endif()

# Strict warnings for project code only; Eigen and Simbody come in as SYSTEM headers.
add_library(bipose_warnings INTERFACE)
target_compile_options(bipose_warnings INTERFACE
  -Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wsign-conversion
  $<$<BOOL:${BIPOSE_WERROR}>:-Werror>)

find_package(Eigen3 3.3 REQUIRED NO_MODULE)

add_subdirectory(core)
add_subdirectory(runtime)
add_subdirectory(port)
if(BIPOSE_BUILD_HOST)
  add_subdirectory(train)
endif()
if(BIPOSE_BUILD_SIM)
  add_subdirectory(sim)
endif()
if(BIPOSE_BUILD_HOST)
  add_subdirectory(tools)
endif()
if(BIPOSE_BUILD_TESTS OR BIPOSE_BUILD_FUZZ OR BIPOSE_BUILD_BENCH)
  add_subdirectory(testkit)
endif()
if(BIPOSE_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(BIPOSE_BUILD_FUZZ)
  add_subdirectory(fuzz)
endif()
if(BIPOSE_BUILD_PYTHON AND BIPOSE_BUILD_HOST)
  add_subdirectory(python)
endif()
if(BIPOSE_BUILD_BENCH AND NOT CMAKE_CROSSCOMPILING)
  add_subdirectory(bench)
endif()

# Installed CMake package: find_package(bipose) gives bipose::core, bipose::runtime, ...
install(EXPORT biposeTargets NAMESPACE bipose:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/bipose)
configure_package_config_file(cmake/biposeConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/biposeConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/bipose)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/biposeConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/biposeConfig.cmake
              ${CMAKE_CURRENT_BINARY_DIR}/biposeConfigVersion.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/bipose)
install(TARGETS bipose_warnings EXPORT biposeTargets)
