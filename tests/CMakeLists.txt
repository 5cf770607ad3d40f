include(GoogleTest)

# One GoogleTest executable per test file. Tests mirror the sources: a file in
# tests/<module>/ (geometry, io, spec, observe, ...) tests engine/<module>/, links that
# module's library (observe is part of tube_core) and is the executable
# <module>_<file> (tests/spec/parse_test.cpp: spec_parse_test). Elsewhere (physics/,
# integration/, unit/, server/, client/) a file named <module>_..._test.cpp links
# the library tube_<module> when it exists (geometry, collision, core, spec, io),
# else tube_scene; so each module's tests build without the rest of the engine.
# The ctest names are GoogleTest's (Suite.Test), whatever the folder.
set(tube_test_module_libs geometry:tube_geometry collision:tube_collision observe:tube_core io:tube_io
                          spec:tube_spec scene:tube_scene)
file(GLOB_RECURSE test_srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
foreach(src ${test_srcs})
  get_filename_component(name ${src} NAME_WE)
  file(RELATIVE_PATH rel ${CMAKE_CURRENT_SOURCE_DIR} ${src})
  get_filename_component(dir ${rel} DIRECTORY)
  set(lib "")
  foreach(pair ${tube_test_module_libs})
    string(REPLACE ":" ";" p "${pair}")
    list(GET p 0 m)
    if(dir STREQUAL m)
      list(GET p 1 lib)
      set(name ${m}_${name})
    endif()
  endforeach()
  string(REGEX MATCH "^[a-z]+" module ${name})
  if(lib)
  elseif(TARGET tube_${module})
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
  if(name STREQUAL "server_slurm_test")
    continue()  # on the test cluster: below
  endif()
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 900)
endforeach()

# ---- dem-server --launcher slurm (issue 19) on a real single-node Slurm cluster:
# scripts/slurm-local.sh starts munged, slurmctld and slurmd under the build folder
# (the slurm_cluster fixture) and stops them after the last test; the tests take
# the cluster one at a time (they count its CPUs).
if(TARGET server_slurm_test)
  set(slurm_dir ${CMAKE_BINARY_DIR}/slurm-cluster)
  add_test(NAME slurm_cluster_start COMMAND bash ${CMAKE_SOURCE_DIR}/scripts/slurm-local.sh start ${slurm_dir})
  add_test(NAME slurm_cluster_stop COMMAND bash ${CMAKE_SOURCE_DIR}/scripts/slurm-local.sh stop ${slurm_dir})
  set_tests_properties(slurm_cluster_start PROPERTIES FIXTURES_SETUP slurm_cluster TIMEOUT 120 LABELS slurm
                       RESOURCE_LOCK tube_slurm)
  set_tests_properties(slurm_cluster_stop PROPERTIES FIXTURES_CLEANUP slurm_cluster TIMEOUT 120 LABELS slurm
                       RESOURCE_LOCK tube_slurm)
  gtest_discover_tests(server_slurm_test DISCOVERY_TIMEOUT 60
                       PROPERTIES TIMEOUT 400 FIXTURES_REQUIRED slurm_cluster RESOURCE_LOCK tube_slurm LABELS slurm
                                  ENVIRONMENT TUBE_SLURM_DIR=${slurm_dir})
endif()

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

# ---- the Python client (issue 18, client/python/) against a real dem-server, with
# Debian's python3 (and python3-pandas for the DataFrame variants; scripts/deps.sh).
if(TARGET dem-server)
  find_program(TUBE_PYTHON3 NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH)
  find_program(TUBE_PYTHON3 NAMES python3)
  if(TUBE_PYTHON3)
    add_test(NAME python_client
             COMMAND ${TUBE_PYTHON3} -m unittest discover -s ${CMAKE_SOURCE_DIR}/client/python/tests -v)
    set_tests_properties(python_client PROPERTIES ENVIRONMENT "TUBE_BIN_DIR=${CMAKE_BINARY_DIR}/bin;PYTHONDONTWRITEBYTECODE=1"
                         TIMEOUT 400 LABELS python)
  endif()
endif()

# ---- tests/bench: the Python scripts under bench/ that make the validation
# reports (synthetic run folders; no engine needed).
find_program(TUBE_BENCH_PYTHON3 NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH)
find_program(TUBE_BENCH_PYTHON3 NAMES python3)
if(TUBE_BENCH_PYTHON3)
  add_test(NAME bench_scripts
           COMMAND ${TUBE_BENCH_PYTHON3} -m unittest discover -s ${CMAKE_CURRENT_SOURCE_DIR}/bench -v)
  set_tests_properties(bench_scripts PROPERTIES ENVIRONMENT "PYTHONDONTWRITEBYTECODE=1"
                       TIMEOUT 120 LABELS python)
endif()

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
               "tokens:with tokens" "campaign:campaign page draws" "units:run page shows units" "export:plots export"
               "cost:form shows the cost")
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
