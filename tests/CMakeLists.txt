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
