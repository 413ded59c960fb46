# The CPU side, no Vulkan, as modules by kind of code (docs/ARCHITECTURE.md holds the table of modules and the edges
# between them that tests/layering/layering_test.cpp checks). Each module is a static library facsmap_<name> (alias
# facsmap::<name>) with its own include root <facsmap/<name>/...>; headers under detail/ are shared between modules
# but are not installed. facsmap_solver is the umbrella of them all; fixtures is for tests, benches and the demo only.

facsmap_module(core
  SOURCES core/src/error.cpp core/src/mesh.cpp core/src/mesh_topology.cpp core/src/vertex_region.cpp
          core/src/landmarks.cpp core/src/atomic_file.cpp core/src/checksum.cpp
          core/src/partial_outputs.cpp core/src/process_settings.cpp
  PUBLIC Eigen3::Eigen
  PRIVATE Threads::Threads ${CMAKE_DL_LIBS})
facsmap_module(geometry
  SOURCES geometry/src/discrete_geometry.cpp geometry/src/point_normals.cpp geometry/src/surface_query.cpp
          geometry/src/mesh_quality.cpp
  PUBLIC facsmap::core
  PRIVATE $<BUILD_INTERFACE:nanoflann::nanoflann> Threads::Threads)
facsmap_module(numerics
  SOURCES numerics/src/prefactored_solver.cpp numerics/src/fixed_pattern_solver.cpp numerics/src/cholmod_backend.cpp
    numerics/src/factor_cache.cpp
  PUBLIC facsmap::core
  PRIVATE Threads::Threads)
facsmap_module(io
  SOURCES io/src/text_file.cpp io/src/obj_io.cpp io/src/ply_io.cpp io/src/mesh_io.cpp io/src/landmarks_json.cpp
  PUBLIC facsmap::core
  PRIVATE $<BUILD_INTERFACE:nlohmann_json::nlohmann_json> Threads::Threads)
facsmap_module(registration
  SOURCES registration/src/rigid_registration.cpp registration/src/nonrigid_registration.cpp
          registration/src/nicp_system.cpp registration/src/nicp_correspondence.cpp registration/src/nicp_fit.cpp
          registration/src/anderson_acceleration.cpp registration/src/fold_repair.cpp
          registration/src/vertex_rings.cpp registration/src/conform.cpp registration/src/registration_report.cpp
          registration/src/pose_search.cpp registration/src/landmark_search.cpp
  PUBLIC facsmap::geometry facsmap::numerics
  PRIVATE $<BUILD_INTERFACE:nlohmann_json::nlohmann_json> $<BUILD_INTERFACE:nanoflann::nanoflann> Threads::Threads)
facsmap_module(transfer
  SOURCES transfer/src/one_ring_transform.cpp transfer/src/delta_smoothing.cpp transfer/src/deviation_transfer.cpp
    transfer/src/transfer_cache.cpp
  PUBLIC facsmap::geometry facsmap::numerics
  PRIVATE Threads::Threads)
facsmap_module(binding
  SOURCES binding/src/surface_binding.cpp binding/src/template_surface.cpp binding/src/opening_sides.cpp
          binding/src/seam_consistency.cpp
  PUBLIC facsmap::geometry
  PRIVATE $<BUILD_INTERFACE:nanoflann::nanoflann> Threads::Threads)
facsmap_module(animation
  SOURCES animation/src/curve.cpp animation/src/recipe.cpp animation/src/stimuli.cpp
  PUBLIC facsmap::core
  PRIVATE $<BUILD_INTERFACE:nlohmann_json::nlohmann_json>)
facsmap_module(rig
  SOURCES rig/src/rig_file.cpp rig/src/facs_table.cpp rig/src/playback_rig.cpp rig/src/frame_reference.cpp rig/src/compact_vertex.cpp
          rig/src/named_weights.cpp
  PUBLIC facsmap::binding facsmap::animation
  PRIVATE Threads::Threads)
facsmap_module(pipeline
  SOURCES pipeline/src/transfer_pipeline.cpp pipeline/src/result_checks.cpp
  PUBLIC facsmap::registration facsmap::transfer facsmap::rig
  PRIVATE Threads::Threads)
facsmap_module(imaging
  SOURCES imaging/src/image_io.cpp imaging/src/async_png_writer.cpp imaging/src/colour_map.cpp
          imaging/src/image_draw.cpp imaging/src/software_raster.cpp imaging/src/error_image.cpp
          imaging/src/landmark_image.cpp
  PUBLIC facsmap::core
  PRIVATE Threads::Threads)
facsmap_module(export
  SOURCES export/src/gltf_export.cpp
  PUBLIC facsmap::rig
  PRIVATE $<BUILD_INTERFACE:nlohmann_json::nlohmann_json> TinyGLTF::TinyGLTF)
facsmap_module(batch
  SOURCES batch/src/manifest.cpp batch/src/done_record.cpp batch/src/batch_summary.cpp batch/src/slurm_script.cpp
  PUBLIC facsmap::core
  PRIVATE facsmap::animation $<BUILD_INTERFACE:nlohmann_json::nlohmann_json>)
facsmap_module(fixtures NOT_INSTALLED
  SOURCES fixtures/src/synthetic_face.cpp fixtures/src/sampled_rig.cpp fixtures/src/data_dir.cpp
          fixtures/src/ict_bench_case.cpp fixtures/src/surface_samples.cpp
  PUBLIC facsmap::rig
  PRIVATE facsmap::io facsmap::transfer)

# The transform fit's square roots (of sums of squares, never negative) need no errno; without it GCC vectorises
# them. Its lane helpers return AVX vectors but are always inlined, so no call crosses the ABI -Wpsabi warns about.
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  set_source_files_properties(transfer/src/one_ring_transform.cpp PROPERTIES COMPILE_OPTIONS "-fno-math-errno;-Wno-psabi")
endif()
# Only numerics sees CHOLMOD (numerics/src/cholmod_backend.cpp); the other modules use its solvers.
if(FACSMAP_HAVE_CHOLMOD)
  target_link_libraries(facsmap_numerics PRIVATE facsmap::cholmod)
endif()

# The umbrella: every installed module of the CPU side.
add_library(facsmap_solver INTERFACE)
add_library(facsmap::solver ALIAS facsmap_solver)
set_target_properties(facsmap_solver PROPERTIES EXPORT_NAME solver)
target_link_libraries(facsmap_solver INTERFACE facsmap::core facsmap::geometry facsmap::numerics facsmap::io
  facsmap::registration facsmap::transfer facsmap::binding facsmap::animation facsmap::rig facsmap::pipeline
  facsmap::imaging facsmap::export facsmap::batch)
install(TARGETS facsmap_solver EXPORT facsmapTargets)
