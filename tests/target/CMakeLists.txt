# Cross-build checks (Cortex-M): core compiles freestanding in float and
# double, and the target test images run under QEMU through CTest.
add_library(bipose_core_freestanding STATIC core_freestanding.cpp)
target_link_libraries(bipose_core_freestanding PRIVATE bipose_core bipose_warnings)
if(COMMAND bipose_add_target_image)
  bipose_add_target_image(core_tests_target SOURCES core_tests.cpp LIBS bipose_core)
  target_include_directories(core_tests_target PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
endif()
foreach(room runtime port replay fixed_point impedance)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${room}/CMakeLists.txt)
    add_subdirectory(${room})
  endif()
endforeach()
