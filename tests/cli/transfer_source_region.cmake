# CLI check of `facsmap transfer --source-region`: a range beyond the source neutral and a source landmark outside
# the region are refused before any fit, with one line naming the file, a non-zero exit and nothing written. Run by
# ctest:
#   cmake -DFACSMAP=<exe> -DWORK=<dir> -P transfer_source_region.cmake
if(NOT FACSMAP OR NOT WORK)
  message(FATAL_ERROR "pass -DFACSMAP=... -DWORK=...")
endif()
file(REMOVE_RECURSE "${WORK}")
file(MAKE_DIRECTORY "${WORK}/shapes")

# Two separate quads (vertices 0-3 and 4-7); one shape; landmarks on the first quad.
set(quads "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 3 0 0\nv 4 0 0\nv 4 1 0\nv 3 1 0\nf 1 2 3 4\nf 5 6 7 8\n")
file(WRITE "${WORK}/neutral.obj" "${quads}")
file(WRITE "${WORK}/shapes/smile.obj" "${quads}")
file(WRITE "${WORK}/landmarks.json"
     "{\"units\":\"cm\",\"landmarks\":{\"nose_tip\":{\"vertex\":2},\"chin\":{\"vertex\":0}}}")

# refused(REGION PATTERN): the transfer with --source-region REGION fails with one stderr line matching PATTERN.
function(refused region pattern)
  execute_process(COMMAND "${FACSMAP}" transfer --source-neutral "${WORK}/neutral.obj" --source-shapes
                  "${WORK}/shapes" --source-landmarks "${WORK}/landmarks.json" --template "${WORK}/neutral.obj"
                  --template-landmarks "${WORK}/landmarks.json" --source-region ${region} --target "${WORK}/neutral.obj"
                  --target-landmarks "${WORK}/landmarks.json" --out "${WORK}/out"
                  RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  string(STRIP "${err}" line)
  if(rc EQUAL 0 OR NOT line MATCHES "${pattern}" OR line MATCHES "\n")
    message(FATAL_ERROR "--source-region ${region} was not refused clearly (rc ${rc}), expected /${pattern}/:\n${err}")
  endif()
  if(EXISTS "${WORK}/out/rig.facsrig")
    message(FATAL_ERROR "--source-region ${region}: a rig was written")
  endif()
endfunction()

refused(0-8 "neutral\\.obj: --source-region: .*vertex 8 is out of range")
refused(3-1 "neutral\\.obj: --source-region: .*reversed")
refused(4-7 "landmarks\\.json: landmark '[a-z_]+' \\(vertex [02]\\) is outside the source region")

execute_process(COMMAND "${FACSMAP}" transfer --help OUTPUT_VARIABLE help RESULT_VARIABLE rc)
if(NOT rc EQUAL 0 OR NOT help MATCHES "--source-region")
  message(FATAL_ERROR "transfer --help does not list --source-region (rc ${rc})")
endif()
file(REMOVE_RECURSE "${WORK}")
