# pytest over the package in the build tree (python/tests/*.py). BIPOSE_CLI: the
# command line the tests compare with; BIPOSE_SOURCE_DIR: for docs/python.md.
if(TARGET bipose)
  add_test(NAME python:pytest
           COMMAND ${Python_EXECUTABLE} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR})
  set_tests_properties(python:pytest PROPERTIES
    TIMEOUT 120
    ENVIRONMENT "PYTHONPATH=${PROJECT_BINARY_DIR}/python;BIPOSE_CLI=$<TARGET_FILE:bipose>;BIPOSE_SOURCE_DIR=${PROJECT_SOURCE_DIR}")
endif()
