# One GoogleTest executable per module; tests are discovered with gtest_discover_tests so ctest lists each one.
include(GoogleTest)

add_library(facsmap_test_common STATIC common/test_data.cpp)
target_include_directories(facsmap_test_common PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/common)
target_link_libraries(facsmap_test_common PUBLIC facsmap_solver GTest::gtest PRIVATE facsmap_warnings)
# Lets a test find ../shared/data beside the source tree however ctest was started.
target_compile_definitions(facsmap_test_common PRIVATE FACSMAP_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# facsmap_add_test(NAME sources... [ENGINE]): one test executable linked to the solver (and engine when ENGINE).
function(facsmap_add_test name)
  cmake_parse_arguments(ARG "ENGINE" "" "" ${ARGN})
  add_executable(${name} ${ARG_UNPARSED_ARGUMENTS})
  target_link_libraries(${name} PRIVATE facsmap_solver facsmap_test_common GTest::gtest GTest::gtest_main
                        facsmap_warnings facsmap_sanitizers)
  if(ARG_ENGINE)
    target_link_libraries(${name} PRIVATE facsmap_engine)
  endif()
  # Generous timeout: real-data tests on a 2-core machine; discovery must not time out while lavapipe starts.
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
endfunction()

facsmap_add_test(solver_mesh_tests solver/mesh_test.cpp)
facsmap_add_test(solver_transfer_tests solver/geometry_solver_test.cpp solver/transfer_test.cpp solver/binding_rig_test.cpp)
facsmap_add_test(solver_io_tests solver/obj_io_test.cpp solver/ply_io_test.cpp solver/landmarks_test.cpp
                 solver/mesh_topology_test.cpp solver/atomic_file_test.cpp solver/mesh_data_test.cpp)
facsmap_add_test(solver_animation_tests solver/curve_test.cpp solver/recipe_test.cpp
                 solver/synthetic_face_test.cpp)
facsmap_add_test(solver_registration_tests solver/registration_test.cpp solver/registration_data_test.cpp)
target_compile_definitions(solver_registration_tests PRIVATE FACSMAP_REGISTRATION_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
if(FACSMAP_BUILD_ENGINE)
  facsmap_add_test(engine_core_tests engine/context_test.cpp engine/buffer_test.cpp engine/kernel_test.cpp ENGINE)
  # The tests run the embedded stream-copy shader directly; vulkan_raii.hpp is parsed once.
  target_link_libraries(engine_core_tests PRIVATE facsmap_shaders)
  target_precompile_headers(engine_core_tests PRIVATE <vulkan/vulkan_raii.hpp>)
  facsmap_add_test(engine_player_tests engine/player_test.cpp ENGINE)
  target_precompile_headers(engine_player_tests PRIVATE <vulkan/vulkan_raii.hpp>)
endif()
