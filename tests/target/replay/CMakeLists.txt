# The firmware replay image: trained model as a const array +
# recorded trace through port/'s ControlLoop with the float runtime (or the
# fixed-point one: replay_fixed_target). Built as
# a target image (run under QEMU by CTest and by scripts/target_gates.py) and
# as a host twin (bipose_replay_host) whose output the gate compares.
set(_src replay.cpp)
if(CMAKE_CROSSCOMPILING)
  if(COMMAND bipose_add_target_image)
    bipose_add_target_image(replay_target SOURCES ${_src} io_target.cpp LIBS bipose_runtime bipose_port bipose_testkit_data)
    target_include_directories(replay_target PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
    # The same image as a debug build compiles it (no NDEBUG, so Eigen's
    # assertions are live): it runs under QEMU like the release image and must
    # link no heap and no stdio (core/eigen.hpp, docs/porting.md "Debug builds").
    bipose_add_target_image(replay_debug_target SOURCES ${_src} io_target.cpp LIBS bipose_runtime bipose_port bipose_testkit_data)
    target_include_directories(replay_debug_target PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
    target_compile_options(replay_debug_target PRIVATE -UNDEBUG)
    add_test(NAME replay_debug_target:no_heap
             COMMAND bash ${PROJECT_SOURCE_DIR}/scripts/check-no-heap.sh $<TARGET_FILE:replay_debug_target>)
    # The fixed-point runtime behind the same ControlLoop and HAL (compile-time
    # choice; docs/fixed-point.md). scripts/target_gates.py gates its
    # attractors against the host double twin and its cost and RAM.
    bipose_add_target_image(replay_fixed_target SOURCES ${_src} io_target.cpp LIBS bipose_runtime bipose_port bipose_testkit_data)
    target_include_directories(replay_fixed_target PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
    target_compile_definitions(replay_fixed_target PRIVATE BIPOSE_REPLAY_FIXED)
  endif()
else()
  add_executable(bipose_replay_host ${_src} io_host.cpp)
  target_include_directories(bipose_replay_host PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  # Host twin: the same sources; the kernels compiled once (bipose_runtime_kernels).
  target_link_libraries(bipose_replay_host PRIVATE bipose_runtime bipose_runtime_kernels bipose_port bipose_testkit_data
                      bipose_warnings)
  # The double twin: the reference of the fixed-point image (target_gates.py).
  add_executable(bipose_replay_double_host ${_src} io_host.cpp)
  target_include_directories(bipose_replay_double_host PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_definitions(bipose_replay_double_host PRIVATE BIPOSE_REPLAY_DOUBLE)
  target_link_libraries(bipose_replay_double_host PRIVATE bipose_runtime bipose_runtime_kernels bipose_port
                        bipose_testkit_data bipose_warnings)
endif()
