# The per-tick reproducer: header-only templates on Scalar and capacities.
add_library(bipose_runtime INTERFACE)
add_library(bipose::runtime ALIAS bipose_runtime)
set_target_properties(bipose_runtime PROPERTIES EXPORT_NAME runtime)
target_include_directories(bipose_runtime INTERFACE
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(bipose_runtime INTERFACE bipose_core)
install(TARGETS bipose_runtime EXPORT biposeTargets)
install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
