# dem-server's web page (issue 6): the app's own files (server/web/*.html, *.js,
# *.css) and the browser libraries pinned by server/web/package-lock.json, copied
# into <build>/share/tube-dem/web/ (the default --web-root of bin/dem-server). The
# libraries come from the npm registry at build time (`npm ci`, rerun only when the
# lock file changes); nothing is fetched when the page runs.
find_program(TUBE_NPM npm)
if(NOT TUBE_NPM)
  message(FATAL_ERROR "npm is needed to vendor the web page's libraries (scripts/deps.sh installs it), "
                      "or configure with -DTUBE_WEB=OFF (dem-server then answers / with 503)")
endif()

set(TUBE_WEB_SRC ${CMAKE_CURRENT_SOURCE_DIR}/web)
set(TUBE_WEB_OUT ${CMAKE_BINARY_DIR}/share/tube-dem/web)
set(TUBE_WEB_NPM ${CMAKE_BINARY_DIR}/web-npm)
set(TUBE_WEB_STAMP ${TUBE_WEB_NPM}/vendor.stamp)
# The command below runs in this folder: Makefile generators `cd` into it before
# its first step, so it must exist from configure time on.
file(MAKE_DIRECTORY ${TUBE_WEB_NPM})

add_custom_command(
  OUTPUT ${TUBE_WEB_STAMP}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${TUBE_WEB_NPM}
  COMMAND ${CMAKE_COMMAND} -E copy_if_different ${TUBE_WEB_SRC}/package.json ${TUBE_WEB_SRC}/package-lock.json
          ${TUBE_WEB_NPM}
  COMMAND ${TUBE_NPM} ci --no-audit --no-fund --ignore-scripts --loglevel=error
  COMMAND ${CMAKE_COMMAND} -DNM=${TUBE_WEB_NPM}/node_modules -DOUT=${TUBE_WEB_OUT}/vendor
          -P ${TUBE_WEB_SRC}/vendor.cmake
  COMMAND ${CMAKE_COMMAND} -E touch ${TUBE_WEB_STAMP}
  WORKING_DIRECTORY ${TUBE_WEB_NPM}
  DEPENDS ${TUBE_WEB_SRC}/package.json ${TUBE_WEB_SRC}/package-lock.json ${TUBE_WEB_SRC}/vendor.cmake
  COMMENT "npm ci: the web page's libraries (three, uPlot) into share/tube-dem/web/vendor"
  VERBATIM)

file(GLOB TUBE_WEB_APP_FILES CONFIGURE_DEPENDS ${TUBE_WEB_SRC}/*.html ${TUBE_WEB_SRC}/*.js ${TUBE_WEB_SRC}/*.css)
set(TUBE_WEB_APP_OUT "")
foreach(f ${TUBE_WEB_APP_FILES})
  get_filename_component(n ${f} NAME)
  add_custom_command(OUTPUT ${TUBE_WEB_OUT}/${n}
                     COMMAND ${CMAKE_COMMAND} -E copy ${f} ${TUBE_WEB_OUT}/${n}
                     DEPENDS ${f} VERBATIM)
  list(APPEND TUBE_WEB_APP_OUT ${TUBE_WEB_OUT}/${n})
endforeach()

add_custom_target(tube_web ALL DEPENDS ${TUBE_WEB_STAMP} ${TUBE_WEB_APP_OUT})
add_dependencies(dem-server tube_web)
install(DIRECTORY ${TUBE_WEB_OUT} DESTINATION share/tube-dem)
