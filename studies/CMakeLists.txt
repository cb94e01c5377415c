# The benchmark studies behind reports/REPORT.md (docs/design.md §8): a library used by the
# `constellation study-complexity` subcommand (app/cmd_study.cpp) and by the tests. It links
# core only: app -> {verify, studies} -> core.
file(GLOB CONSTELLATION_STUDIES_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(constellation_studies STATIC ${CONSTELLATION_STUDIES_SOURCES})
add_library(constellation::studies ALIAS constellation_studies)
target_include_directories(constellation_studies PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_compile_options(constellation_studies PRIVATE ${CONSTELLATION_WARNINGS})
target_link_libraries(constellation_studies PUBLIC constellation::core)
