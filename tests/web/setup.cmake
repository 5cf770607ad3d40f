# ctest fixture web_e2e_setup: installs playwright-core (tests/web/package-lock.json)
# into DIR/node_modules with `npm ci`, again only when the lock file changed. When the
# npm registry cannot be reached the tests skip (exit 77 in e2e.mjs), as the OpenAPI
# validation of tests/server does.
file(MAKE_DIRECTORY ${DIR})
set(stamp ${DIR}/node_modules/.package-lock.json)
if(EXISTS ${stamp} AND NOT ${SRC}/package-lock.json IS_NEWER_THAN ${stamp})
  message(STATUS "playwright-core is installed in ${DIR}")
  return()
endif()
file(COPY_FILE ${SRC}/package.json ${DIR}/package.json)
file(COPY_FILE ${SRC}/package-lock.json ${DIR}/package-lock.json)
execute_process(COMMAND npm ci --no-audit --no-fund --loglevel=error WORKING_DIRECTORY ${DIR}
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc EQUAL 0)
  if(err MATCHES "ENOTFOUND|EAI_AGAIN|ECONNREFUSED|ETIMEDOUT|ENETUNREACH")
    message(WARNING "npm registry unreachable: the web end-to-end tests will skip\n${err}")
    return()
  endif()
  message(FATAL_ERROR "npm ci of playwright-core failed (${rc}):\n${out}\n${err}")
endif()
message(STATUS "installed playwright-core into ${DIR}")
