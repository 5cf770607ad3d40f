# The JSON Schemas are compiled into the binaries, so `dem` and the server never
# depend on where the source tree is. The same files are served by the server.
file(GLOB TUBE_SCHEMA_FILES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.schema.json)
set(TUBE_SCHEMA_CPP ${CMAKE_CURRENT_BINARY_DIR}/embedded_schemas.cpp)
add_custom_command(
  OUTPUT ${TUBE_SCHEMA_CPP}
  COMMAND ${CMAKE_COMMAND} -DOUT=${TUBE_SCHEMA_CPP} -DDIR=${CMAKE_CURRENT_SOURCE_DIR}
          -P ${CMAKE_CURRENT_SOURCE_DIR}/embed.cmake
  DEPENDS ${TUBE_SCHEMA_FILES} ${CMAKE_CURRENT_SOURCE_DIR}/embed.cmake
  COMMENT "Embedding JSON Schemas")
add_library(tube_schemas STATIC ${TUBE_SCHEMA_CPP})
target_include_directories(tube_schemas PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
