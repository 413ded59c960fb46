# facsmap_solver: everything on the CPU side. No Vulkan here, by design.
add_library(facsmap_solver
  src/error.cpp
  src/data_dir.cpp
  src/mesh.cpp
)
add_library(facsmap::solver ALIAS facsmap_solver)
target_compile_features(facsmap_solver PUBLIC cxx_std_20)
target_include_directories(facsmap_solver PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(facsmap_solver
  PUBLIC Eigen3::Eigen
  PRIVATE facsmap_warnings facsmap_sanitizers nlohmann_json::nlohmann_json nanoflann::nanoflann Threads::Threads)
if(FACSMAP_HAVE_CHOLMOD)
  target_link_libraries(facsmap_solver PRIVATE facsmap::cholmod)
endif()
