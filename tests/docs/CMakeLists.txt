# The generated pages are not older than the code they describe
# (scripts/generated_docs.py: their revision stamps against git history).
add_test(NAME docs:generated
         COMMAND ${BIPOSE_DEBIAN_PYTHON} ${PROJECT_SOURCE_DIR}/scripts/generated_docs.py --check)
set_tests_properties(docs:generated PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 60)
