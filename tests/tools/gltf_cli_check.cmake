# ctest -P script: `facsmap demo` (synthetic faces) makes a rig; `facsmap export` and `facsmap animate --format glb`
# turn it into .glb files; the Khronos glTF Validator (validate_gltf.mjs) must report zero errors on each, and
# three.js's GLTFLoader (load_gltf_three.mjs) must load each with its morph targets and animation.
# Variables: FACSMAP (the CLI), NODE, SCRIPT (validate_gltf.mjs), VALIDATOR (the gltf-validator package),
# THREE_SCRIPT (load_gltf_three.mjs), THREE (the three package), WORK.
foreach(var FACSMAP NODE SCRIPT VALIDATOR THREE_SCRIPT THREE WORK)
  if(NOT DEFINED ${var})
    message(FATAL_ERROR "gltf_cli_check: ${var} is not set")
  endif()
endforeach()
if(NOT EXISTS "${VALIDATOR}/package.json")
  message(FATAL_ERROR "gltf_cli_check: the Khronos glTF Validator is not installed at ${VALIDATOR}; run "
                      "scripts/setup.sh (npm install --prefix BUILD/node-tools gltf-validator)")
endif()
file(REMOVE_RECURSE "${WORK}")
file(MAKE_DIRECTORY "${WORK}")

function(run)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  message("${out}${err}")
  if(NOT rc EQUAL 0)
    string(REPLACE ";" " " cmd "${ARGN}")
    message(FATAL_ERROR "gltf_cli_check: failed (${rc}): ${cmd}")
  endif()
endfunction()

run("${FACSMAP}" demo --out "${WORK}/demo" --recipe happiness --fps 2)
run("${FACSMAP}" export "${WORK}/demo/rig.facsrig" --out "${WORK}/rig.glb")
run("${FACSMAP}" export "${WORK}/demo/rig.facsrig" --out "${WORK}/surprise.glb" --recipe surprise --fps 30)
run("${FACSMAP}" animate "${WORK}/demo/rig.facsrig" --recipe happiness --format glb --out "${WORK}/animate")
# One morph target per source shape, under the source's names.
run("${FACSMAP}" export "${WORK}/demo/rig.facsrig" --out "${WORK}/shapes.glb" --morphs shapes --recipe surprise)
set(glbs "${WORK}/rig.glb" "${WORK}/surprise.glb" "${WORK}/animate/happiness.glb" "${WORK}/shapes.glb")
run("${NODE}" "${SCRIPT}" "${VALIDATOR}" ${glbs})
run("${NODE}" "${THREE_SCRIPT}" "${THREE}" ${glbs})

# Bad input: one line on stderr, non-zero exit, no file.
execute_process(COMMAND "${FACSMAP}" export "${WORK}/missing.facsrig" --out "${WORK}/bad.glb"
                RESULT_VARIABLE rc ERROR_VARIABLE err)
if(rc EQUAL 0 OR EXISTS "${WORK}/bad.glb")
  message(FATAL_ERROR "gltf_cli_check: exporting a missing rig succeeded")
endif()
message("refused as expected: ${err}")
