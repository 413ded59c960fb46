# One GoogleTest executable per module; tests are discovered with gtest_discover_tests so ctest lists each one.
include(GoogleTest)

add_library(facsmap_test_common STATIC common/test_data.cpp)
target_include_directories(facsmap_test_common PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/common)
target_link_libraries(facsmap_test_common PUBLIC facsmap::solver facsmap::fixtures GTest::gtest PRIVATE facsmap_warnings)
# Lets a test find ../shared/data beside the source tree however ctest was started.
target_compile_definitions(facsmap_test_common PRIVATE FACSMAP_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# facsmap_add_test(NAME sources... [ENGINE]): one test executable linked to the solver (and engine when ENGINE).
function(facsmap_add_test name)
  cmake_parse_arguments(ARG "ENGINE" "" "" ${ARGN})
  add_executable(${name} ${ARG_UNPARSED_ARGUMENTS})
  target_link_libraries(${name} PRIVATE facsmap::solver facsmap_test_common GTest::gtest GTest::gtest_main
                        facsmap_warnings facsmap_sanitizers)
  if(ARG_ENGINE)
    target_link_libraries(${name} PRIVATE facsmap::engine facsmap::baselines)
  endif()
  # Generous timeout: real-data tests on a 2-core machine; discovery must not time out while lavapipe starts.
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
endfunction()

facsmap_add_test(solver_mesh_tests solver/mesh_test.cpp)
facsmap_add_test(solver_transfer_tests solver/geometry_solver_test.cpp solver/transfer_test.cpp solver/binding_rig_test.cpp
                 solver/compact_vertex_test.cpp
                 solver/result_checks_test.cpp)
facsmap_add_test(solver_io_tests solver/obj_io_test.cpp solver/ply_io_test.cpp solver/landmarks_test.cpp
                 solver/mesh_topology_test.cpp solver/atomic_file_test.cpp solver/mesh_data_test.cpp)
facsmap_add_test(solver_parallel_tests solver/parallel_for_test.cpp solver/delta_smoothing_test.cpp
                 solver/one_ring_lanes_test.cpp)
# They test private headers of the transfer module.
target_include_directories(solver_parallel_tests PRIVATE ${PROJECT_SOURCE_DIR}/solver/transfer/src)
facsmap_add_test(solver_animation_tests solver/curve_test.cpp solver/recipe_test.cpp
                 solver/synthetic_face_test.cpp solver/stimuli_test.cpp)
facsmap_add_test(solver_batch_tests solver/batch_test.cpp)
facsmap_add_test(solver_long_run_tests solver/transfer_long_run_test.cpp)
facsmap_add_test(solver_registration_tests solver/registration_test.cpp solver/registration_data_test.cpp)
target_compile_definitions(solver_registration_tests PRIVATE FACSMAP_REGISTRATION_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
# They test private steps of the nonrigid registration too.
target_include_directories(solver_registration_tests PRIVATE ${PROJECT_SOURCE_DIR}/solver/registration/src)
facsmap_add_test(solver_landmark_search_tests solver/landmark_search_test.cpp)
target_compile_definitions(solver_landmark_search_tests PRIVATE FACSMAP_LANDMARKS_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
facsmap_add_test(solver_image_tests solver/image_io_test.cpp)
facsmap_add_test(solver_transfer_quality_tests solver/transfer_quality_test.cpp)
target_compile_definitions(solver_transfer_quality_tests PRIVATE FACSMAP_QUALITY_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
# glTF export (issue 6). Every file these tests write must pass the Khronos glTF Validator (npm gltf-validator, which
# scripts/setup.sh installs into BUILD/node-tools) with zero errors; a missing node or validator FAILS them, never skips.
find_package(TinyGLTF CONFIG REQUIRED)
find_program(FACSMAP_NODE node)
set(facsmap_node "${FACSMAP_NODE}")
if(NOT FACSMAP_NODE)
  set(facsmap_node node) # not found at configure time: the tests fail at run time, saying so
endif()
set(FACSMAP_GLTF_VALIDATOR_DIR "${CMAKE_BINARY_DIR}/node-tools/node_modules/gltf-validator" CACHE PATH
    "The npm gltf-validator package (scripts/setup.sh installs it)")
facsmap_add_test(solver_gltf_tests solver/gltf_export_test.cpp)
target_link_libraries(solver_gltf_tests PRIVATE TinyGLTF::TinyGLTF)
target_compile_definitions(solver_gltf_tests PRIVATE FACSMAP_GLTF_VALIDATE=1 FACSMAP_NODE_EXE="${facsmap_node}"
  FACSMAP_GLTF_VALIDATOR_SCRIPT="${CMAKE_CURRENT_SOURCE_DIR}/tools/validate_gltf.mjs"
  FACSMAP_GLTF_VALIDATOR_DIR="${FACSMAP_GLTF_VALIDATOR_DIR}")
if(FACSMAP_BUILD_SAMPLES AND FACSMAP_BUILD_ENGINE)
  # End to end: `facsmap demo` makes a rig, `facsmap export` and `facsmap animate --format glb` write .glb files,
  # the validator checks them.
  add_test(NAME gltf_cli_validator COMMAND ${CMAKE_COMMAND} -DFACSMAP=$<TARGET_FILE:facsmap> -DNODE=${facsmap_node}
           -DSCRIPT=${CMAKE_CURRENT_SOURCE_DIR}/tools/validate_gltf.mjs -DVALIDATOR=${FACSMAP_GLTF_VALIDATOR_DIR}
           -DTHREE_SCRIPT=${CMAKE_CURRENT_SOURCE_DIR}/tools/load_gltf_three.mjs
           -DTHREE=${CMAKE_BINARY_DIR}/node-tools/node_modules/three
           -DWORK=${CMAKE_CURRENT_BINARY_DIR}/gltf_cli -P ${CMAKE_CURRENT_SOURCE_DIR}/tools/gltf_cli_check.cmake)
  set_tests_properties(gltf_cli_validator PROPERTIES TIMEOUT 600)
endif()
if(FACSMAP_BUILD_ENGINE)
  facsmap_add_test(engine_core_tests engine/context_test.cpp engine/buffer_test.cpp engine/kernel_test.cpp ENGINE)
  # The tests run the embedded stream-copy shader directly; vulkan_raii.hpp is parsed once.
  target_link_libraries(engine_core_tests PRIVATE facsmap_shaders)
  target_precompile_headers(engine_core_tests PRIVATE <vulkan/vulkan_raii.hpp>)
  facsmap_add_test(engine_player_tests engine/player_test.cpp ENGINE)
  target_precompile_headers(engine_player_tests PRIVATE <vulkan/vulkan_raii.hpp>)
  target_compile_definitions(engine_player_tests PRIVATE FACSMAP_PLAYER_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  facsmap_add_test(engine_crowd_tests engine/crowd_test.cpp ENGINE)
  target_precompile_headers(engine_crowd_tests PRIVATE <vulkan/vulkan_raii.hpp>)
  # No precompiled header here: the test checks that the embedding header alone brings no Vulkan-Hpp and no Eigen.
  facsmap_add_test(engine_embed_tests engine/embed_test.cpp ENGINE)
  facsmap_add_test(engine_long_run_tests engine/long_run_test.cpp ENGINE)
  target_precompile_headers(engine_long_run_tests PRIVATE <vulkan/vulkan_raii.hpp>)
  facsmap_add_test(engine_render_tests engine/render_test.cpp ENGINE)
  target_precompile_headers(engine_render_tests PRIVATE <vulkan/vulkan_raii.hpp>)
  # VK_LAYER_FACSMAP_fault (engine/fault_layer): out of device memory and a lost device, injected between facsmap and
  # the real driver for engine_gpu_fault_tests and cli_faults. Not sanitized: the loader dlopens it.
  set(FACSMAP_FAULT_LAYER_DIR ${CMAKE_CURRENT_BINARY_DIR}/fault_layer)
  add_library(facsmap_fault_layer MODULE engine/fault_layer/fault_layer.cpp)
  target_link_libraries(facsmap_fault_layer PRIVATE Vulkan::Headers facsmap_warnings)
  target_compile_features(facsmap_fault_layer PRIVATE cxx_std_20)
  set_target_properties(facsmap_fault_layer PROPERTIES OUTPUT_NAME VkLayer_facsmap_fault
                        LIBRARY_OUTPUT_DIRECTORY ${FACSMAP_FAULT_LAYER_DIR})
  set(FAULT_LAYER_LIBRARY ./$<TARGET_FILE_NAME:facsmap_fault_layer>)
  file(READ ${CMAKE_CURRENT_SOURCE_DIR}/engine/fault_layer/VkLayer_facsmap_fault.json.in fault_manifest)
  string(REPLACE "@FAULT_LAYER_LIBRARY@" "${FAULT_LAYER_LIBRARY}" fault_manifest "${fault_manifest}")
  file(GENERATE OUTPUT ${FACSMAP_FAULT_LAYER_DIR}/VkLayer_facsmap_fault.json CONTENT "${fault_manifest}")
  add_executable(engine_gpu_fault_tests engine/gpu_fault_test.cpp)
  target_link_libraries(engine_gpu_fault_tests PRIVATE facsmap::engine facsmap::fixtures facsmap_test_common
                        GTest::gtest GTest::gtest_main facsmap_warnings facsmap_sanitizers)
  target_precompile_headers(engine_gpu_fault_tests PRIVATE <vulkan/vulkan_raii.hpp>)
  target_compile_definitions(engine_gpu_fault_tests PRIVATE FACSMAP_FAULT_LAYER_DIR="${FACSMAP_FAULT_LAYER_DIR}")
  add_dependencies(engine_gpu_fault_tests facsmap_fault_layer)
  gtest_discover_tests(engine_gpu_fault_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
endif()
# CLI smoke test of `facsmap render` (demo rig, tiny frames, a contact sheet).
if(TARGET facsmap)
  add_test(NAME cli_render_smoke
           COMMAND ${CMAKE_COMMAND} -DFACSMAP=$<TARGET_FILE:facsmap> -DWORK=${CMAKE_CURRENT_BINARY_DIR}/cli_render_smoke
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/cli/render_smoke.cmake)
  set_tests_properties(cli_render_smoke PROPERTIES TIMEOUT 600)
  add_test(NAME cli_raster_threads
           COMMAND ${CMAKE_COMMAND} -DFACSMAP=$<TARGET_FILE:facsmap> -DWORK=${CMAKE_CURRENT_BINARY_DIR}/cli_raster_threads
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/cli/raster_threads.cmake)
  set_tests_properties(cli_raster_threads PROPERTIES TIMEOUT 600)
  # `facsmap landmarks` on a real head (no landmark file) and its refusal of a flat grid.
  add_test(NAME cli_landmarks
           COMMAND ${CMAKE_COMMAND} -DFACSMAP=$<TARGET_FILE:facsmap> -DWORK=${CMAKE_CURRENT_BINARY_DIR}/cli_landmarks
                   -DDATA=${PROJECT_SOURCE_DIR}/../shared/data -P ${CMAKE_CURRENT_SOURCE_DIR}/cli/landmarks_cli.cmake)
  set_tests_properties(cli_landmarks PROPERTIES TIMEOUT 600)
  # `facsmap transfer --source-region`: bad ranges and landmarks outside are refused, naming the file.
  add_test(NAME cli_transfer_source_region
           COMMAND ${CMAKE_COMMAND} -DFACSMAP=$<TARGET_FILE:facsmap>
                   -DWORK=${CMAKE_CURRENT_BINARY_DIR}/cli_transfer_source_region
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/cli/transfer_source_region.cmake)
  set_tests_properties(cli_transfer_source_region PROPERTIES TIMEOUT 120)
  # `facsmap transfer` onto a target it cannot place: refused, naming the target and its landmark file.
  add_test(NAME cli_transfer_bad_target
           COMMAND ${CMAKE_COMMAND} -DFACSMAP=$<TARGET_FILE:facsmap>
                   -DWORK=${CMAKE_CURRENT_BINARY_DIR}/cli_transfer_bad_target
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/cli/transfer_bad_target.cmake)
  set_tests_properties(cli_transfer_bad_target PROPERTIES TIMEOUT 120)
  # `facsmap stimuli` and `facsmap batch` on ICT-FaceKit identities: failures recorded, reruns skip, damage repaired,
  # shards + merge byte-identical to one run, refusals.
  add_test(NAME cli_batch COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/batch/batch_cli_test.sh $<TARGET_FILE:facsmap>
                                  ${PROJECT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/cli_batch)
  set_tests_properties(cli_batch PROPERTIES TIMEOUT 900)
  # Faults a machine inflicts (SIGKILL, SIGTERM, SIGINT, a second writer, a full disk, a read-only or vanished --out
  # parent) on transfer, render and batch: earlier outputs intact, nothing partial left, reruns whole.
  add_test(NAME cli_faults COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/faults_test.sh $<TARGET_FILE:facsmap>
                                   ${PROJECT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/cli_faults)
  set_tests_properties(cli_faults PROPERTIES TIMEOUT 900 ENVIRONMENT "FACSMAP_FAULT_LAYER_DIR=${FACSMAP_FAULT_LAYER_DIR}")
  # Every entry of the refusal catalogue docs/refusals.md: exit 1, one matching line, nothing written.
  add_test(NAME cli_refusals COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/refusals_test.sh $<TARGET_FILE:facsmap>
                                     ${PROJECT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/cli_refusals)
  set_tests_properties(cli_refusals PROPERTIES TIMEOUT 600)
  # The same on a real one-node Slurm the test starts and stops (slurm-wlm + munge): a 4-task job array, one task
  # cancelled and resubmitted, the merge as a dependent job. Its jobs use every core: it runs alone.
  add_test(NAME slurm_batch_array COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/batch/slurm_array_test.sh
                                          $<TARGET_FILE:facsmap> ${PROJECT_SOURCE_DIR}
                                          ${CMAKE_CURRENT_BINARY_DIR}/slurm_batch_array)
  set_tests_properties(slurm_batch_array PROPERTIES TIMEOUT 1500 RUN_SERIAL TRUE)
endif()
# Not a test: prints hashes of the transfer's and the binding's outputs on the benchmark's inputs, to compare before
# and after a change that must not change results (docs/ARCHITECTURE.md, "Changing code without changing results").
add_executable(facsmap_output_hashes tools/output_hashes.cpp)
target_link_libraries(facsmap_output_hashes PRIVATE facsmap::fixtures facsmap::transfer facsmap::binding facsmap_warnings)
# The module table of docs/ARCHITECTURE.md checked against every #include of the tree (no library linked: it reads
# the sources).
add_executable(layering_tests layering/layering_test.cpp layering/layering_check.cpp)
target_link_libraries(layering_tests PRIVATE GTest::gtest GTest::gtest_main facsmap_warnings)
target_compile_features(layering_tests PRIVATE cxx_std_20)
target_compile_definitions(layering_tests PRIVATE FACSMAP_LAYERING_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
gtest_discover_tests(layering_tests DISCOVERY_TIMEOUT 60)
# The installed package: install, move the prefix, build tests/consumer and samples/embed_renderer with
# find_package(facsmap) against it, run both.
if(FACSMAP_BUILD_ENGINE)
  add_test(NAME consumer_package
           COMMAND ${CMAKE_COMMAND} -DBUILD=${CMAKE_BINARY_DIR} -DSOURCE=${CMAKE_CURRENT_SOURCE_DIR}/consumer
                   -DEMBED_SOURCE=${PROJECT_SOURCE_DIR}/samples/embed_renderer
                   -DWORK=${CMAKE_CURRENT_BINARY_DIR}/consumer_package -DGENERATOR=${CMAKE_GENERATOR}
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/consumer/consumer_check.cmake)
  set_tests_properties(consumer_package PROPERTIES TIMEOUT 900)
endif()

# The fuzz targets replayed over their seeds and regression inputs (tests/fuzz, docs/fuzzing.md).
add_subdirectory(fuzz)
