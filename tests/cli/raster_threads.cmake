# The compute rasteriser's frames do not depend on how many threads run it: `facsmap bench render --quick` (its
# dense-1M-1024 and mesh-1M-1024 cases, both drawn in compute) with lavapipe on 1 and on 2 threads
# (LP_NUM_THREADS), the last frame of each case written as a PNG, compared byte for byte. The atomicMin of
# depth << 32 | primitive keeps the same word whatever order the points and triangles arrive in; with the last write
# winning instead (a plain store per pixel, tried) the 1M-point frames differ between 1 and 2 threads. Run by ctest:
#   cmake -DFACSMAP=<exe> -DWORK=<dir> -P raster_threads.cmake
if(NOT FACSMAP OR NOT WORK)
  message(FATAL_ERROR "pass -DFACSMAP=... -DWORK=...")
endif()
file(REMOVE_RECURSE "${WORK}")
foreach(threads 1 2)
  file(MAKE_DIRECTORY "${WORK}/threads_${threads}")
  execute_process(
    COMMAND ${CMAKE_COMMAND} -E env LP_NUM_THREADS=${threads} FACSMAP_RENDER_CASES=dense-1M-1024,mesh-1M-1024
            FACSMAP_BENCH_RENDER_PNG=${WORK}/threads_${threads} "${FACSMAP}" bench render --quick --json
    RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "bench render on ${threads} thread(s) failed (${rc}):\n${out}\n${err}")
  endif()
  string(FIND "${out}" "\"compute_rasterizer\"" at)
  if(at EQUAL -1)
    message(FATAL_ERROR "bench render printed no compute_rasterizer figure:\n${out}")
  endif()
endforeach()
foreach(case dense-1M-1024 mesh-1M-1024)
  foreach(threads 1 2)
    if(NOT EXISTS "${WORK}/threads_${threads}/${case}.png")
      message(FATAL_ERROR "no frame of ${case} on ${threads} thread(s)")
    endif()
    file(MD5 "${WORK}/threads_${threads}/${case}.png" md5_${threads})
  endforeach()
  if(NOT md5_1 STREQUAL md5_2)
    message(FATAL_ERROR "${case}: the frame on 1 thread differs from the frame on 2 (${md5_1} against ${md5_2})")
  endif()
  message(STATUS "${case}: the same frame on 1 and 2 threads (${md5_1})")
endforeach()
file(MD5 "${WORK}/threads_1/dense-1M-1024.png" points)
file(MD5 "${WORK}/threads_1/mesh-1M-1024.png" mesh)
if(points STREQUAL mesh)
  message(FATAL_ERROR "the point cloud and the mesh gave the same frame")
endif()
