#version 450
#extension GL_GOOGLE_include_directive : require
// Offscreen renderer, triangulated targets: one vertex per dense target vertex, read straight from a player output
// (position R32G32B32_SFLOAT; normal A2B10G10R10_SNORM_PACK32 or R32G32B32_SFLOAT).
#include "render_common.glsl"

layout(location = 0) in vec3 inPosition;
layout(location = 1) in vec3 inNormal;
layout(location = 0) out vec3 outPosition;
layout(location = 1) out vec3 outNormal;

void main() {
    outPosition = inPosition;
    outNormal = inNormal;
    gl_Position = pc.viewProjection * vec4(inPosition, 1.0);
}
