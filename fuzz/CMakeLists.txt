# libFuzzer harnesses (docs/reliability.md). Built only with clang:
#   CC=clang CXX=clang++ cmake -S . -B build/fuzz -G Ninja -DBIPOSE_BUILD_FUZZ=ON \
#     -DBIPOSE_BUILD_SIM=OFF -DBIPOSE_BUILD_TESTS=OFF -DBIPOSE_BUILD_BENCH=OFF
#   cmake --build build/fuzz --target bipose_fuzz -j2
#   bash scripts/fuzz.sh          (about 60 s per harness; --long for hours)
# Every harness is instrumented with -fsanitize=fuzzer,address,undefined; the
# code under test (core and runtime are header-only; train/ is recompiled here
# from bipose_train's own source list) gets the same instrumentation, so the
# rest of the build tree is untouched.
option(BIPOSE_BUILD_FUZZ "Build the libFuzzer harnesses (clang only)" OFF)
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(WARNING "bipose fuzz: libFuzzer needs clang (CXX is ${CMAKE_CXX_COMPILER_ID}); harnesses skipped. "
                  "Use a separate build dir: CC=clang CXX=clang++ cmake -S . -B build/fuzz -DBIPOSE_BUILD_FUZZ=ON")
  return()
endif()

set(BIPOSE_FUZZ_SAN "-fsanitize=address,undefined" "-fno-sanitize-recover=all" "-fno-omit-frame-pointer")

add_custom_target(bipose_fuzz)

# Instrumented copy of the training library (same sources, same include dirs).
if(TARGET bipose_train)
  get_target_property(_train_src bipose_train SOURCES)
  get_target_property(_train_dir bipose_train SOURCE_DIR)
  set(_train_abs)
  foreach(s IN LISTS _train_src)
    if(IS_ABSOLUTE "${s}")
      list(APPEND _train_abs "${s}")
    else()
      list(APPEND _train_abs "${_train_dir}/${s}")
    endif()
  endforeach()
  add_library(bipose_fuzz_train STATIC ${_train_abs})
  target_include_directories(bipose_fuzz_train PUBLIC ${_train_dir}/include)
  target_link_libraries(bipose_fuzz_train PUBLIC bipose_core)
  target_compile_features(bipose_fuzz_train PUBLIC cxx_std_17)
  target_compile_options(bipose_fuzz_train PRIVATE -g -O1 -fsanitize=fuzzer-no-link ${BIPOSE_FUZZ_SAN})
endif()

# bipose_add_fuzzer(name SOURCE file LIBS ...)
function(bipose_add_fuzzer name)
  cmake_parse_arguments(F "" "SOURCE" "LIBS" ${ARGN})
  add_executable(${name} ${F_SOURCE})
  target_link_libraries(${name} PRIVATE bipose_warnings ${F_LIBS})
  target_compile_options(${name} PRIVATE -g -O1 -fsanitize=fuzzer ${BIPOSE_FUZZ_SAN})
  target_link_options(${name} PRIVATE -fsanitize=fuzzer ${BIPOSE_FUZZ_SAN})
  add_dependencies(bipose_fuzz ${name})
endfunction()

bipose_add_fuzzer(fuzz_model_file SOURCE fuzz_model_file.cpp LIBS bipose_core bipose_runtime bipose_testkit)
if(TARGET bipose_fuzz_train)
  bipose_add_fuzzer(fuzz_bimanual_csv SOURCE fuzz_bimanual_csv.cpp LIBS bipose_fuzz_train)
  bipose_add_fuzzer(fuzz_generic_csv SOURCE fuzz_generic_csv.cpp LIBS bipose_fuzz_train)
  bipose_add_fuzzer(fuzz_cli_files SOURCE fuzz_cli_files.cpp LIBS bipose_fuzz_train)
  # The option parser of the `bipose` tool, compiled here with the harness's instrumentation.
  bipose_add_fuzzer(fuzz_cli_args SOURCE fuzz_cli_args.cpp LIBS bipose_fuzz_train)
  target_sources(fuzz_cli_args PRIVATE ${PROJECT_SOURCE_DIR}/tools/cli.cpp)
  target_include_directories(fuzz_cli_args PRIVATE ${PROJECT_SOURCE_DIR}/tools)
endif()

# Seed-corpus generator for the model-file harness (plain executable, not fuzzed):
#   build/fuzz/fuzz/make_model_corpus fuzz/corpus/model_file
add_executable(make_model_corpus make_model_corpus.cpp)
target_link_libraries(make_model_corpus PRIVATE bipose_warnings bipose_core)
target_link_libraries(make_model_corpus PRIVATE bipose_testkit)
add_dependencies(bipose_fuzz make_model_corpus)
