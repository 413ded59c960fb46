# facsmap_engine: the Vulkan side (context, buffers, compute pipelines, player). Uses solver/ for data types only.
add_library(facsmap_engine
  src/vulkan_error.cpp
)
add_library(facsmap::engine ALIAS facsmap_engine)
target_compile_features(facsmap_engine PUBLIC cxx_std_20)
target_include_directories(facsmap_engine PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(facsmap_engine
  PUBLIC facsmap_solver Vulkan::Vulkan
  PRIVATE facsmap_warnings facsmap_sanitizers facsmap_shaders glm::glm Threads::Threads)
