# sim: the Simbody plant (two WAMs + broom), the sweep task and the
# demonstration generator. Only src/plant.cpp includes Simbody (compile cost
# and the NDEBUG layout trap, see cmake/BiposeSimbody.cmake); every public
# header is Simbody-free.
include(${PROJECT_SOURCE_DIR}/cmake/BiposeSimbody.cmake)

add_library(bipose_sim_plant STATIC
  src/wam.cpp
  src/sweep_task.cpp
  src/plant.cpp
  src/demos.cpp)
target_include_directories(bipose_sim_plant PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(bipose_sim_plant PUBLIC bipose_core PRIVATE bipose_warnings)
# Simbody for plant.cpp only (its -UNDEBUG must not leak into other files).
target_link_libraries(bipose_sim_plant PRIVATE bipose_simbody)

# bipose_sim: what tools and tests link: the plant plus the plant behind the
# HAL and the closed-loop reproduction (port/sim, Simbody-free).
add_library(bipose_sim INTERFACE)
target_link_libraries(bipose_sim INTERFACE bipose_sim_plant bipose_port_sim)
