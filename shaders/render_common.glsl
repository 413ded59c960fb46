// Shared by the offscreen renderer's shaders (engine/render/src/offscreen_renderer.cpp pushes this block,
// FACSMAP_RENDER_PUSH_BYTES bytes; gpu_interface.h documents its members).
#extension GL_GOOGLE_include_directive : require
#include "facsmap/rig/gpu_interface.h"

layout(push_constant) uniform RenderPush { FACSMAP_RENDER_PUSH_MEMBERS } pc;
