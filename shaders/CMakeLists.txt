# GLSL shaders compiled at build time by glslangValidator into SPIR-V C headers in the build tree
# (never committed, never read from disk at run time). Each `name.comp` becomes
# <facsmap/shaders/name_comp.h> declaring `const uint32_t name_comp[]`. Includes are tracked through depfiles; the
# shader interface header that the C++ shares (facsmap/rig/gpu_interface.h, in the rig module's include root) is also
# a plain dependency of every shader, for generators without depfile support.

set(FACSMAP_SHADERS
  blend.comp
  stream_copy.comp
  player_blend.comp
  player_normals.comp
  player_map_packed.comp
  player_map_float.comp
  player_map_compact.comp
  crowd_weights.comp
  crowd_blend.comp
  crowd_map_packed.comp
  crowd_map_float.comp
  crowd_map_compact.comp
  mesh.vert
  mesh.frag
  splat.vert
  splat.frag
  raster_points.comp
  raster_triangles.comp
  raster_resolve_points.comp
  raster_resolve_triangles.comp
)

set(_gen_dir "${CMAKE_CURRENT_BINARY_DIR}/generated")
set(_interface_include "${PROJECT_SOURCE_DIR}/solver/rig/include")
set(_interface_header "${_interface_include}/facsmap/rig/gpu_interface.h")
set(_headers "")
foreach(_shader IN LISTS FACSMAP_SHADERS)
  get_filename_component(_name "${_shader}" NAME_WE)
  get_filename_component(_ext "${_shader}" EXT)
  string(SUBSTRING "${_ext}" 1 -1 _stage)
  set(_var "${_name}_${_stage}")
  set(_out "${_gen_dir}/facsmap/shaders/${_var}.h")
  add_custom_command(
    OUTPUT "${_out}"
    COMMAND ${CMAKE_COMMAND} -E make_directory "${_gen_dir}/facsmap/shaders"
    COMMAND ${GLSLANG_VALIDATOR} --quiet --target-env vulkan1.1 -I${CMAKE_CURRENT_SOURCE_DIR}
            -I${_interface_include}
            --depfile "${_out}.d" --vn ${_var} -o "${_out}" "${CMAKE_CURRENT_SOURCE_DIR}/${_shader}"
    DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/${_shader}" "${_interface_header}"
    DEPFILE "${_out}.d"
    COMMENT "glslang: ${_shader}"
    VERBATIM)
  list(APPEND _headers "${_out}")
endforeach()

add_custom_target(facsmap_shader_headers DEPENDS ${_headers})
add_library(facsmap_shaders INTERFACE)
add_dependencies(facsmap_shaders facsmap_shader_headers)
target_include_directories(facsmap_shaders INTERFACE "${_gen_dir}")
