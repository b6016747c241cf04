# Target test of the fixed-point GMR weight normalisation (fixed/qmath.hpp, docs/fixed-point.md):
# instruction counts of float vs fixed-point weight normalisation, and agreement.
bipose_add_target_image(fixed_point_bench_target SOURCES fixed_point_bench.cpp ../replay/io_target.cpp
                        LIBS bipose_runtime bipose_port)
target_include_directories(fixed_point_bench_target PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/../replay)
target_link_libraries(fixed_point_bench_target PRIVATE bipose_testkit)
# The fixed-point runtime (runtime/include/bipose/runtime/fixed/) on the target:
# trained K = 10, P = 2 model, the recorded trace, fixed tick vs float tick
# (soft-float on the M3): instructions per tick and agreement (1 mm, 0.5 deg).
bipose_add_target_image(fixed_runtime_target SOURCES fixed_runtime_bench.cpp ../replay/io_target.cpp
                        LIBS bipose_runtime bipose_port bipose_testkit_data)
target_include_directories(fixed_runtime_target PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/../replay)
# Same image with timer reads between the stages of the fixed tick (not a test:
# the reads perturb the totals; per-stage mean SysTick counts, uncalibrated).
bipose_add_target_image(fixed_runtime_profile NO_TEST SOURCES fixed_runtime_bench.cpp ../replay/io_target.cpp
                        LIBS bipose_runtime bipose_port bipose_testkit_data)
target_include_directories(fixed_runtime_profile PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/../replay)
target_compile_definitions(fixed_runtime_profile PRIVATE BIPOSE_FX_PROFILE)
set_target_properties(fixed_runtime_profile PROPERTIES EXCLUDE_FROM_ALL TRUE)  # build on demand
