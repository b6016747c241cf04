# A downstream project: proves `cmake --install` + find_package(bipose) works.
cmake_minimum_required(VERSION 3.25)
project(bipose_consumer LANGUAGES CXX)
find_package(bipose REQUIRED)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE bipose::runtime)
if(TARGET bipose::train)
  target_link_libraries(consumer PRIVATE bipose::train)
endif()
# The kernels compiled once in the installed library instead of inline.
add_executable(consumer_kernels kernels.cpp)
target_link_libraries(consumer_kernels PRIVATE bipose::runtime_kernels)
