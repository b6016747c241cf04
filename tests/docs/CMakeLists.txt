# The generated pages are not older than the code they describe
# (scripts/generated_docs.py: their revision stamps against git history).
add_test(NAME docs:generated
         COMMAND ${BIPOSE_DEBIAN_PYTHON} ${PROJECT_SOURCE_DIR}/scripts/generated_docs.py --check)
set_tests_properties(docs:generated PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 60)

# docs/real-data.md's commands run with the built tool, and what it shows as their
# output is what they print (tests/docs/run_walkthrough.py); skipped without the real data.
add_test(NAME docs:real-data
         COMMAND ${BIPOSE_DEBIAN_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/run_walkthrough.py ${PROJECT_BINARY_DIR}
                 ${PROJECT_SOURCE_DIR}/docs/real-data.md)
set_tests_properties(docs:real-data PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 120)
