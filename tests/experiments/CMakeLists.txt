# The paper's experiments end to end: demonstrations -> training ->
# Simbody reproductions -> metrics.json, then the goal rows of
# tools/experiments/report.cpp are checked (check_goals.py) and the C++
# measurements cross-checked with numpy (check_metrics.py). About 1 minute of wall time;
# runs in parallel with the other suites.
if(TARGET bipose AND BIPOSE_BUILD_SIM)
  set(dir ${CMAKE_CURRENT_BINARY_DIR}/run)
  add_test(NAME experiments:goals
           COMMAND sh -c "$<TARGET_FILE:bipose> experiments -o ${dir} && ${BIPOSE_DEBIAN_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/check_goals.py ${dir}/metrics.json && ${BIPOSE_DEBIAN_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/check_metrics.py ${dir}")
  set_tests_properties(experiments:goals PROPERTIES TIMEOUT 900 LABELS experiments)
  # Every default in closed loop (demos, train with no option, sim with no
  # order option and with the other order), four seeds; about 50 s.
  add_test(NAME experiments:defaults
           COMMAND ${BIPOSE_DEBIAN_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/check_defaults.py $<TARGET_FILE:bipose> ${CMAKE_CURRENT_BINARY_DIR}/defaults)
  set_tests_properties(experiments:defaults PROPERTIES TIMEOUT 600 LABELS experiments)
endif()
