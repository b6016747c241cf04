# The float runtime on the target: a test image (runs under QEMU via CTest) and
# the no-heap / no-double-soft-float symbol check of its linked image.
# model_k10p2.cpp is `bipose export` of a K = 10, P = 2 float32 bimanual model
# (random SPD covariances, tests/runtime/model_factory.hpp, seed 20150928).
if(COMMAND bipose_add_target_image)
  bipose_add_target_image(runtime_tests_target SOURCES runtime_tests.cpp model_k10p2.cpp LIBS bipose_runtime)
  target_include_directories(runtime_tests_target PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/..)
  add_test(NAME runtime_no_heap_symbols
           COMMAND ${PROJECT_SOURCE_DIR}/scripts/check-no-heap.sh --no-soft-double $<TARGET_FILE:runtime_tests_target>)
endif()
