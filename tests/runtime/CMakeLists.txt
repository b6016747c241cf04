# Runtime tests: model file reader/corpus, reproducer (dense reference, signs,
# faults, allocations, float vs double), generic path, trainer round trip.
bipose_add_test(test_runtime
  SOURCES test_model_file.cpp test_reproducer.cpp test_generic.cpp test_alloc.cpp
  LIBS bipose_core bipose_runtime bipose_testkit_data)
if(TARGET bipose_train AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/test_roundtrip.cpp)
  bipose_add_test(test_runtime_roundtrip
    SOURCES test_roundtrip.cpp
    LIBS bipose_core bipose_runtime bipose_train)
  # Rigid-motion equivariance of every path (host, double, float, fixed point).
  bipose_add_test(test_equivariance
    SOURCES test_equivariance.cpp
    LIBS bipose_core bipose_runtime bipose_train bipose_testkit_data)
  # Past the trained time range: double, float, fixed point and the host.
  bipose_add_test(test_time_range
    SOURCES test_time_range.cpp
    LIBS bipose_core bipose_runtime bipose_train bipose_testkit_data)
  target_include_directories(test_time_range PRIVATE ${PROJECT_SOURCE_DIR}/tests/reliability)
  # The attractor covariance against the host's dense reproduction; the gain
  # policy's properties (range, rate bound, faults, allocations, fixed = default).
  bipose_add_test(test_impedance
    SOURCES test_covariance.cpp test_impedance.cpp
    LIBS bipose_core bipose_runtime bipose_train bipose_testkit_data)
endif()
# The reproducer and generic-path tests again with the runtime's x86-64
# vector kernels switched off: the scalar kernels the Cortex-M targets run
# (the generic path one component at a time), checked on the host against
# the same dense reference and tolerances.
bipose_add_test(test_runtime_scalar SCALAR_KERNELS
  SOURCES test_reproducer.cpp test_generic.cpp
  LIBS bipose_core bipose_runtime bipose_testkit_data)
