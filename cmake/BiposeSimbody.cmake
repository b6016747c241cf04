# Debian's Simbody 3.7 is built WITHOUT NDEBUG, and SimTKcommon's StateImpl.h
# changes layout with NDEBUG: a file compiled with -DNDEBUG (CMake Release)
# that includes Simbody segfaults. Every Simbody user links bipose_simbody,
# which forces -UNDEBUG on exactly those files. Keep Simbody out of every other
# file: each one costs about 7 s to compile.
find_package(Simbody CONFIG REQUIRED)
if(NOT TARGET bipose_simbody)
  add_library(bipose_simbody INTERFACE)
  target_link_libraries(bipose_simbody INTERFACE SimTKsimbody SimTKmath SimTKcommon)
  target_compile_options(bipose_simbody INTERFACE -UNDEBUG)
  install(TARGETS bipose_simbody EXPORT biposeTargets)
endif()
