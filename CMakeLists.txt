cmake_minimum_required(VERSION 3.21)
project(constellation VERSION 0.1.0 LANGUAGES CXX
        DESCRIPTION "Censored sampling of Gaussian policies under ReLU cost networks with star sets")

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(CONSTELLATION_BUILD_TESTS "Build the Catch2 tests" ${PROJECT_IS_TOP_LEVEL})
option(CONSTELLATION_BUILD_BENCH "Build the Google Benchmark suites" ${PROJECT_IS_TOP_LEVEL})
option(CONSTELLATION_SANITIZE "Build with address and undefined-behaviour sanitizers" OFF)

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

if(CONSTELLATION_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

set(CONSTELLATION_WARNINGS -Wall -Wextra -Wpedantic -Wno-maybe-uninitialized)

add_subdirectory(core)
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

feature_summary(WHAT ALL)
