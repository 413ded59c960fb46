# embed_renderer: a host renderer that plays a facsmap rig inside its own frame, built against facsmap's INSTALLED
# package only (find_package(facsmap)). It has its own Vulkan instance (API 1.1), device, vertex buffers and graphics
# pipeline; facsmap records each frame's dispatches into the host's command buffer, the host draws and submits once.
#   cmake --install build --prefix P
#   cmake -S samples/embed_renderer -B build-embed -DCMAKE_PREFIX_PATH=P && cmake --build build-embed
#   build-embed/embed_renderer [RIG] --out DIR [--frames N]
# The consumer_package test builds and runs it this way against a moved prefix.
cmake_minimum_required(VERSION 3.25)
project(facsmap_embed_renderer LANGUAGES CXX)
find_package(facsmap 0.1 REQUIRED)
find_program(GLSLANG_VALIDATOR glslangValidator REQUIRED)

# The host's own shaders, as SPIR-V arrays in headers.
set(shader_dir ${CMAKE_CURRENT_BINARY_DIR}/shaders)
set(shader_headers "")
foreach(stage vert frag)
  set(header ${shader_dir}/face_${stage}.h)
  add_custom_command(
    OUTPUT ${header}
    COMMAND ${CMAKE_COMMAND} -E make_directory ${shader_dir}
    COMMAND ${GLSLANG_VALIDATOR} -V --target-env vulkan1.1 --quiet --vn face_${stage}_spv -o ${header}
            ${CMAKE_CURRENT_SOURCE_DIR}/shaders/face.${stage}
    DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/shaders/face.${stage}
    COMMENT "glslang face.${stage}")
  list(APPEND shader_headers ${header})
endforeach()

add_executable(embed_renderer main.cpp host_renderer.cpp demo_rig.cpp counting_loader.cpp ${shader_headers})
target_include_directories(embed_renderer PRIVATE ${shader_dir})
target_compile_features(embed_renderer PRIVATE cxx_std_20)
target_link_libraries(embed_renderer PRIVATE facsmap::playback facsmap::rig facsmap::binding facsmap::animation
                                             facsmap::imaging)
