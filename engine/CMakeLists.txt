# facsmap_engine: the Vulkan side (context, buffers, compute pipelines, player). Uses solver/ for data types only.
add_library(facsmap_engine
  src/vulkan_error.cpp
  src/context.cpp
  src/command.cpp
  src/buffer.cpp
  src/compute_pipeline.cpp
  src/gpu_timer.cpp
  src/blend.cpp
  src/stream_copy.cpp
  src/player.cpp
  src/dense_morph.cpp
  src/camera.cpp
  src/offscreen_renderer.cpp
)
add_library(facsmap::engine ALIAS facsmap_engine)
# vulkan_raii.hpp costs ~20 s per source file to parse; precompiled once for all engine sources.
target_precompile_headers(facsmap_engine PRIVATE <vulkan/vulkan_raii.hpp>)
target_compile_features(facsmap_engine PUBLIC cxx_std_20)
target_include_directories(facsmap_engine PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(facsmap_engine
  PUBLIC facsmap_solver Vulkan::Vulkan
  PRIVATE facsmap_warnings facsmap_sanitizers facsmap_shaders glm::glm Threads::Threads)
