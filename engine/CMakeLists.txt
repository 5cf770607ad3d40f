# Library targets follow the data flow of DESIGN.md section 1: the physics core
# links no JSON or HDF5; specs and files sit in their own libraries; the scene
# library ties them together for the CLI, the server, the tests and bench/.

function(tube_library name)
  cmake_parse_arguments(ARG "" "" "DIRS;DEPS" ${ARGN})
  set(srcs "")
  foreach(d ${ARG_DIRS})
    file(GLOB s CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${d}/*.cpp)
    list(APPEND srcs ${s})
  endforeach()
  list(FILTER srcs EXCLUDE REGEX "/spec/run_kinds\\.cpp$")
  if(NOT srcs)
    return()
  endif()
  add_library(${name} STATIC ${srcs})
  target_include_directories(${name} PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(${name} PUBLIC Eigen3::Eigen ${ARG_DEPS})
endfunction()

# The run-kind table (spec/run_kinds.hpp): plain data, no JSON, so that the
# physics core's observers, the spec library and the server share it.
add_library(tube_run_kinds STATIC ${CMAKE_CURRENT_SOURCE_DIR}/spec/run_kinds.cpp)
target_include_directories(tube_run_kinds PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})

# Shapes and exact mass properties.
tube_library(tube_geometry DIRS geometry)
# Pure feature distance kernels.
tube_library(tube_collision DIRS collision)
# Bodies, laws, neighbour lists, the World step, walls, observers.
tube_library(tube_core DIRS body law world loading observe
             DEPS tube_geometry tube_collision tube_quantities tube_run_kinds OpenMP::OpenMP_CXX)
# Run specs parsed and validated against schemas/ (valijson).
tube_library(tube_spec DIRS spec DEPS tube_geometry tube_run_kinds nlohmann_json::nlohmann_json tube_schemas)
# NDJSON sink, HDF5 result files.
tube_library(tube_io DIRS io DEPS nlohmann_json::nlohmann_json ${HDF5_C_LIBRARIES})
if(TARGET tube_io)
  target_include_directories(tube_io PUBLIC ${HDF5_INCLUDE_DIRS})
  target_compile_definitions(tube_io PUBLIC ${HDF5_DEFINITIONS})
endif()
# Scene builders and run drivers.
tube_library(tube_scene DIRS scene DEPS tube_core tube_spec tube_io)
if(TARGET tube_scene)
  target_compile_definitions(tube_scene PRIVATE TUBE_VERSION="${PROJECT_VERSION}")
  target_include_directories(tube_scene PRIVATE ${TUBE_GENERATED_DIR})
  add_dependencies(tube_scene tube_git_revision)
  # The engine CLI (thin main).
  add_executable(dem cli/main.cpp)
  target_link_libraries(dem PRIVATE tube_scene)
endif()
