# ctest: installs the build tree into WORK/prefix, moves the prefix elsewhere (a relocated install must still work),
# then configures, builds and runs tests/consumer against it, and the sample host samples/embed_renderer.
# -DBUILD=<facsmap build dir> -DSOURCE=<tests/consumer> -DEMBED_SOURCE=<samples/embed_renderer> -DWORK=<scratch dir>
# -DGENERATOR=<cmake generator>
file(REMOVE_RECURSE "${WORK}")
file(MAKE_DIRECTORY "${WORK}")
function(run)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "consumer check: '${ARGN}' failed (${rc}):\n${out}\n${err}")
  endif()
  message(STATUS "${out}")
endfunction()
run(${CMAKE_COMMAND} --install "${BUILD}" --prefix "${WORK}/installed-here")
file(MAKE_DIRECTORY "${WORK}/moved")
file(RENAME "${WORK}/installed-here" "${WORK}/moved/prefix")
if(EXISTS "${WORK}/installed-here")
  message(FATAL_ERROR "consumer check: the prefix was not moved")
endif()
run(${CMAKE_COMMAND} -S "${SOURCE}" -B "${WORK}/build" -G "${GENERATOR}" -DCMAKE_BUILD_TYPE=Release
    "-DCMAKE_PREFIX_PATH=${WORK}/moved/prefix" "-DEXPECTED_PREFIX=${WORK}/moved/prefix")
run(${CMAKE_COMMAND} --build "${WORK}/build" --parallel 2)
run("${WORK}/build/consumer" "${WORK}")

# The sample host: built against the same moved prefix, run on its built-in rig by a recipe and by tracker weights, and
# as a crowd of 9 faces (one facsmap::Crowd) by a recipe and by tracker weights.
# It exits non-zero when a frame differs from facsmap's CPU reference, when facsmap submitted anything in its frame
# loop, or on any validation or synchronization validation message.
run(${CMAKE_COMMAND} -S "${EMBED_SOURCE}" -B "${WORK}/embed-build" -G "${GENERATOR}" -DCMAKE_BUILD_TYPE=Release
    "-DCMAKE_PREFIX_PATH=${WORK}/moved/prefix")
run(${CMAKE_COMMAND} --build "${WORK}/embed-build" --parallel 2)
foreach(mode recipe live crowd crowd-live)
  set(extra "")
  if(mode MATCHES "live")
    list(APPEND extra --live)
  endif()
  if(mode MATCHES "crowd")
    list(APPEND extra --crowd 9)
  endif()
  run("${WORK}/embed-build/embed_renderer" --out "${WORK}/embed/${mode}" --frames 12 ${extra})
  file(GLOB frames "${WORK}/embed/${mode}/frame_*.png")
  list(LENGTH frames count)
  if(NOT count EQUAL 12)
    message(FATAL_ERROR "consumer check: embed_renderer (${mode}) wrote ${count} frames, not 12")
  endif()
endforeach()
