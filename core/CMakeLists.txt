# Header-only, freestanding math shared by every half (no heap, no exceptions, no iostream).
include(${PROJECT_SOURCE_DIR}/cmake/BiposeHeaderLibrary.cmake)
bipose_header_library(core LINKS Eigen3::Eigen)
target_compile_features(bipose_core INTERFACE cxx_std_17)
