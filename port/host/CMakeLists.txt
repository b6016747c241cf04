# port/host: replays a recorded CSV (a demonstration or a sim log) through the
# same control loop as the boards.
add_library(bipose_port_host STATIC src/replay.cpp)
target_include_directories(bipose_port_host PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
# The unrolled kernels come compiled from bipose_runtime_kernels (runtime/).
target_link_libraries(bipose_port_host PUBLIC bipose_port bipose_runtime_kernels PRIVATE bipose_train bipose_warnings)
