# Google Benchmark suites: every bench/bench_*.cpp is its own executable,
# linked with core and runtime; bench_train* also with train, and bench_sim*
# (the only suite that touches the Simbody plant) with the plant alone, so
# Simbody stays out of every other bench file. Helpers shared by the suites:
# bench_common.hpp (median + max statistics), synthetic_demos.hpp (the
# demonstrations of bench_train and gate_train).
find_package(benchmark REQUIRED)
file(GLOB BIPOSE_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench_*.cpp)
foreach(src ${BIPOSE_BENCH_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  # Suites of the optional rooms are skipped when the room is not built.
  if(name MATCHES "^bench_train" AND NOT TARGET bipose_train)
    continue()
  endif()
  if(name MATCHES "^bench_sim" AND NOT TARGET bipose_sim_plant)
    continue()
  endif()
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE bipose_warnings bipose_core bipose_runtime benchmark::benchmark)
  if(name MATCHES "^bench_train")
    target_link_libraries(${name} PRIVATE bipose_train)
  elseif(name MATCHES "^bench_sim")
    target_link_libraries(${name} PRIVATE bipose_sim_plant)
  endif()
  # The test kit (testkit/): model factory, straightforward reference
  # (bench_runtime compares against it).
  target_link_libraries(${name} PRIVATE bipose_testkit)
endforeach()
if(TARGET bench_runtime)
  target_link_libraries(bench_runtime PRIVATE bipose_alloc_counter)
endif()

# Drivers of the host instruction-count gate (scripts/bench_gate.py, callgrind).
# They need <valgrind/callgrind.h> (Debian: valgrind); skipped without it.
find_path(BIPOSE_CALLGRIND_INCLUDE valgrind/callgrind.h)
if(BIPOSE_CALLGRIND_INCLUDE AND TARGET bipose_runtime)
  add_executable(gate_tick gate_tick.cpp)
  target_link_libraries(gate_tick PRIVATE bipose_warnings bipose_core bipose_runtime bipose_testkit_data)
endif()
if(BIPOSE_CALLGRIND_INCLUDE AND TARGET bipose_train)
  add_executable(gate_train gate_train.cpp)
  target_link_libraries(gate_train PRIVATE bipose_warnings bipose_core bipose_train)
endif()
