# The command line's own promises: every subcommand's --help lists each option
# its parser reads, with a default (tests/tools/check_help.py).
if(TARGET bipose)
  add_test(NAME tools:help
           COMMAND ${BIPOSE_DEBIAN_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/check_help.py $<TARGET_FILE:bipose>
                   ${PROJECT_SOURCE_DIR}/tools)
  set_tests_properties(tools:help PROPERTIES TIMEOUT 60)
endif()
