// Shared by the offscreen renderer's shaders (engine/render/src/offscreen_renderer.cpp pushes this block, 112 bytes).
layout(push_constant) uniform RenderPush {
    mat4 viewProjection; // world -> Vulkan clip space
    vec4 eye;            // xyz: camera position; w: splat radius in world units
    vec4 cameraRight;    // xyz: unit camera right
    vec4 cameraUp;       // xyz: unit camera up
} pc;
