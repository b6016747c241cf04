# Header-only, freestanding math shared by every half (no heap, no exceptions, no iostream).
add_library(bipose_core INTERFACE)
add_library(bipose::core ALIAS bipose_core)
set_target_properties(bipose_core PROPERTIES EXPORT_NAME core)
target_include_directories(bipose_core INTERFACE
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(bipose_core INTERFACE Eigen3::Eigen)
target_compile_features(bipose_core INTERFACE cxx_std_17)
install(TARGETS bipose_core EXPORT biposeTargets)
install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
