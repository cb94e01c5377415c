# The statistical verification study (docs/design.md §6, verify/README.md): a library used by the
# `constellation verify` subcommand (app/cmd_verify.cpp) and by the tests.
file(GLOB CONSTELLATION_VERIFY_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(constellation_verify STATIC ${CONSTELLATION_VERIFY_SOURCES})
add_library(constellation::verify ALIAS constellation_verify)
target_include_directories(constellation_verify PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_compile_options(constellation_verify PRIVATE ${CONSTELLATION_WARNINGS})
target_link_libraries(constellation_verify PUBLIC constellation::core)
