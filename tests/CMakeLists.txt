include(GoogleTest)

# One GoogleTest executable per test file. A file named <module>_..._test.cpp links
# the library tube_<module> when it exists (geometry, collision, core, spec, io),
# else tube_scene; so each module's tests build without the rest of the engine.
file(GLOB_RECURSE test_srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
foreach(src ${test_srcs})
  get_filename_component(name ${src} NAME_WE)
  string(REGEX MATCH "^[a-z]+" module ${name})
  if(TARGET tube_${module})
    set(lib tube_${module})
  elseif(module STREQUAL "server" OR module STREQUAL "client")
    continue()  # the job service is not built (TUBE_SERVICE=OFF)
  else()
    set(lib tube_scene)
  endif()
  if(NOT TARGET ${lib})
    continue()
  endif()
  add_executable(${name} ${src})
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/common)
  target_link_libraries(${name} PRIVATE ${lib} GTest::gtest GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE
    TUBE_SOURCE_DIR="${CMAKE_SOURCE_DIR}" TUBE_BIN_DIR="${CMAKE_BINARY_DIR}/bin")
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 900)
endforeach()

# ---- tests/curl (issue 5): the README's curl and demctl walk-throughs, each script
# starting its own dem-server on a free port (tests/curl/lib/server.bash). They need
# curl and jq. One at a time (each runs simulations on the shared cores).
if(TARGET demctl AND TARGET dem-server)
  file(GLOB curl_tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/curl/*.sh)
  foreach(script ${curl_tests})
    get_filename_component(name ${script} NAME_WE)
    add_test(NAME curl_${name} COMMAND bash ${script} ${CMAKE_BINARY_DIR}/bin)
    set_tests_properties(curl_${name} PROPERTIES TIMEOUT 120 RESOURCE_LOCK tube_curl LABELS curl)
  endforeach()
endif()
# The client's GoogleTest binaries once more as whole tests named client_*_test, so that
# `ctest -R client` selects them (the discovered names are the suites', ClientArgs.*).
file(GLOB client_tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/client/client_*_test.cpp)
foreach(src ${client_tests})
  get_filename_component(name ${src} NAME_WE)
  if(TARGET ${name})
    add_test(NAME ${name} COMMAND ${name})
  endif()
endforeach()
# ---- end tests/curl ----

# ---- tests/web (issue 6): the web page end to end in headless Chromium (Debian's
# chromium, driven by playwright-core from npm, installed by the web_e2e_setup
# fixture into the build folder). Each test starts its own dem-server; one at a time
# (each runs simulations and a browser on the shared cores). Screenshots land in
# <build>/web-screenshots/.
if(TARGET dem-server AND TARGET tube_web)
  find_program(TUBE_NODE node)
  set(web_e2e_dir ${CMAKE_BINARY_DIR}/web-e2e)
  add_test(NAME web_e2e_setup
           COMMAND ${CMAKE_COMMAND} -DSRC=${CMAKE_CURRENT_SOURCE_DIR}/web -DDIR=${web_e2e_dir}
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/web/setup.cmake)
  set_tests_properties(web_e2e_setup PROPERTIES FIXTURES_SETUP web_e2e LABELS web TIMEOUT 300)
  foreach(pair "runlist:run list shows" "form:form submits" "plots:run pages draw" "view3d:3-D view renders"
               "tokens:with tokens" "units:run page shows units" "export:plots export" "cost:form shows the cost")
    string(REPLACE ":" ";" p "${pair}")
    list(GET p 0 name)
    list(GET p 1 pattern)
    add_test(NAME web_e2e_${name}
             COMMAND ${TUBE_NODE} --test-name-pattern=${pattern} ${CMAKE_CURRENT_SOURCE_DIR}/web/e2e.mjs
                     --server $<TARGET_FILE:dem-server> --modules ${web_e2e_dir}/node_modules
                     --shots ${CMAKE_BINARY_DIR}/web-screenshots)
    set_tests_properties(web_e2e_${name} PROPERTIES FIXTURES_REQUIRED web_e2e RESOURCE_LOCK tube_web_e2e
                         SKIP_RETURN_CODE 77 TIMEOUT 400 LABELS web)
  endforeach()
endif()

# ---- tests/fuzz (issue 17): libFuzzer harnesses of the spec parser, the NDJSON
# ingest and the HTTP request handling, built with clang in a project of their own
# (<build>/fuzz, the fuzz_build fixture) and run for a fixed budget each on their
# corpora (tests/fuzz/corpus/). TUBE_FUZZ_SECONDS sets the budget; longer by hand:
# tests/fuzz/run.sh . build/fuzz http 600.
option(TUBE_FUZZ "Build and run the libFuzzer harnesses in the test suite (needs clang)" ON)
set(TUBE_FUZZ_SECONDS 15 CACHE STRING "seconds each fuzz harness runs in the test suite")
if(TUBE_FUZZ)
  add_test(NAME fuzz_build COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/build.sh ${CMAKE_SOURCE_DIR} ${CMAKE_BINARY_DIR}/fuzz)
  set_tests_properties(fuzz_build PROPERTIES FIXTURES_SETUP fuzz SKIP_RETURN_CODE 77 TIMEOUT 1500 LABELS fuzz)
  foreach(name spec ingest http)
    add_test(NAME fuzz_${name}
             COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/run.sh ${CMAKE_SOURCE_DIR} ${CMAKE_BINARY_DIR}/fuzz ${name} ${TUBE_FUZZ_SECONDS})
    set_tests_properties(fuzz_${name} PROPERTIES FIXTURES_REQUIRED fuzz SKIP_RETURN_CODE 77 TIMEOUT 300 LABELS fuzz
                         RESOURCE_LOCK tube_fuzz)
  endforeach()
endif()
