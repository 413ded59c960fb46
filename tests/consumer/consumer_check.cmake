# ctest: installs the build tree into WORK/prefix, moves the prefix elsewhere (a relocated install must still work),
# then configures, builds and runs tests/consumer against it.
# -DBUILD=<facsmap build dir> -DSOURCE=<tests/consumer> -DWORK=<scratch dir> -DGENERATOR=<cmake generator>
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
