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

# The units and meanings of history columns and summary fields (quantities.json),
# as tables for the engine (its drivers label their columns from them), the server
# and the tests; no JSON library needed.
set(TUBE_QUANTITIES_CPP ${CMAKE_CURRENT_BINARY_DIR}/quantities_table.cpp)
add_custom_command(
  OUTPUT ${TUBE_QUANTITIES_CPP}
  COMMAND ${CMAKE_COMMAND} -DIN=${CMAKE_CURRENT_SOURCE_DIR}/quantities.json -DOUT=${TUBE_QUANTITIES_CPP}
          -P ${CMAKE_CURRENT_SOURCE_DIR}/quantities.cmake
  DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/quantities.json ${CMAKE_CURRENT_SOURCE_DIR}/quantities.cmake
  COMMENT "Tabulating schemas/quantities.json")
add_library(tube_quantities STATIC ${TUBE_QUANTITIES_CPP} ${CMAKE_CURRENT_SOURCE_DIR}/quantities.cpp)
target_include_directories(tube_quantities PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
