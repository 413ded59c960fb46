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
file(GLOB_RECURSE installed_headers RELATIVE "${FACSMAP_INCLUDE_DIR}" "${FACSMAP_INCLUDE_DIR}/facsmap/*.hpp")
if(NOT installed_headers)
  message(FATAL_ERROR "no facsmap headers under ${FACSMAP_INCLUDE_DIR}")
endif()
set(header_sources "")
foreach(header IN LISTS installed_headers)
  string(MAKE_C_IDENTIFIER "${header}" id)
  set(source "${CMAKE_CURRENT_BINARY_DIR}/headers/${id}.cpp")
  file(WRITE "${source}" "#include <${header}>\n#include <${header}>\n")
  list(APPEND header_sources "${source}")
endforeach()
add_library(every_header OBJECT ${header_sources})
target_link_libraries(every_header PRIVATE facsmap::solver facsmap::engine)

add_executable(consumer consumer.cpp)
target_link_libraries(consumer PRIVATE facsmap::io facsmap::transfer facsmap::animation facsmap::engine)
