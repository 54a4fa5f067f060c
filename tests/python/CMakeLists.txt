# Tests of the Python package ptsim (engine/python): pytest (Debian's python3-pytest) under
# /usr/bin/python3, one CTest test per file, with build/python on PYTHONPATH and the built ptsim
# program (PTSIM_EXECUTABLE) for the comparisons with the command line.
if(NOT TARGET ptsim_python_core)
  return()  # PTSIM_BUILD_PYTHON=OFF
endif()

set(PTSIM_PYTHON_TEST_ENV
    PYTHONPATH=${PROJECT_BINARY_DIR}/python:${CMAKE_CURRENT_SOURCE_DIR}
    PTSIM_EXECUTABLE=$<TARGET_FILE:ptsim>
    PTSIM_SOURCE_DIR=${PROJECT_SOURCE_DIR}
    MPLBACKEND=Agg)
foreach(name design run sweep_and_readers interrupt export)
  add_test(NAME python_${name}
           COMMAND ${Python3_EXECUTABLE} -m pytest -q -p no:cacheprovider
                   ${CMAKE_CURRENT_SOURCE_DIR}/test_${name}.py
           WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
  set_tests_properties(python_${name} PROPERTIES ENVIRONMENT "${PTSIM_PYTHON_TEST_ENV}" TIMEOUT 600)
endforeach()

add_test(NAME python_example_tolerance_study
         COMMAND ${Python3_EXECUTABLE} -m pytest -q -p no:cacheprovider
                 ${CMAKE_CURRENT_SOURCE_DIR}/test_example.py
         WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
set_tests_properties(python_example_tolerance_study PROPERTIES
                     ENVIRONMENT "${PTSIM_PYTHON_TEST_ENV}" TIMEOUT 600)
