# facsmap_solver: everything on the CPU side. No Vulkan here, by design.
add_library(facsmap_solver
  src/error.cpp
  src/data_dir.cpp
  src/mesh.cpp
  src/surface_query.cpp
  src/point_normals.cpp
  src/rigid_registration.cpp
  src/nonrigid_registration.cpp
  src/vertex_region.cpp
  src/registration_report.cpp
  src/conform.cpp
  src/atomic_file.cpp
  src/text_file.cpp
  src/obj_io.cpp
  src/ply_io.cpp
  src/mesh_io.cpp
  src/landmarks.cpp
  src/mesh_topology.cpp
  src/curve.cpp
  src/recipe.cpp
  src/facs_table.cpp
  src/synthetic_face.cpp
  src/discrete_geometry.cpp
  src/one_ring_transform.cpp
  src/prefactored_solver.cpp
  src/delta_smoothing.cpp
  src/deviation_transfer.cpp
  src/surface_binding.cpp
  src/rig_file.cpp
  src/playback_rig.cpp
  src/transfer_pipeline.cpp
  src/frame_reference.cpp
  src/sampled_rig.cpp
  src/gltf_export.cpp
  src/image_io.cpp
  src/colour_map.cpp
  src/image_draw.cpp
  src/async_png_writer.cpp
  src/software_raster.cpp
  src/error_image.cpp
)
add_library(facsmap::solver ALIAS facsmap_solver)
# The transform fit's square roots (of sums of squares, never negative) need no errno; without it GCC vectorises
# them. Its lane helpers return AVX vectors but are always inlined, so no call crosses the ABI -Wpsabi warns about.
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  set_source_files_properties(src/one_ring_transform.cpp PROPERTIES COMPILE_OPTIONS "-fno-math-errno;-Wno-psabi")
endif()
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
# glTF export: Debian's libtinygltf-dev is a shared library (the implementation is compiled there, not here).
find_package(TinyGLTF CONFIG REQUIRED)
target_link_libraries(facsmap_solver PRIVATE TinyGLTF::TinyGLTF)
