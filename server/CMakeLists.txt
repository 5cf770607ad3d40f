# dem-server: the REST job service (DESIGN.md sections 5-7). It links the spec
# library (the same schemas and checks as the CLI) and the result-file reader (the
# web page's snapshots) but never the physics: runs are `dem run` child processes.
find_package(PkgConfig REQUIRED)
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
find_package(SQLite3 REQUIRED)
# HTTPS (guarded_server.cpp): OpenSSL directly; Debian's cpp-httplib is built with it.
find_package(OpenSSL REQUIRED)

set(TUBE_MIGRATIONS_DIR ${CMAKE_SOURCE_DIR}/schemas/migrations)
set(TUBE_OPENAPI ${CMAKE_SOURCE_DIR}/schemas/openapi.json)
file(GLOB TUBE_MIGRATION_FILES CONFIGURE_DEPENDS ${TUBE_MIGRATIONS_DIR}/*.sql)
set(TUBE_EMBEDDED_CPP ${CMAKE_CURRENT_BINARY_DIR}/embedded.cpp)
add_custom_command(
  OUTPUT ${TUBE_EMBEDDED_CPP}
  COMMAND ${CMAKE_COMMAND} -DOUT=${TUBE_EMBEDDED_CPP} -DDIR=${TUBE_MIGRATIONS_DIR} -DOPENAPI=${TUBE_OPENAPI}
          -P ${CMAKE_CURRENT_SOURCE_DIR}/embed_sql.cmake
  DEPENDS ${TUBE_MIGRATION_FILES} ${TUBE_OPENAPI} ${CMAKE_CURRENT_SOURCE_DIR}/embed_sql.cmake
  COMMENT "Embedding SQL migrations and the OpenAPI document")

add_library(tube_server STATIC
  app.cpp auth.cpp auth_throttle.cpp backup.cpp child_setup.cpp config.cpp data_lock.cpp
  campaigns.cpp campaign_json.cpp campaign_math.cpp campaign_request.cpp campaign_results.cpp sample_watcher.cpp
  executor.cpp executor_follow.cpp executor_launch.cpp run_checkpoint.cpp
  guarded_server.cpp history_rows.cpp http_api.cpp http_api_outputs.cpp http_api_runs.cpp http_request.cpp
  ids.cpp metrics.cpp problem.cpp retention.cpp
  sha256.cpp sqlite.cpp sse.cpp store.cpp store_campaigns.cpp web.cpp ${TUBE_EMBEDDED_CPP}
  command.cpp ingest.cpp launcher.cpp local_launcher.cpp slurm_launcher.cpp
  engine_check.cpp estimate.cpp submit_checks.cpp run_kinds_json.cpp)
target_include_directories(tube_server PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(tube_server PRIVATE TUBE_SERVER_VERSION="${PROJECT_VERSION}")
target_link_libraries(tube_server PUBLIC tube_spec tube_io tube_quantities PkgConfig::HTTPLIB SQLite::SQLite3 OpenSSL::SSL Threads::Threads
                      nlohmann_json::nlohmann_json)

add_executable(dem-server main.cpp)
target_link_libraries(dem-server PRIVATE tube_server)
# The server starts bin/dem (built by the same `cmake --build`); no target
# dependency, so that the server builds while the engine is being edited.

install(TARGETS dem-server dem RUNTIME DESTINATION bin)

# The web page (server/web/): its files and vendored libraries into
# <build>/share/tube-dem/web, dem-server's default --web-root.
option(TUBE_WEB "Build dem-server's web page (needs npm at build time)" ON)
if(TUBE_WEB)
  include(${CMAKE_CURRENT_SOURCE_DIR}/web/web.cmake)
endif()
