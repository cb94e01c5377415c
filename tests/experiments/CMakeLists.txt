# pytest suites of the experiments package (experiments/), run with Debian's /usr/bin/python3
# against the module in <build>/python. Included by the top level only when the module target
# exists. Labels: `unit` (each file without the slow tests), `slow` (the tests marked slow).
if(NOT TARGET constellation_python)
  return()
endif()
file(GLOB CONSTELLATION_EXPERIMENT_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.py)
set(_experiments_env
    "PYTHONPATH=${PROJECT_BINARY_DIR}/python:${PROJECT_SOURCE_DIR}"
    "CONSTELLATION_PYTHONPATH=${PROJECT_BINARY_DIR}/python" "CONSTELLATION_REQUIRE_MODULE=1"
    "OMP_NUM_THREADS=1" "PYTHONDONTWRITEBYTECODE=1" ${CONSTELLATION_PYTHON_TEST_ENV})
foreach(test_file IN LISTS CONSTELLATION_EXPERIMENT_TESTS)
  get_filename_component(test_name ${test_file} NAME_WE)
  add_test(NAME experiments:${test_name}
           COMMAND /usr/bin/python3 -m pytest -q -p no:cacheprovider -m "not slow" ${test_file}
           WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(experiments:${test_name} PROPERTIES LABELS unit
                       ENVIRONMENT "${_experiments_env}")
endforeach()
add_test(NAME slow:experiments
         COMMAND /usr/bin/python3 -m pytest -q -p no:cacheprovider -m slow ${CMAKE_CURRENT_SOURCE_DIR}
         WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(slow:experiments PROPERTIES LABELS slow ENVIRONMENT "${_experiments_env}"
                     TIMEOUT 7200)
