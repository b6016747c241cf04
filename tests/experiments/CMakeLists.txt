# The paper's experiments end to end (issue 6): demonstrations -> training ->
# Simbody reproductions -> metrics.json, then the goals of GOALS in
# tools/scripts/experiments.py are checked. About 1 minute of wall time;
# runs in parallel with the other suites.
if(TARGET bipose AND BIPOSE_BUILD_SIM)
  find_program(BIPOSE_DEBIAN_PYTHON NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH)
  if(NOT BIPOSE_DEBIAN_PYTHON)
    find_program(BIPOSE_DEBIAN_PYTHON python3 REQUIRED)
  endif()
  set(dir ${CMAKE_CURRENT_BINARY_DIR}/run)
  add_test(NAME experiments:goals
           COMMAND sh -c "$<TARGET_FILE:bipose> experiments -o ${dir} && ${BIPOSE_DEBIAN_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/check_goals.py ${dir}/metrics.json")
  set_tests_properties(experiments:goals PROPERTIES TIMEOUT 900 LABELS experiments)
endif()
