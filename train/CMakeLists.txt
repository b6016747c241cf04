# Host training library (docs/architecture.md, docs/training.md): CSV I/O, preprocessing, task
# parameters, TP-GMM EM, BIC, model export, host reproduction. May allocate and
# throw (std::runtime_error with a one-line, file:line:column message).
add_library(bipose_train STATIC
  src/csv.cpp
  src/files.cpp
  src/bimanual.cpp
  src/generic.cpp
  src/tpgmm.cpp
  src/model_io.cpp
  src/reproduce.cpp
  src/relevance.cpp
  src/align.cpp
  src/poses.cpp
  src/train_model.cpp)
add_library(bipose::train ALIAS bipose_train)
set_target_properties(bipose_train PROPERTIES EXPORT_NAME train)
target_include_directories(bipose_train PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(bipose_train PUBLIC bipose_core PRIVATE bipose_warnings)
target_compile_features(bipose_train PUBLIC cxx_std_17)
install(TARGETS bipose_train EXPORT biposeTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
