# Copies the files the web page imports (and their licences) from node_modules (NM)
# to OUT. Run by web.cmake after `npm ci`; the import map of index.html names them.
if(NOT NM OR NOT OUT)
  message(FATAL_ERROR "usage: cmake -DNM=node_modules -DOUT=dir -P vendor.cmake")
endif()
file(REMOVE_RECURSE ${OUT})
set(files
  "three/build/three.module.js:three/three.module.js"
  "three/build/three.core.js:three/three.core.js"
  "three/examples/jsm/controls/OrbitControls.js:three/addons/controls/OrbitControls.js"
  "three/LICENSE:three/LICENSE"
  "three/package.json:three/package.json"
  "uplot/dist/uPlot.esm.js:uplot/uPlot.esm.js"
  "uplot/dist/uPlot.min.css:uplot/uPlot.min.css"
  "uplot/LICENSE:uplot/LICENSE"
  "uplot/package.json:uplot/package.json")
foreach(pair ${files})
  string(REPLACE ":" ";" p "${pair}")
  list(GET p 0 from)
  list(GET p 1 to)
  if(NOT EXISTS ${NM}/${from})
    message(FATAL_ERROR "vendor.cmake: ${NM}/${from} is missing (has the package changed its layout?)")
  endif()
  get_filename_component(dir ${OUT}/${to} DIRECTORY)
  file(MAKE_DIRECTORY ${dir})
  file(COPY_FILE ${NM}/${from} ${OUT}/${to})
endforeach()
