# Cortex-M port: startup, semihosting, per-board linker scripts, and
# bipose_add_target_image() to build an image that CTest runs under QEMU
# (CMAKE_CROSSCOMPILING_EMULATOR from the toolchain file).
enable_language(C ASM)
add_library(bipose_cortex_m STATIC startup.c semihost.c systick.c)
target_include_directories(bipose_cortex_m PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_options(bipose_cortex_m PRIVATE -Wall -Wextra -Werror)

set(BIPOSE_FLASH_SIZE 4M)
set(BIPOSE_RAM_SIZE 4M)
set(BIPOSE_STACK_SIZE 0x8000)
configure_file(mps2.ld.in ${CMAKE_CURRENT_BINARY_DIR}/mps2.ld @ONLY)
set(BIPOSE_MPS2_LD ${CMAKE_CURRENT_BINARY_DIR}/mps2.ld CACHE INTERNAL "")

# bipose_add_target_image(name SOURCES ... LIBS ... [NO_TEST])
function(bipose_add_target_image name)
  cmake_parse_arguments(I "NO_TEST" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${I_SOURCES})
  set_target_properties(${name} PROPERTIES SUFFIX ".elf")
  target_link_libraries(${name} PRIVATE bipose_cortex_m bipose_warnings ${I_LIBS} m)
  target_link_options(${name} PRIVATE -T${BIPOSE_MPS2_LD} -nostartfiles -Wl,-Map=${name}.map
                      -Wl,--print-memory-usage)
  set_target_properties(${name} PROPERTIES LINK_DEPENDS ${BIPOSE_MPS2_LD})
  if(NOT I_NO_TEST)
    add_test(NAME ${name} COMMAND ${name})
  endif()
endfunction()
