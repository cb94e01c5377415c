# One Catch2 binary per source file under test: tests/foo_test.cpp tests core/src/foo.cpp.
# Labels: `unit` (every build, the README's test command), `slow` (hidden [.][slow] cases,
# run with `ctest -L slow`). rapidcheck seeds are pinned so that a failure reproduces.
find_package(Catch2 2 REQUIRED)
find_package(rapidcheck REQUIRED)
include(Catch)

add_library(constellation_test_support INTERFACE)
target_include_directories(constellation_test_support INTERFACE ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(constellation_test_support INTERFACE
  CONSTELLATION_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_link_libraries(constellation_test_support INTERFACE
  constellation::core constellation::verify constellation::studies constellation::envs
  Catch2::Catch2WithMain rapidcheck_catch rapidcheck)

# Each discovered case runs as `BINARY "NAME" -w NoTests`: a name filter that selects no case
# fails (Catch2 exits 2) instead of passing with "No tests ran". Catch2's discovery reads the
# names as a CMake list, so a ';' in a name split it into two CTest entries whose filters
# matched nothing, and an unbalanced '[' joined a name with the ones after it: 15 cases (of
# walk_sampler_test, censored_sampler_test, envs_layout_test, ...) never ran in any tier and
# passed. Test names must not contain ';' and must balance their brackets.
file(GLOB CONSTELLATION_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
foreach(test_source IN LISTS CONSTELLATION_TEST_SOURCES)
  get_filename_component(test_name ${test_source} NAME_WE)
  add_executable(${test_name} ${test_source})
  target_compile_options(${test_name} PRIVATE ${CONSTELLATION_WARNINGS})
  target_link_libraries(${test_name} PRIVATE constellation_test_support)
  catch_discover_tests(${test_name}
    TEST_PREFIX "${test_name}:"
    EXTRA_ARGS -w NoTests
    PROPERTIES LABELS unit ENVIRONMENT "RC_PARAMS=seed=20261213 max_success=100"
               WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  catch_discover_tests(${test_name}
    TEST_SPEC "[slow]"
    TEST_PREFIX "slow:${test_name}:"
    EXTRA_ARGS -w NoTests
    PROPERTIES LABELS slow ENVIRONMENT "RC_PARAMS=seed=20261213 max_success=1000"
               WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
endforeach()

# Command-line contract tests (exit codes, messages, JSON fields): tests/cli/*.cmake, each a
# list of tests against $<TARGET_FILE:constellation>. JSON outputs are parsed and checked by
# cli_json_test (tests/support/cli_json.cmake); error messages are matched on stderr.
include(${CMAKE_CURRENT_SOURCE_DIR}/support/cli_json.cmake)
file(GLOB CONSTELLATION_CLI_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cli/*.cmake)
foreach(cli_test IN LISTS CONSTELLATION_CLI_TESTS)
  include(${cli_test})
endforeach()

# reports/REPORT.md is scripts/report.py's output on the committed data: regenerated from a copy
# and compared byte for byte (a broken script or a stale report fails).
add_test(NAME scripts:report:reproduces
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/report_check.py
         WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(scripts:report:reproduces PROPERTIES LABELS unit TIMEOUT 600)

# Short fuzz runs over the seed corpora (fuzz/README.md), in the slow tier, when a fuzz build
# (the `fuzz` preset, clang) exists beside this one: 30 s per target, a finding fails the test.
set(CONSTELLATION_FUZZ_BUILD_DIR ${PROJECT_SOURCE_DIR}/build/fuzz CACHE PATH
    "fuzz build whose targets the slow tier runs briefly")
if(EXISTS ${CONSTELLATION_FUZZ_BUILD_DIR}/CMakeCache.txt)
  include(${PROJECT_SOURCE_DIR}/fuzz/targets.cmake)
  foreach(fuzz_target IN LISTS CONSTELLATION_FUZZ_TARGETS)
    add_test(NAME slow:fuzz:${fuzz_target}
             COMMAND ${PROJECT_SOURCE_DIR}/fuzz/run ${fuzz_target} 30 ${CONSTELLATION_FUZZ_BUILD_DIR})
    set_tests_properties(slow:fuzz:${fuzz_target} PROPERTIES LABELS slow TIMEOUT 300)
  endforeach()
endif()
