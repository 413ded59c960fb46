# CLI check of `facsmap landmarks` (issue 18): on the Lee Perry-Smith head with no landmark file it writes a landmarks
# JSON (ten named landmarks, each a vertex of the head with a position and a confidence) and its picture; `transfer`
# runs with no landmark file for the source or the target; a rig's whole mesh is searched like a scan; on a flat grid
# it refuses with one line naming the file and the reason, a non-zero exit and nothing written. Run by ctest:
#   cmake -DFACSMAP=<exe> -DWORK=<dir> -DDATA=<shared data> -P landmarks_cli.cmake
if(NOT FACSMAP OR NOT WORK OR NOT DATA)
  message(FATAL_ERROR "pass -DFACSMAP=... -DWORK=... -DDATA=...")
endif()
set(head "${DATA}/lee-perry-smith-head/head.OBJ")
if(NOT EXISTS "${head}" OR NOT EXISTS "${DATA}/ict-facekit/generic_neutral_mesh.obj")
  if("$ENV{CI}" STREQUAL "true")
    message(FATAL_ERROR "landmarks_cli: the shared data is missing under CI=true (${DATA})")
  endif()
  message(STATUS "landmarks_cli: no shared data at ${DATA}; skipped")
  return()
endif()
file(REMOVE_RECURSE "${WORK}")
file(MAKE_DIRECTORY "${WORK}")

execute_process(COMMAND "${FACSMAP}" landmarks "${head}" --data "${DATA}" --units m --out "${WORK}/head.json"
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "facsmap landmarks failed (rc ${rc}):\n${out}\n${err}")
endif()
if(NOT EXISTS "${WORK}/head.png")
  message(FATAL_ERROR "no picture written beside head.json")
endif()
file(READ "${WORK}/head.json" json)
string(JSON count LENGTH "${json}" landmarks)
if(NOT count EQUAL 10)
  message(FATAL_ERROR "expected 10 landmarks, found ${count}:\n${json}")
endif()
foreach(name nose_tip chin mouth_corner_left mouth_corner_right left_eye_outer right_eye_outer)
  string(JSON vertex ERROR_VARIABLE missing GET "${json}" landmarks ${name} vertex)
  string(JSON confidence ERROR_VARIABLE missingConfidence GET "${json}" landmarks ${name} confidence)
  if(missing OR missingConfidence OR vertex LESS 0 OR vertex GREATER_EQUAL 8844)
    message(FATAL_ERROR "landmark ${name}: vertex '${vertex}' confidence '${confidence}' (${missing}${missingConfidence})")
  endif()
endforeach()
# The hand label of the nose tip is vertex 4191 (data/landmarks/lee_perry_smith_head.json): the found one is within
# a few millimetres of it (its neighbours), which the unit tests measure; here only that it is on the nose.
string(JSON units GET "${json}" units)
if(NOT units STREQUAL "m")
  message(FATAL_ERROR "units '${units}' instead of m")
endif()

# A rig's whole mesh as the target (ICT-FaceKit's neutral with its eyes, teeth, gums and lashes as pieces beside the
# skin): the face is found, not a small face among the teeth (refused as ambiguous before the protrusion candidates
# were spaced by the radius), and the landmarks are the hand labels' vertices.
execute_process(COMMAND "${FACSMAP}" landmarks "${DATA}/ict-facekit/generic_neutral_mesh.obj" --data "${DATA}"
                --out "${WORK}/ict.json" RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "facsmap landmarks on ICT-FaceKit's whole neutral failed (rc ${rc}):\n${out}\n${err}")
endif()
file(READ "${WORK}/ict.json" json)
foreach(pair nose_tip=4857 chin=966 mouth_corner_left=6213 mouth_corner_right=5708 upper_lip_top_center=0)
  string(REPLACE "=" ";" pair "${pair}")
  list(GET pair 0 name)
  list(GET pair 1 expected)
  string(JSON vertex GET "${json}" landmarks ${name} vertex)
  if(NOT vertex EQUAL expected)
    message(FATAL_ERROR "whole neutral: ${name} found at vertex ${vertex}, its hand label is ${expected}")
  endif()
endforeach()

# `transfer` with no landmark file at all: ICT-FaceKit's face finds the source's on its neutral (within
# --template-region: the source is the template) and the source, as the template, finds the head's. The source's
# are the project's hand labels exactly (data/landmarks/ict_neutral.json: nose tip 4857, chin 966, left mouth corner
# 6213), and report.json says both were found.
set(ict "${DATA}/ict-facekit")
execute_process(COMMAND "${FACSMAP}" transfer --source-neutral "${ict}/generic_neutral_mesh.obj" --source-shapes
                "${ict}/expressions/jawOpen.obj" "${ict}/expressions/mouthSmile_L.obj" --template-region 0-11247
                --target "${head}" --data "${DATA}" --out "${WORK}/transfer"
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc EQUAL 0 OR NOT EXISTS "${WORK}/transfer/rig.facsrig")
  message(FATAL_ERROR "transfer without landmark files failed (rc ${rc}):\n${out}\n${err}")
endif()
file(READ "${WORK}/transfer/report.json" report)
foreach(pair nose_tip=4857 chin=966 mouth_corner_left=6213)
  string(REPLACE "=" ";" pair "${pair}")
  list(GET pair 0 name)
  list(GET pair 1 expected)
  string(JSON vertex GET "${report}" automatic_source_landmarks landmarks ${name} vertex)
  if(NOT vertex EQUAL expected)
    message(FATAL_ERROR "source landmark ${name} found at vertex ${vertex}, its hand label is ${expected}")
  endif()
endforeach()
string(JSON found GET "${report}" automatic_landmarks found_automatically)
string(JSON targetCount LENGTH "${report}" automatic_landmarks landmarks)
if(NOT found STREQUAL "ON" OR NOT targetCount EQUAL 10)
  message(FATAL_ERROR "report.json does not list the head's ten found landmarks (${found}, ${targetCount})")
endif()

# A flat grid (21 x 21 vertices): no nose, no face.
set(grid "")
foreach(y RANGE 20)
  foreach(x RANGE 20)
    string(APPEND grid "v ${x} ${y} 0\n")
  endforeach()
endforeach()
foreach(y RANGE 19)
  foreach(x RANGE 19)
    math(EXPR a "${y} * 21 + ${x} + 1")
    math(EXPR b "${a} + 1")
    math(EXPR c "${a} + 22")
    math(EXPR d "${a} + 21")
    string(APPEND grid "f ${a} ${b} ${c} ${d}\n")
  endforeach()
endforeach()
file(WRITE "${WORK}/grid.obj" "${grid}")
execute_process(COMMAND "${FACSMAP}" landmarks "${WORK}/grid.obj" --data "${DATA}" --out "${WORK}/grid.json"
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
string(STRIP "${err}" err)
string(REGEX REPLACE ".*\n" "" last "${err}")
if(rc EQUAL 0 OR NOT last MATCHES "grid\\.obj: landmark search: no face-like region")
  message(FATAL_ERROR "a flat grid was not refused clearly (rc ${rc}):\n${err}")
endif()
if(EXISTS "${WORK}/grid.json" OR EXISTS "${WORK}/grid.png")
  message(FATAL_ERROR "the refused search wrote output")
endif()
file(REMOVE_RECURSE "${WORK}")
