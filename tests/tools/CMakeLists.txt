# The command line's own promises: every subcommand's --help lists each option
# its parser reads, with a default (tests/tools/check_help.py).
if(TARGET bipose)
  add_test(NAME tools:help
           COMMAND ${BIPOSE_DEBIAN_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/check_help.py $<TARGET_FILE:bipose>
                   ${PROJECT_SOURCE_DIR}/tools)
  set_tests_properties(tools:help PROPERTIES TIMEOUT 60)
  # Every printed default reads back as the default (tests/tools/check_help_defaults.py; about 20 s).
  add_test(NAME tools:help-defaults
           COMMAND ${BIPOSE_DEBIAN_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/check_help_defaults.py $<TARGET_FILE:bipose>
                   ${CMAKE_CURRENT_BINARY_DIR}/help_defaults)
  set_tests_properties(tools:help-defaults PROPERTIES TIMEOUT 300 SKIP_RETURN_CODE 77)
endif()
# scripts/gen-target-data.sh runs: the factory model it generates is the
# committed one byte for byte; the replay pipeline (demos, train, export, trace)
# runs to the end, its output compared only for the record (the committed replay
# model and trace are a snapshot the gates are calibrated on). make_target_data
# computes what `bipose` does not: the replay trace and the factory model.
if(TARGET bipose_train)
  add_executable(make_target_data make_target_data.cpp)
  target_link_libraries(make_target_data PRIVATE bipose_warnings bipose_train bipose_runtime bipose_testkit)
  if(TARGET bipose)
    add_test(NAME tools:target-data:factory
             COMMAND bash ${PROJECT_SOURCE_DIR}/scripts/gen-target-data.sh --check --only factory ${PROJECT_BINARY_DIR})
    add_test(NAME tools:target-data:replay
             COMMAND bash ${PROJECT_SOURCE_DIR}/scripts/gen-target-data.sh --dry-run --only replay ${PROJECT_BINARY_DIR})
    set_tests_properties(tools:target-data:factory tools:target-data:replay
                         PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 120)
  endif()
endif()
