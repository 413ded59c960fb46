# A host project that uses facsmap only through its installed package: find_package(facsmap) and the exported
# targets. tests/consumer/consumer_check.cmake installs facsmap, moves the prefix, then builds and runs this.
cmake_minimum_required(VERSION 3.25)
project(facsmap_consumer LANGUAGES CXX)
find_package(facsmap 0.1 REQUIRED)

# The include directory as the imported targets give it: computed from where the package now lies, so it must be
# inside the moved prefix (EXPECTED_PREFIX), not where it was installed.
get_target_property(FACSMAP_INCLUDE_DIR facsmap::core INTERFACE_INCLUDE_DIRECTORIES)
if(DEFINED EXPECTED_PREFIX AND NOT FACSMAP_INCLUDE_DIR STREQUAL "${EXPECTED_PREFIX}/include")
  message(FATAL_ERROR "facsmap::core includes ${FACSMAP_INCLUDE_DIR}, not ${EXPECTED_PREFIX}/include")
endif()
# Every installed public header compiles on its own, with only the package's usage requirements.
file(GLOB_RECURSE installed_headers RELATIVE "${FACSMAP_INCLUDE_DIR}" "${FACSMAP_INCLUDE_DIR}/facsmap/*.hpp"
     "${FACSMAP_INCLUDE_DIR}/facsmap/*.h")
if(NOT installed_headers)
  message(FATAL_ERROR "no facsmap headers under ${FACSMAP_INCLUDE_DIR}")
endif()
set(solver_headers "")
set(engine_headers "")
foreach(header IN LISTS installed_headers)
  string(MAKE_C_IDENTIFIER "${header}" id)
  set(source "${CMAKE_CURRENT_BINARY_DIR}/headers/${id}.cpp")
  file(WRITE "${source}" "#include <${header}>\n#include <${header}>\n")
  if(header MATCHES "^facsmap/(gpu|playback|render)/")
    list(APPEND engine_headers "${source}")
  else()
    list(APPEND solver_headers "${source}")
  endif()
endforeach()
add_library(every_solver_header OBJECT ${solver_headers})
target_link_libraries(every_solver_header PRIVATE facsmap::solver)
# Vulkan-Hpp's RAII header takes ~20 s to parse: precompiled once for the engine's headers (each still compiles in
# a translation unit of its own, with only facsmap::engine's usage requirements).
add_library(every_engine_header OBJECT ${engine_headers})
target_link_libraries(every_engine_header PRIVATE facsmap::engine)
target_precompile_headers(every_engine_header PRIVATE <vulkan/vulkan_raii.hpp>)

add_executable(consumer consumer.cpp)
target_link_libraries(consumer PRIVATE facsmap::io facsmap::transfer facsmap::animation facsmap::engine)
