# demctl, the client of the REST job service (DESIGN.md sections 5 and 6). HTTP only: it
# links cpp-httplib, nlohmann-json and the standard library, never the engine.
# tube_client holds all the logic (the unit tests in tests/client link it); demctl's
# main.cpp is a thin shim.

find_package(PkgConfig REQUIRED)
# Debian builds cpp-httplib as a shared library; its .pc file carries the feature macros
# (OpenSSL, zlib, brotli) that change the classes' layout, so they must match.
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)

add_library(tube_client STATIC
  args.cpp
  campaign_commands.cpp
  command_util.cpp
  commands.cpp
  format.cpp
  http_transport.cpp
  problem.cpp
  progress.cpp
  sse.cpp
  summary.cpp
  url.cpp)
target_include_directories(tube_client PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(tube_client PUBLIC nlohmann_json::nlohmann_json PRIVATE PkgConfig::HTTPLIB Threads::Threads)
target_compile_definitions(tube_client PRIVATE TUBE_VERSION="${PROJECT_VERSION}")

add_executable(demctl main.cpp)
target_link_libraries(demctl PRIVATE tube_client)
