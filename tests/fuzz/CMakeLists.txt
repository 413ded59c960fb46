# The fuzz targets (docs/fuzzing.md). With FACSMAP_FUZZ (clang, scripts/fuzz.sh): libFuzzer executables fuzz_<name>.
# In the plain and sanitizer builds: fuzz_replay_<name>, which runs the same entry point over the seeds the project
# makes (fuzz_make_seeds), the hand-written seeds and every regression input, as ctest tests.
set(FACSMAP_FUZZ_TARGETS obj ply landmarks recipe manifest rig rig_payload)

add_executable(fuzz_make_seeds make_seeds.cpp)
target_link_libraries(fuzz_make_seeds PRIVATE facsmap::io facsmap::rig facsmap::animation facsmap::fixtures
                      facsmap_warnings facsmap_sanitizers)

foreach(name IN LISTS FACSMAP_FUZZ_TARGETS)
  if(FACSMAP_FUZZ)
    set(exe fuzz_${name})
    add_executable(${exe} fuzz_${name}.cpp)
    target_link_options(${exe} PRIVATE -fsanitize=fuzzer)
  else()
    set(exe fuzz_replay_${name})
    add_executable(${exe} fuzz_${name}.cpp replay_main.cpp)
    set(folders ${CMAKE_CURRENT_BINARY_DIR}/seeds/${name})
    foreach(extra seeds regressions)
      if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${extra}/${name})
        list(APPEND folders ${CMAKE_CURRENT_SOURCE_DIR}/${extra}/${name})
      endif()
    endforeach()
    add_test(NAME fuzz_replay_${name} COMMAND ${exe} ${folders})
    set_tests_properties(fuzz_replay_${name} PROPERTIES FIXTURES_REQUIRED fuzz_seeds TIMEOUT 120)
  endif()
  target_link_libraries(${exe} PRIVATE facsmap::io facsmap::rig facsmap::animation facsmap::batch facsmap::core
                        facsmap_warnings facsmap_sanitizers)
endforeach()

if(NOT FACSMAP_FUZZ)
  add_test(NAME fuzz_make_seeds COMMAND fuzz_make_seeds ${CMAKE_CURRENT_BINARY_DIR}/seeds)
  set_tests_properties(fuzz_make_seeds PROPERTIES FIXTURES_SETUP fuzz_seeds)
endif()
