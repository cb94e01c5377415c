# The library: one target, constellation::core. Sources are globbed so that adding a module (a
# header in include/constellation, a source in src) touches no build file.
file(GLOB CONSTELLATION_CORE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)

# Build facts that every JSON output carries (docs/design.md §7: schema, git, compiler).
# The git revision is read at build time (cmake/git_revision.cmake), the rest at configure time.
add_custom_target(constellation_git_revision
  COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${PROJECT_SOURCE_DIR}
          -DOUT=${CMAKE_CURRENT_BINARY_DIR}/generated/git_revision.inc
          -P ${PROJECT_SOURCE_DIR}/cmake/git_revision.cmake
  BYPRODUCTS ${CMAKE_CURRENT_BINARY_DIR}/generated/git_revision.inc
  COMMENT "git revision" VERBATIM)
configure_file(src/build_info.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/build_info.cpp @ONLY)

add_library(constellation_core STATIC ${CONSTELLATION_CORE_SOURCES}
                                      ${CMAKE_CURRENT_BINARY_DIR}/build_info.cpp)
add_library(constellation::core ALIAS constellation_core)
add_dependencies(constellation_core constellation_git_revision)
set_source_files_properties(${CMAKE_CURRENT_BINARY_DIR}/build_info.cpp PROPERTIES
  OBJECT_DEPENDS ${CMAKE_CURRENT_BINARY_DIR}/generated/git_revision.inc)
target_include_directories(constellation_core PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/generated)
target_include_directories(constellation_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_compile_features(constellation_core PUBLIC cxx_std_20)
target_compile_options(constellation_core PRIVATE ${CONSTELLATION_WARNINGS})
# Eigen must not spawn its own threads inside our OpenMP regions.
target_compile_definitions(constellation_core PUBLIC EIGEN_DONT_PARALLELIZE)
target_link_libraries(constellation_core
  PUBLIC Eigen3::Eigen fmt::fmt nlohmann_json::nlohmann_json OpenMP::OpenMP_CXX
         Random123::Random123 Boost::headers
  PRIVATE GLPK::GLPK)
