# The Python module `constellation` (pybind11): python/README.md documents it. The target is
# constellation_python (the name `constellation` is the CLI's); the module lands in
# <build>/python/, so `PYTHONPATH=<build>/python /usr/bin/python3 -c "import constellation"`
# works from the build tree. Debian's interpreter is /usr/bin/python3 (its numpy, torch and
# pytest are Debian packages); another python3 first on PATH is ignored.
if(CONSTELLATION_SANITIZE)
  message(STATUS "Python module: skipped in a sanitizer build (ASan would need LD_PRELOAD)")
  return()
endif()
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
