# CLI check of `facsmap transfer` on a target it cannot place: landmarks that lie on one line and a mesh whose points
# all coincide are refused with one stderr line naming the target and its landmark file, a non-zero exit and nothing
# written; so are an AU frame whose faces differ from the neutral's and an --out below a file; results are moved into
# --out only once all are written. Run by ctest:
#   cmake -DFACSMAP=<exe> -DWORK=<dir> -P transfer_bad_target.cmake
if(NOT FACSMAP OR NOT WORK)
  message(FATAL_ERROR "pass -DFACSMAP=... -DWORK=...")
endif()
file(REMOVE_RECURSE "${WORK}")
file(MAKE_DIRECTORY "${WORK}/shapes")

# A 4 x 4 grid of quads (vertices 0..24, row-major), one shape, five landmarks spread over it.
set(grid "")
set(collapsed "")
foreach(y RANGE 4)
  foreach(x RANGE 4)
    string(APPEND grid "v ${x} ${y} 0\n")
    string(APPEND collapsed "v 1 1 1\n")
  endforeach()
endforeach()
set(faces "")
foreach(y RANGE 3)
  foreach(x RANGE 3)
    math(EXPR a "${y} * 5 + ${x} + 1")
    math(EXPR b "${a} + 1")
    math(EXPR c "${a} + 6")
    math(EXPR d "${a} + 5")
    string(APPEND faces "f ${a} ${b} ${c} ${d}\n")
  endforeach()
endforeach()
file(WRITE "${WORK}/neutral.obj" "${grid}${faces}")
file(WRITE "${WORK}/shapes/smile.obj" "${grid}${faces}")
file(WRITE "${WORK}/collapsed.obj" "${collapsed}${faces}")
set(names nose_tip chin mouth_corner_left mouth_corner_right right_eye_outer)
function(landmarks file vertices)
  set(entries "")
  foreach(name vertex IN ZIP_LISTS names vertices)
    if(entries)
      string(APPEND entries ",")
    endif()
    string(APPEND entries "\"${name}\":{\"vertex\":${vertex}}")
  endforeach()
  file(WRITE "${WORK}/${file}" "{\"units\":\"cm\",\"landmarks\":{${entries}}}")
endfunction()
landmarks(landmarks.json "0;4;20;24;12")
landmarks(on_a_line.json "0;1;2;3;4")

# refused(TARGET LANDMARKS PATTERN): the transfer onto TARGET fails with one stderr line matching PATTERN.
function(refused target lm pattern)
  execute_process(COMMAND "${FACSMAP}" transfer --source-neutral "${WORK}/neutral.obj" --source-shapes
                  "${WORK}/shapes" --source-landmarks "${WORK}/landmarks.json" --target "${WORK}/${target}"
                  --target-landmarks "${WORK}/${lm}" --out "${WORK}/out"
                  RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  # Progress lines of the stages before the failure go to stderr too; the error is the last line.
  string(STRIP "${err}" err)
  string(REGEX REPLACE ".*\n" "" line "${err}")
  if(rc EQUAL 0 OR NOT line MATCHES "${pattern}")
    message(FATAL_ERROR "${target} with ${lm} was not refused clearly (rc ${rc}), expected /${pattern}/:\n${err}")
  endif()
  if(EXISTS "${WORK}/out")
    message(FATAL_ERROR "${target} with ${lm}: output was written")
  endif()
endfunction()

refused(neutral.obj on_a_line.json
        "^facsmap: .*neutral\\.obj with .*on_a_line\\.json: target landmarks: the 5 in common .* lie on one point or one line")
refused(collapsed.obj landmarks.json "^facsmap: .*collapsed\\.obj with .*landmarks\\.json: target: all its 25 points coincide")

# An AU frame with the neutral's vertex count but other faces is refused, naming the frame.
file(MAKE_DIRECTORY "${WORK}/other_shapes")
string(REPLACE "f 1 2 7 6\n" "f 2 7 6 1\n" rotated "${faces}")
file(WRITE "${WORK}/other_shapes/smile.obj" "${grid}${rotated}")
execute_process(COMMAND "${FACSMAP}" transfer --source-neutral "${WORK}/neutral.obj" --source-shapes
                "${WORK}/other_shapes" --source-landmarks "${WORK}/landmarks.json" --target "${WORK}/neutral.obj"
                --target-landmarks "${WORK}/landmarks.json" --out "${WORK}/out"
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
string(STRIP "${err}" err)
if(NOT rc EQUAL 1 OR NOT err MATCHES "^facsmap: .*other_shapes/smile\\.obj: face 1 differs from the source neutral's"
   OR EXISTS "${WORK}/out")
  message(FATAL_ERROR "an AU frame with other faces was not refused clearly (rc ${rc}):\n${err}")
endif()

# A run writes beside --out and moves its results in once all are written: a file named like a result directory
# (shapes) stops it before anything is moved, and a successful run keeps the user's own files and leaves no
# staging directory behind.
file(MAKE_DIRECTORY "${WORK}/kept")
file(WRITE "${WORK}/kept/mine.txt" "the user's")
file(WRITE "${WORK}/kept/shapes" "a file where the shapes directory goes")
set(transfer_into_kept "${FACSMAP}" transfer --source-neutral "${WORK}/neutral.obj" --source-shapes "${WORK}/shapes"
    --source-landmarks "${WORK}/landmarks.json" --target "${WORK}/neutral.obj" --target-landmarks
    "${WORK}/landmarks.json" --out "${WORK}/kept")
execute_process(COMMAND ${transfer_into_kept} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
string(STRIP "${err}" err)
string(REGEX REPLACE ".*\n" "" line "${err}")
if(NOT rc EQUAL 1 OR NOT line MATCHES "^facsmap: .*kept/shapes: is a file, in the way" OR EXISTS "${WORK}/kept/rig.facsrig")
  message(FATAL_ERROR "a file in the way of the results was not refused before moving them (rc ${rc}):\n${err}")
endif()
file(REMOVE "${WORK}/kept/shapes")
execute_process(COMMAND ${transfer_into_kept} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
file(GLOB leftovers LIST_DIRECTORIES true "${WORK}/.kept.partial-*" "${WORK}/kept/.kept.partial-*")
if(NOT rc EQUAL 0 OR NOT EXISTS "${WORK}/kept/rig.facsrig" OR NOT EXISTS "${WORK}/kept/report.json"
   OR NOT EXISTS "${WORK}/kept/shapes/smile.obj" OR NOT EXISTS "${WORK}/kept/mine.txt" OR leftovers)
  message(FATAL_ERROR "the transfer into an existing directory (rc ${rc}) did not leave exactly its results and the "
                      "user's file (leftovers: ${leftovers}):\n${err}")
endif()

# An --out that cannot be a directory (a file is in the way) is refused before any work, naming the file.
file(WRITE "${WORK}/a_file" "")
execute_process(COMMAND "${FACSMAP}" transfer --source-neutral "${WORK}/neutral.obj" --source-shapes "${WORK}/shapes"
                --source-landmarks "${WORK}/landmarks.json" --target "${WORK}/neutral.obj" --target-landmarks
                "${WORK}/landmarks.json" --out "${WORK}/a_file/out"
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
string(STRIP "${err}" err)
if(NOT rc EQUAL 1 OR NOT err MATCHES "^facsmap: .*a_file: is not a directory, so the output directory .* cannot be made")
  message(FATAL_ERROR "--out below a file was not refused clearly (rc ${rc}):\n${err}")
endif()
file(REMOVE_RECURSE "${WORK}")
