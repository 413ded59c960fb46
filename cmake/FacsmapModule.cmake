# facsmap_module(NAME [NOT_INSTALLED] SOURCES ... [PUBLIC deps...] [PRIVATE deps...])
# One module of the library: a static library facsmap_NAME (alias facsmap::NAME) built from NAME/src, whose public
# headers are NAME/include/facsmap/NAME/*.hpp (installed, except detail/, which modules share but hosts must not use).
# Warnings and sanitizer flags are linked for the build only, so the installed targets do not carry them.
function(facsmap_module name)
  cmake_parse_arguments(ARG "NOT_INSTALLED" "" "SOURCES;PUBLIC;PRIVATE" ${ARGN})
  set(target facsmap_${name})
  add_library(${target} STATIC ${ARG_SOURCES})
  add_library(facsmap::${name} ALIAS ${target})
  set_target_properties(${target} PROPERTIES EXPORT_NAME ${name} POSITION_INDEPENDENT_CODE ON)
  target_compile_features(${target} PUBLIC cxx_std_20)
  target_include_directories(${target} PUBLIC
    $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/${name}/include>
    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  target_link_libraries(${target}
    PUBLIC ${ARG_PUBLIC}
    PRIVATE ${ARG_PRIVATE} $<BUILD_INTERFACE:facsmap_warnings> $<BUILD_INTERFACE:facsmap_sanitizers>)
  if(NOT ARG_NOT_INSTALLED)
    install(TARGETS ${target} EXPORT facsmapTargets ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
    install(DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/${name}/include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}
            PATTERN detail EXCLUDE)
    set_property(GLOBAL APPEND PROPERTY FACSMAP_INSTALLED_MODULES ${name})
  endif()
endfunction()
