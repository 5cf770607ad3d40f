# libFuzzer harnesses (issue 17, item 9), a project of its own: built with clang
# into <build>/fuzz by the ctest fixture fuzz_build (tests/fuzz/build.cmake), so
# the main build keeps its compiler and its speed. Only the sources the three
# targets need are compiled here, instrumented for coverage (libFuzzer),
# AddressSanitizer and UndefinedBehaviorSanitizer:
#   fuzz_spec    run-spec JSON text -> parse_spec (engine/spec)
#   fuzz_ingest  a child's NDJSON stdout -> NdjsonIngest -> the SQLite run store
#   fuzz_http    raw HTTP requests -> httplib's request parsing -> the API's routes,
#                in process (no sockets), on a real store in a temporary folder
cmake_minimum_required(VERSION 3.25)
project(tube_fuzz LANGUAGES C CXX)
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(TUBE ${CMAKE_CURRENT_SOURCE_DIR}/../..)

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(nlohmann_json 3 REQUIRED)
find_package(HDF5 REQUIRED COMPONENTS C)
find_package(SQLite3 REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
find_package(OpenSSL REQUIRED)  # guarded_server.cpp (HTTPS)

set(SAN -fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
add_compile_options(-O1 -g -ffp-contract=off ${SAN} -fsanitize=fuzzer-no-link)
add_link_options(${SAN})

# What the main build generates: the embedded schemas, the quantities table, the
# SQL migrations and the OpenAPI document.
set(GEN ${CMAKE_CURRENT_BINARY_DIR}/gen)
file(GLOB schema_files ${TUBE}/schemas/*.schema.json)
add_custom_command(OUTPUT ${GEN}/embedded_schemas.cpp
  COMMAND ${CMAKE_COMMAND} -DOUT=${GEN}/embedded_schemas.cpp -DDIR=${TUBE}/schemas -P ${TUBE}/schemas/embed.cmake
  DEPENDS ${schema_files} ${TUBE}/schemas/embed.cmake)
add_custom_command(OUTPUT ${GEN}/quantities_table.cpp
  COMMAND ${CMAKE_COMMAND} -DIN=${TUBE}/schemas/quantities.json -DOUT=${GEN}/quantities_table.cpp
          -P ${TUBE}/schemas/quantities.cmake
  DEPENDS ${TUBE}/schemas/quantities.json ${TUBE}/schemas/quantities.cmake)
file(GLOB sql_files ${TUBE}/schemas/migrations/*.sql)
add_custom_command(OUTPUT ${GEN}/embedded.cpp
  COMMAND ${CMAKE_COMMAND} -DOUT=${GEN}/embedded.cpp -DDIR=${TUBE}/schemas/migrations
          -DOPENAPI=${TUBE}/schemas/openapi.json -P ${TUBE}/server/embed_sql.cmake
  DEPENDS ${sql_files} ${TUBE}/schemas/openapi.json ${TUBE}/server/embed_sql.cmake)

file(GLOB spec_src ${TUBE}/engine/spec/*.cpp ${TUBE}/engine/geometry/*.cpp)
add_library(fuzz_spec_lib STATIC ${spec_src} ${GEN}/embedded_schemas.cpp)
target_include_directories(fuzz_spec_lib PUBLIC ${TUBE}/engine ${TUBE}/schemas)
target_link_libraries(fuzz_spec_lib PUBLIC Eigen3::Eigen nlohmann_json::nlohmann_json)

file(GLOB io_src ${TUBE}/engine/io/*.cpp)
file(GLOB server_src ${TUBE}/server/*.cpp)
list(FILTER server_src EXCLUDE REGEX "/main\\.cpp$")
add_library(fuzz_server_lib STATIC ${server_src} ${io_src} ${TUBE}/schemas/quantities.cpp
            ${GEN}/quantities_table.cpp ${GEN}/embedded.cpp)
target_include_directories(fuzz_server_lib PUBLIC ${TUBE}/server ${HDF5_INCLUDE_DIRS})
target_compile_definitions(fuzz_server_lib PUBLIC ${HDF5_DEFINITIONS} TUBE_SERVER_VERSION="fuzz")
target_link_libraries(fuzz_server_lib PUBLIC fuzz_spec_lib ${HDF5_C_LIBRARIES} PkgConfig::HTTPLIB SQLite::SQLite3 OpenSSL::SSL pthread)

foreach(t fuzz_spec fuzz_ingest fuzz_http)
  add_executable(${t} ${t}.cpp)
  target_link_options(${t} PRIVATE -fsanitize=fuzzer)
endforeach()
target_link_libraries(fuzz_spec PRIVATE fuzz_spec_lib)
target_link_libraries(fuzz_ingest PRIVATE fuzz_server_lib)
target_link_libraries(fuzz_http PRIVATE fuzz_server_lib)
