# port/sim: the Simbody plant behind the HAL and the closed-loop reproduction
# (Simbody-free sources: they talk to the plant through sim/plant.hpp).
add_library(bipose_port_sim STATIC src/reproduction.cpp)
target_include_directories(bipose_port_sim PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
# The unrolled kernels come compiled from bipose_runtime_kernels (runtime/).
target_link_libraries(bipose_port_sim PUBLIC bipose_port bipose_runtime_kernels bipose_sim_plant PRIVATE bipose_warnings)
