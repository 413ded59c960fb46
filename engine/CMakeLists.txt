# The Vulkan side, as modules (docs/ARCHITECTURE.md): gpu (context, buffers, commands, pipelines, timers), playback
# (the Player), render (camera, offscreen renderer), and baselines (the blend, dense-morph and stream-copy kernels the
# benchmarks measure the Player against). Each uses core, rig and animation of the CPU side, nothing else of it.
facsmap_module(gpu
  SOURCES gpu/src/vulkan_error.cpp gpu/src/context.cpp gpu/src/device_memory.cpp gpu/src/command.cpp gpu/src/frame_ring.cpp gpu/src/buffer.cpp
          gpu/src/compute_pipeline.cpp gpu/src/gpu_timer.cpp
  PUBLIC facsmap::core Vulkan::Vulkan
  PRIVATE Threads::Threads)
facsmap_module(playback
  SOURCES playback/src/rig_asset.cpp playback/src/player.cpp playback/src/crowd.cpp playback/src/embed.cpp
  PUBLIC facsmap::gpu facsmap::rig facsmap::animation
  PRIVATE $<BUILD_INTERFACE:facsmap_shaders> Threads::Threads)
# GLM (header-only) spells the renderer's push-constant block as GLSL does; no public header includes it.
facsmap_module(render
  SOURCES render/src/camera.cpp render/src/compute_raster.cpp render/src/offscreen_renderer.cpp
  PUBLIC facsmap::playback
  PRIVATE $<BUILD_INTERFACE:facsmap_shaders> $<BUILD_INTERFACE:glm::glm>)
facsmap_module(baselines NOT_INSTALLED
  SOURCES baselines/src/blend.cpp baselines/src/dense_morph.cpp baselines/src/stream_copy.cpp
  PUBLIC facsmap::gpu
  PRIVATE $<BUILD_INTERFACE:facsmap_shaders>)
# vulkan_raii.hpp costs ~20 s per source file to parse; precompiled once per module.
foreach(module gpu playback render baselines)
  target_precompile_headers(facsmap_${module} PRIVATE <vulkan/vulkan_raii.hpp>)
endforeach()

# The umbrella: the engine's installed modules (and the CPU side they stand on).
add_library(facsmap_engine INTERFACE)
add_library(facsmap::engine ALIAS facsmap_engine)
set_target_properties(facsmap_engine PROPERTIES EXPORT_NAME engine)
target_link_libraries(facsmap_engine INTERFACE facsmap::gpu facsmap::playback facsmap::render)
install(TARGETS facsmap_engine EXPORT facsmapTargets)
