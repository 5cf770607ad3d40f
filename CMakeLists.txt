cmake_minimum_required(VERSION 3.25)
project(tube_dem VERSION 0.1.0 LANGUAGES C CXX)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

option(TUBE_WERROR "Treat warnings as errors" OFF)
option(TUBE_NATIVE "Optimise for the build machine's CPU (-march=native)" ON)

# -ffp-contract=off: no fused multiply-add reassociation, so results are the same
# bits whatever the optimiser decides (determinism is a tested property).
add_compile_options(-Wall -Wextra -ffp-contract=off)
if(TUBE_WERROR)
  add_compile_options(-Werror)
endif()
if(TUBE_NATIVE)
  add_compile_options(-march=native)
endif()

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(OpenMP REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(HDF5 REQUIRED COMPONENTS C)
# GoogleTest only for the tests: serving (scripts/run.sh) builds without it.
find_package(GTest)

find_package(Threads REQUIRED)

# The git revision, refreshed at every build (cmake/git_revision.cmake).
set(TUBE_GENERATED_DIR ${CMAKE_BINARY_DIR}/generated)
add_custom_target(tube_git_revision
  COMMAND ${CMAKE_COMMAND} -DSRC=${CMAKE_SOURCE_DIR} -DOUT=${TUBE_GENERATED_DIR}/git_revision.hpp
          -P ${CMAKE_SOURCE_DIR}/cmake/git_revision.cmake
  BYPRODUCTS ${TUBE_GENERATED_DIR}/git_revision.hpp
  COMMENT "git revision" VERBATIM)

add_subdirectory(engine)
add_subdirectory(schemas)
# The REST job service (dem-server) and its client (demctl), DESIGN.md sections 5-7.
option(TUBE_SERVICE "Build the job service (server/, client/)" ON)
foreach(dir server client)
  if(TUBE_SERVICE AND EXISTS ${CMAKE_SOURCE_DIR}/${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()

enable_testing()
if(GTest_FOUND)
  add_subdirectory(tests)
else()
  message(STATUS "GoogleTest not found: the tests are not built (scripts/test.sh installs it)")
endif()
add_subdirectory(bench)
