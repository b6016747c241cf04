# Cross-build checks (Cortex-M): core compiles freestanding, float and double.
add_library(bipose_core_freestanding STATIC core_freestanding.cpp)
target_link_libraries(bipose_core_freestanding PRIVATE bipose_core bipose_warnings)
foreach(room runtime port)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${room}/CMakeLists.txt)
    add_subdirectory(${room})
  endif()
endforeach()
