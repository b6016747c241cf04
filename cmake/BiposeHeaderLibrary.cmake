# The freestanding halves (core, runtime, port) are header-only libraries of one
# shape: an INTERFACE target bipose_NAME, bipose::NAME in the build tree and in the
# installed package, the calling folder's include/ on the include path (the
# installed one once installed), the headers installed as they are.
#   bipose_header_library(NAME [LINKS target...])
include_guard(GLOBAL)

function(bipose_header_library name)
  cmake_parse_arguments(PARSE_ARGV 1 arg "" "" "LINKS")
  add_library(bipose_${name} INTERFACE)
  add_library(bipose::${name} ALIAS bipose_${name})
  set_target_properties(bipose_${name} PROPERTIES EXPORT_NAME ${name})
  target_include_directories(bipose_${name} INTERFACE
    $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  target_link_libraries(bipose_${name} INTERFACE ${arg_LINKS})
  install(TARGETS bipose_${name} EXPORT biposeTargets)
  install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
endfunction()
