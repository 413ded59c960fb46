#version 450
// Crowd, step 2 of 4: every invocation blends one template vertex of instance z (workgroup z) by the shape weights
// crowd_weights.comp stored: x(t) = x + sum_j s_j D_j over the non-zero weights, in player_blend.comp's operation
// order (which skips the zero ones too: the same bits).

#extension GL_GOOGLE_include_directive : require
#include "facsmap/rig/gpu_interface.h"

layout(local_size_x_id = FACSMAP_SPEC_WORKGROUP_SIZE) in;

layout(std430, set = 0, binding = FACSMAP_CROWD_BLEND_REST) readonly buffer Rest { float rest[]; }; // 3 per vertex
layout(std430, set = 0, binding = FACSMAP_CROWD_BLEND_FRAME) writeonly buffer Frame {
    vec4 frame[]; // FACSMAP_PLAYER_FRAME_VEC4S per vertex and instance: (x, 0), (n, 0)
};
layout(set = 0, binding = FACSMAP_CROWD_BLEND_DISPLACEMENTS) uniform samplerBuffer displacements; // shape-major
layout(constant_id = FACSMAP_SPEC_RGB_DISPLACEMENTS) const bool rgbDisplacements = false; // as player_blend.comp
// crowd_weights.comp's non-zero weights of each instance
layout(set = 0, binding = FACSMAP_CROWD_BLEND_SHAPE_WEIGHTS) uniform usamplerBuffer activeWeights;

layout(push_constant) uniform Push { FACSMAP_BLEND_PUSH_MEMBERS } pc;

void main() {
    const uint group = gl_WorkGroupID.y * gl_NumWorkGroups.x + gl_WorkGroupID.x;
    const uint v = group * gl_WorkGroupSize.x + gl_LocalInvocationID.x;
    if (v >= pc.vertices) {
        return;
    }
    const int base = int(gl_WorkGroupID.z * FACSMAP_CROWD_ACTIVE_WORDS(pc.shapeCount));
    const uint n = texelFetch(activeWeights, base).x;
    vec3 x = vec3(rest[3 * v], rest[3 * v + 1], rest[3 * v + 2]);
    for (uint k = 0; k < n; ++k) {
        const uint j = texelFetch(activeWeights, base + 1 + int(2 * k)).x;
        const float s = uintBitsToFloat(texelFetch(activeWeights, base + 2 + int(2 * k)).x);
        const int o = int(j * pc.vertices + v);
        x += s * (rgbDisplacements ? texelFetch(displacements, o).xyz
                                   : vec3(texelFetch(displacements, 3 * o).x, texelFetch(displacements, 3 * o + 1).x,
                                          texelFetch(displacements, 3 * o + 2).x));
    }
    frame[FACSMAP_PLAYER_FRAME_VEC4S * (gl_WorkGroupID.z * pc.vertices + v)] = vec4(x, 0.0);
}
