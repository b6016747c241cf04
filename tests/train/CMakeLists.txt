# Training tests: library steps, bad input, EM cross-check,
# pbdlib conformance (skips without ../shared), CLI end to end.
if(TARGET bipose_train)
  bipose_add_test(test_train
    SOURCES test_input.cpp test_preprocess.cpp test_em.cpp test_conformance.cpp test_cli.cpp test_generic_quat.cpp test_relevance.cpp test_signs.cpp test_real_data.cpp test_align.cpp
            test_hostile_files.cpp test_hostile_readers.cpp test_hostile_models.cpp test_hostile_options.cpp
            test_any_range.cpp runtime_runs.cpp
    LIBS bipose_train)
  target_include_directories(test_train PRIVATE ${CMAKE_CURRENT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/tests/core)
  if(TARGET bipose)
    add_dependencies(test_train bipose)
  endif()
endif()
