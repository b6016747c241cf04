# port: the HAL (what a board provides) and the firmware-like control loop
# (header-only, freestanding: no heap, no exceptions), plus the ports:
#   host/     replays a recorded CSV through the loop (bipose_port_host)
#   sim/      the Simbody plant behind the HAL (bipose_port_sim; needs sim/)
#   cortex_m/ startup, linker script, semihosting (cross builds)
include(${PROJECT_SOURCE_DIR}/cmake/BiposeHeaderLibrary.cmake)
bipose_header_library(port LINKS bipose_runtime)

if(NOT CMAKE_CROSSCOMPILING)
  add_subdirectory(host)
endif()
if(BIPOSE_BUILD_SIM)
  add_subdirectory(sim)
endif()
if(CMAKE_CROSSCOMPILING AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/cortex_m/CMakeLists.txt)
  add_subdirectory(cortex_m)
endif()
