# pytest over the package in the build tree (python/tests/*.py). BIPOSE_CLI: the
# command line the tests compare with; BIPOSE_SOURCE_DIR: for docs/python.md.
if(TARGET bipose)
  add_test(NAME python:pytest
           COMMAND ${Python_EXECUTABLE} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR})
  set_tests_properties(python:pytest PROPERTIES
    TIMEOUT 120
    ENVIRONMENT "PYTHONPATH=${PROJECT_BINARY_DIR}/python;BIPOSE_CLI=$<TARGET_FILE:bipose>;BIPOSE_SOURCE_DIR=${PROJECT_SOURCE_DIR}")
endif()

# The package as pip builds it (pip install --no-build-isolation ./python, README), from
# this build tree's module: skipped (77) without pip, setuptools or wheel.
add_test(NAME python:pip-wheel
         COMMAND ${Python_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/pip_check.py ${PROJECT_SOURCE_DIR} ${PROJECT_BINARY_DIR})
set_tests_properties(python:pip-wheel PROPERTIES TIMEOUT 300 SKIP_RETURN_CODE 77 DEPENDS python:pytest)
