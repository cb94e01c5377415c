# Google Benchmark suites, one binary per topic: bench/foo_bench.cpp -> bench_foo.
# Run with --benchmark_format=json; the library is Debian's (built as debug, say so in reports).
file(GLOB CONSTELLATION_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_bench.cpp)
foreach(bench_source IN LISTS CONSTELLATION_BENCH_SOURCES)
  get_filename_component(bench_file ${bench_source} NAME_WE)
  string(REGEX REPLACE "_bench$" "" topic ${bench_file})
  add_executable(bench_${topic} ${bench_source})
  target_compile_options(bench_${topic} PRIVATE ${CONSTELLATION_WARNINGS})
  target_link_libraries(bench_${topic} PRIVATE constellation::core constellation::envs benchmark::benchmark
                                               benchmark::benchmark_main)
  target_compile_definitions(bench_${topic} PRIVATE
                             CONSTELLATION_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  set_target_properties(bench_${topic} PROPERTIES RUNTIME_OUTPUT_DIRECTORY
                                                  ${PROJECT_BINARY_DIR}/bench)
endforeach()
