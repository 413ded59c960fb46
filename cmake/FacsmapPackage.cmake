# The installed package: find_package(facsmap) gives facsmap::<module> targets and the facsmap::solver /
# facsmap::engine umbrellas. The modules are static libraries, so the config finds what they link against.
include(CMakePackageConfigHelpers)
if(FACSMAP_HAVE_CHOLMOD)
  install(TARGETS facsmap_cholmod EXPORT facsmapTargets)
endif()
install(EXPORT facsmapTargets NAMESPACE facsmap:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/facsmap)
set(FACSMAP_CONFIG_ENGINE ${FACSMAP_BUILD_ENGINE})
configure_package_config_file(${CMAKE_CURRENT_LIST_DIR}/facsmapConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/facsmapConfig.cmake INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/facsmap)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/facsmapConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/facsmapConfig.cmake ${CMAKE_CURRENT_BINARY_DIR}/facsmapConfigVersion.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/facsmap)
