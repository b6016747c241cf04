# The float runtime on the target: a test image (runs under QEMU via CTest) and
# the no-heap / no-double-soft-float symbol check of its linked image.
# model_k10p2.cpp is `bipose export` of a K = 10, P = 2 float32 bimanual model
# (random SPD covariances, testkit/include/bipose/testkit/model_factory.hpp, seed 20150928).
if(COMMAND bipose_add_target_image)
  bipose_add_target_image(runtime_tests_target SOURCES runtime_tests.cpp model_k10p2.cpp LIBS bipose_runtime)
  target_include_directories(runtime_tests_target PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/..)
  # Double soft-float matters only where the FPU is single precision (M4F,
  # mps2-an386); the M7's fpv5-d16 does double in hardware.
  set(_no_double --no-soft-double)
  if(BIPOSE_QEMU_MACHINE STREQUAL "mps2-an500")
    set(_no_double "")
  endif()
  add_test(NAME runtime_no_heap_symbols
           COMMAND ${PROJECT_SOURCE_DIR}/scripts/check-no-heap.sh ${_no_double} $<TARGET_FILE:runtime_tests_target>)
endif()
