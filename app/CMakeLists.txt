# The command-line tool: one binary, one source per subcommand (each registers itself). It sits
# on top of the build graph: app -> {verify, studies} -> core, never the other way.
file(GLOB CONSTELLATION_APP_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_executable(constellation ${CONSTELLATION_APP_SOURCES})
target_compile_options(constellation PRIVATE ${CONSTELLATION_WARNINGS})
target_link_libraries(constellation PRIVATE constellation::core constellation::verify
                      constellation::studies CLI11::CLI11)
set_target_properties(constellation PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
