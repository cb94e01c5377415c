# libFuzzer targets (fuzz/README.md), built by the `fuzz` preset with clang: every library of
# the build is compiled with -fsanitize=fuzzer-no-link,address,undefined (top-level
# CMakeLists.txt), each target here links libFuzzer's main. One target per reader of outside
# data and per numerical entry point behind them.
include(${CMAKE_CURRENT_SOURCE_DIR}/targets.cmake)
foreach(target IN LISTS CONSTELLATION_FUZZ_TARGETS)
  add_executable(${target} ${target}.cpp)
  target_compile_options(${target} PRIVATE ${CONSTELLATION_WARNINGS})
  target_link_options(${target} PRIVATE -fsanitize=fuzzer)
  target_link_libraries(${target} PRIVATE constellation::core)
  target_compile_definitions(${target} PRIVATE
    CONSTELLATION_QUERY_DIR="${PROJECT_SOURCE_DIR}/datasets/queries")
  set_target_properties(${target} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/fuzz)
endforeach()
add_custom_target(fuzz_all DEPENDS ${CONSTELLATION_FUZZ_TARGETS})
