# The fixed-point runtime's GMR weight normalisation (fixed/qmath.hpp) against
# double, and its exact properties.
bipose_add_test(test_fixed_point SOURCES test_q16_weights.cpp LIBS bipose_runtime)
# Fixed-point runtime (runtime/include/bipose/runtime/fixed/): accuracy against
# the double runtime on the trained models (nominal and extrapolation inputs).
bipose_add_test(test_fixed_runtime SOURCES test_fixed_runtime.cpp LIBS bipose_runtime bipose_testkit_data)
# The fixed-point runtime's contract (fixed/reproducer_q.hpp) against the
# double runtime's: statuses and safe outputs tick by tick, faults included.
bipose_add_test(test_fixed_reproducer SOURCES test_fixed_reproducer.cpp
  LIBS bipose_runtime bipose_testkit_data)
