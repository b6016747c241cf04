# Prototype fixed-point kernels (issue 10, docs/fixed-point.md) and their
# accuracy tests against double. Not part of the runtime yet.
bipose_add_test(test_fixed_point SOURCES test_q16_weights.cpp LIBS bipose_core)
target_include_directories(test_fixed_point PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
