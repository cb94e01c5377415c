# The Python module `constellation` (pybind11): python/README.md documents it. The target is
# constellation_python (the name `constellation` is the CLI's); the module lands in
# <build>/python/, so `PYTHONPATH=<build>/python /usr/bin/python3 -c "import constellation"`
# works from the build tree. Debian's interpreter is /usr/bin/python3 (its numpy, torch and
# pytest are Debian packages); another python3 first on PATH is ignored.
# In an ASan build (the asan preset) the module is instrumented too and its tests run Debian's
# uninstrumented interpreter with the ASan runtime preloaded (it must be the first library
# loaded), and libstdc++ right after it: ASan resolves the real __cxa_throw when it starts, and
# python3 does not link libstdc++, so without it the first C++ throw aborts in ASan's
# interceptor. CONSTELLATION_PYTHON_TEST_ENV carries that to the pytest suites here and in
# tests/experiments. Leak detection is off there only: CPython and numpy keep interned objects
# and arenas until exit, which LSan would report as leaks that are not ours. The C++ tests keep it.
set(CONSTELLATION_PYTHON_TEST_ENV "")
if(CONSTELLATION_SANITIZE)
  execute_process(COMMAND ${CMAKE_CXX_COMPILER} -print-file-name=libasan.so
                  OUTPUT_VARIABLE _asan_runtime OUTPUT_STRIP_TRAILING_WHITESPACE)
  execute_process(COMMAND ${CMAKE_CXX_COMPILER} -print-file-name=libstdc++.so.6
                  OUTPUT_VARIABLE _cxx_runtime OUTPUT_STRIP_TRAILING_WHITESPACE)
  foreach(_runtime IN ITEMS "${_asan_runtime}" "${_cxx_runtime}")
    if(NOT IS_ABSOLUTE "${_runtime}" OR NOT EXISTS "${_runtime}")
      message(FATAL_ERROR "ASan build: a runtime to preload for the Python tests is missing "
                          "(${CMAKE_CXX_COMPILER} -print-file-name: ${_runtime})")
    endif()
  endforeach()
  set(CONSTELLATION_PYTHON_TEST_ENV
      "LD_PRELOAD=${_asan_runtime} ${_cxx_runtime}"
      "ASAN_OPTIONS=detect_leaks=0:abort_on_error=1:strict_string_checks=1")
  message(STATUS "Python module: ASan build, tests preload ${_asan_runtime}")
endif()
set(CONSTELLATION_PYTHON_TEST_ENV "${CONSTELLATION_PYTHON_TEST_ENV}" PARENT_SCOPE)
if(NOT DEFINED Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python3_EXECUTABLE /usr/bin/python3)
endif()
find_package(Python3 REQUIRED COMPONENTS Interpreter Development)
find_package(pybind11 2.6 CONFIG REQUIRED)

set(CONSTELLATION_PYTHON_SOURCES
    src/module.cpp src/arrays.cpp src/options.cpp src/network_binding.cpp src/censor_binding.cpp
    src/linear_layer_binding.cpp src/prob_binding.cpp src/vec_env_binding.cpp)
pybind11_add_module(constellation_python MODULE ${CONSTELLATION_PYTHON_SOURCES})
target_compile_options(constellation_python PRIVATE ${CONSTELLATION_WARNINGS})
target_link_libraries(constellation_python PRIVATE constellation::core constellation::envs)
set_target_properties(constellation_python PROPERTIES
  OUTPUT_NAME constellation
  LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/python)

# pytest suite (tests/python), label unit. pytest exits 5 when it collected no test: that is a
# failure here, as every other non-zero exit (CTest never passes vacuously).
if(CONSTELLATION_BUILD_TESTS)
  add_executable(vec_env_reference ${PROJECT_SOURCE_DIR}/tests/python/vec_env_reference.cpp)
  target_compile_options(vec_env_reference PRIVATE ${CONSTELLATION_WARNINGS})
  target_link_libraries(vec_env_reference PRIVATE constellation::envs)
  set_target_properties(vec_env_reference PROPERTIES RUNTIME_OUTPUT_DIRECTORY
                                                     ${PROJECT_BINARY_DIR}/tests/python)
  file(GLOB CONSTELLATION_PYTHON_TESTS CONFIGURE_DEPENDS
       ${PROJECT_SOURCE_DIR}/tests/python/test_*.py)
  foreach(test_file IN LISTS CONSTELLATION_PYTHON_TESTS)
    get_filename_component(test_name ${test_file} NAME_WE)
    add_test(NAME python:${test_name}
             COMMAND ${Python3_EXECUTABLE} -m pytest -q -p no:cacheprovider ${test_file}
             WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
    set_tests_properties(python:${test_name} PROPERTIES
      LABELS unit
      ENVIRONMENT "PYTHONPATH=${PROJECT_BINARY_DIR}/python;CONSTELLATION_CLI=$<TARGET_FILE:constellation>;CONSTELLATION_VEC_ENV_REFERENCE=$<TARGET_FILE:vec_env_reference>;PYTHONDONTWRITEBYTECODE=1")
    if(CONSTELLATION_PYTHON_TEST_ENV)
      set_property(TEST python:${test_name} APPEND PROPERTY ENVIRONMENT
                   ${CONSTELLATION_PYTHON_TEST_ENV})
    endif()
  endforeach()
endif()

# The C++ side of the Python-overhead measurement (bench/python_overhead.cpp, Google
# Benchmark): the same VecEnv.step and censor calls without Python; bench/python_overhead.py
# times the Python calls and reports the ratio.
if(CONSTELLATION_BUILD_BENCH)
  add_executable(bench_python_overhead ${PROJECT_SOURCE_DIR}/bench/python_overhead.cpp)
  target_compile_options(bench_python_overhead PRIVATE ${CONSTELLATION_WARNINGS})
  target_link_libraries(bench_python_overhead PRIVATE constellation::core constellation::envs
                                                      benchmark::benchmark)
  target_compile_definitions(bench_python_overhead PRIVATE
                             CONSTELLATION_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  set_target_properties(bench_python_overhead PROPERTIES RUNTIME_OUTPUT_DIRECTORY
                                                         ${PROJECT_BINARY_DIR}/bench)
endif()
