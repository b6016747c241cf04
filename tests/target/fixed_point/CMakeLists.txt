# Target test of the Q16.16 prototype kernel (issue 10, docs/fixed-point.md):
# instruction counts of float vs Q16.16 GMR weight normalisation, and agreement.
bipose_add_target_image(fixed_point_bench_target SOURCES fixed_point_bench.cpp ../replay/io_target.cpp
                        LIBS bipose_runtime bipose_port)
target_include_directories(fixed_point_bench_target PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/../replay
                           ${CMAKE_CURRENT_SOURCE_DIR}/../data ${PROJECT_SOURCE_DIR}/tests/fixed_point)
