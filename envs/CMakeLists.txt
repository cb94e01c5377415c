# The Safety Gym environments on MuJoCo: constellation::envs (docs/design.md §8). Depends on
# core for RandomStream (seeded layouts) and InvalidInput only.
find_package(mujoco REQUIRED)
# Debian 12's mujocoTargets.cmake lists /usr/include/libqhull_r/ (a build-time dependency whose
# headers MuJoCo's public headers never include): keep only the include directories that exist.
get_target_property(_mujoco_includes mujoco::mujoco INTERFACE_INCLUDE_DIRECTORIES)
set(_existing "")
foreach(_dir IN LISTS _mujoco_includes)
  if(EXISTS "${_dir}")
    list(APPEND _existing "${_dir}")
  endif()
endforeach()
set_target_properties(mujoco::mujoco PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${_existing}")

# The original robot models are compiled into the library (no runtime path to datasets/).
set(_models ${PROJECT_SOURCE_DIR}/datasets/safety-gym)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS
             ${_models}/point.xml ${_models}/car.xml ${_models}/doggo.xml)
file(READ ${_models}/point.xml CONSTELLATION_POINT_XML)
file(READ ${_models}/car.xml CONSTELLATION_CAR_XML)
file(READ ${_models}/doggo.xml CONSTELLATION_DOGGO_XML)
configure_file(src/robot_models.inc.in ${CMAKE_CURRENT_BINARY_DIR}/generated/robot_models.inc @ONLY)

file(GLOB CONSTELLATION_ENVS_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(constellation_envs STATIC ${CONSTELLATION_ENVS_SOURCES})
add_library(constellation::envs ALIAS constellation_envs)
target_include_directories(constellation_envs PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
                                              PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/generated)
target_compile_features(constellation_envs PUBLIC cxx_std_20)
target_compile_options(constellation_envs PRIVATE ${CONSTELLATION_WARNINGS})
target_link_libraries(constellation_envs PUBLIC constellation::core mujoco::mujoco PRIVATE
                                                                            OpenMP::OpenMP_CXX)
set_target_properties(constellation_envs PROPERTIES POSITION_INDEPENDENT_CODE ON)
