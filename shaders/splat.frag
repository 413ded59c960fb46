#version 450
#extension GL_GOOGLE_include_directive : require
#include "render_common.glsl"
#include "render_fragment.glsl"

layout(location = 0) in vec3 inPosition;
layout(location = 1) in vec3 inNormal;
layout(location = 2) in vec2 inCorner;
layout(location = 0) out vec4 outColour;

void main() {
    if (dot(inCorner, inCorner) > 1.0) {
        discard; // round splats
    }
    outColour = shadeSkin(inPosition, inNormal);
}
