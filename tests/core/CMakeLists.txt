bipose_add_test(test_core
  SOURCES test_quaternion.cpp test_frames.cpp test_gaussian.cpp test_attractor.cpp test_core_alloc.cpp test_linalg.cpp
  LIBS bipose_core)
