cmake_minimum_required(VERSION 3.21)
project(constellation VERSION 0.1.0 LANGUAGES CXX
        DESCRIPTION "Censored sampling of Gaussian policies under ReLU cost networks with star sets")

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(CONSTELLATION_BUILD_TESTS "Build the Catch2 tests" ${PROJECT_IS_TOP_LEVEL})
option(CONSTELLATION_BUILD_BENCH "Build the Google Benchmark suites" ${PROJECT_IS_TOP_LEVEL})
option(CONSTELLATION_SANITIZE "Build with address and undefined-behaviour sanitizers" OFF)
option(CONSTELLATION_BUILD_PYTHON "Build the Python module (pybind11)" ON)
option(CONSTELLATION_SANITIZE_THREAD "Build with ThreadSanitizer (clang + libomp: the tsan preset)" OFF)
option(CONSTELLATION_BUILD_FUZZ "Build the libFuzzer targets in fuzz/ (clang: the fuzz preset)" OFF)

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(FeatureSummary)

# Every dependency is a Debian 12 package (scripts/setup installs them). Version floors match
# Debian 12: Eigen 3.4, fmt 9, CLI11 2.1, nlohmann_json 3.11, Boost 1.74, GLPK 5.0.
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(OpenMP REQUIRED COMPONENTS CXX)
find_package(fmt 9 REQUIRED)
find_package(CLI11 2 REQUIRED)
find_package(nlohmann_json 3.11 REQUIRED)
find_package(Boost 1.74 REQUIRED)
find_package(GLPK REQUIRED)
find_package(Random123 REQUIRED)

# -fno-sanitize-recover: a UBSan report ends the process (a non-zero exit fails its test), so
# that nothing passes with a report buried in the log; ASan always stops at its first report.
# GCC's `undefined` leaves out float-cast-overflow (a double out of an integer's range is UB);
# clang's includes it.
if(CONSTELLATION_SANITIZE)
  add_compile_options(-fsanitize=address,undefined,float-cast-overflow -fno-sanitize-recover=all
                      -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined,float-cast-overflow)
endif()
# ThreadSanitizer sees through OpenMP only with LLVM's libomp and its Archer tool (libarcher,
# loaded by OMP_TOOL_LIBRARIES): GCC's libgomp synchronises with futexes TSan cannot see.
if(CONSTELLATION_SANITIZE_THREAD)
  add_compile_options(-fsanitize=thread -fno-omit-frame-pointer)
  add_link_options(-fsanitize=thread)
endif()
# Every library is instrumented for coverage-guided fuzzing and checked by ASan and UBSan; the
# fuzz targets themselves link libFuzzer's main (fuzz/CMakeLists.txt).
if(CONSTELLATION_BUILD_FUZZ)
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=all
                      -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

# The Python module is a shared object that links the static libraries: compile them as PIC.
if(CONSTELLATION_BUILD_PYTHON)
  set(CMAKE_POSITION_INDEPENDENT_CODE ON)
endif()

set(CONSTELLATION_WARNINGS -Wall -Wextra -Wpedantic)
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")  # clang (fuzz, tsan presets) has no such warning
  list(APPEND CONSTELLATION_WARNINGS -Wno-maybe-uninitialized)
endif()

add_subdirectory(core)
add_subdirectory(envs)
add_subdirectory(verify)
add_subdirectory(studies)
add_subdirectory(app)

if(CONSTELLATION_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(CONSTELLATION_BUILD_BENCH)
  find_package(benchmark 1.7 REQUIRED)
  add_subdirectory(bench)
endif()

# After tests and bench: the module registers its pytest suite and the C++ side of its overhead
# benchmark.
if(CONSTELLATION_BUILD_PYTHON)
  add_subdirectory(python)
endif()
if(CONSTELLATION_BUILD_TESTS AND TARGET constellation_python)  # experiments' pytest suites
  add_subdirectory(tests/experiments)
endif()

if(CONSTELLATION_BUILD_FUZZ)
  add_subdirectory(fuzz)
endif()

feature_summary(WHAT ALL)
