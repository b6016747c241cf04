# port: the HAL (what a board provides) and the firmware-like control loop
# (header-only, freestanding: no heap, no exceptions), plus the ports:
#   host/     replays a recorded CSV through the loop (bipose_port_host)
#   sim/      the Simbody plant behind the HAL (bipose_port_sim; needs sim/)
#   cortex_m/ startup, linker script, semihosting (cross builds)
add_library(bipose_port INTERFACE)
add_library(bipose::port ALIAS bipose_port)
set_target_properties(bipose_port PROPERTIES EXPORT_NAME port)
target_include_directories(bipose_port INTERFACE
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(bipose_port INTERFACE bipose_runtime)
install(TARGETS bipose_port EXPORT biposeTargets)
install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})

if(NOT CMAKE_CROSSCOMPILING)
  add_subdirectory(host)
endif()
if(BIPOSE_BUILD_SIM)
  add_subdirectory(sim)
endif()
if(CMAKE_CROSSCOMPILING AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/cortex_m/CMakeLists.txt)
  add_subdirectory(cortex_m)
endif()
