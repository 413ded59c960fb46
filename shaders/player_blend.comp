#version 450
// Player, step 1 of 3 (one dispatch over the template's vertices): every workgroup computes the frame's shape weights
// (player_weights.glsl), then each invocation blends one template vertex: x(t) = x + sum_j s_j D_j. Mirrors
// frame_reference.cpp (same operation order).
// Workgroup z is the instance of a crowd-like batch: its parameters are entry pc.firstInstance + z, its frame the
// z-th of the bound scratch; the Player dispatches z = 1 with one parameter block. (The Crowd splits this step in
// two, crowd_weights.comp and crowd_blend.comp, so its weights are computed once an instance, not once a workgroup.)

#extension GL_GOOGLE_include_directive : require
#include "facsmap/rig/gpu_interface.h"

layout(local_size_x_id = FACSMAP_SPEC_WORKGROUP_SIZE) in;

#include "player_weights.glsl"

layout(std430, set = 0, binding = FACSMAP_BLEND_REST) readonly buffer Rest { float rest[]; }; // 3 per vertex
// Shape-major, 3 floats a vertex; a texel buffer because lavapipe fetches texels for all lanes at once and loads
// storage buffers lane by lane (docs: LAVAPIPE.md of the guide), viewed as one RGB texel a vertex where the device
// has the format (a third of the fetches: bench playback blend_ms) and as single floats where not.
layout(set = 0, binding = FACSMAP_BLEND_DISPLACEMENTS) uniform samplerBuffer displacements;
layout(constant_id = FACSMAP_SPEC_RGB_DISPLACEMENTS) const bool rgbDisplacements = false;
layout(std430, set = 0, binding = FACSMAP_BLEND_FRAME) writeonly buffer Frame {
    vec4 frame[]; // FACSMAP_PLAYER_FRAME_VEC4S per vertex: (x, 0), (n, 0)
};

void main() {
    computeShapeWeights(pc.firstInstance + gl_WorkGroupID.z);

    const uint group = gl_WorkGroupID.y * gl_NumWorkGroups.x + gl_WorkGroupID.x;
    const uint v = group * gl_WorkGroupSize.x + gl_LocalInvocationID.x;
    if (v >= pc.vertices) {
        return;
    }
    vec3 x = vec3(rest[3 * v], rest[3 * v + 1], rest[3 * v + 2]);
    for (uint j = 0; j < pc.shapeCount; ++j) {
        const float s = shapeWeight[j];
        if (s != 0.0) {
            const int o = int(j * pc.vertices + v);
            x += s * (rgbDisplacements ? texelFetch(displacements, o).xyz
                                       : vec3(texelFetch(displacements, 3 * o).x, texelFetch(displacements, 3 * o + 1).x,
                                              texelFetch(displacements, 3 * o + 2).x));
        }
    }
    frame[FACSMAP_PLAYER_FRAME_VEC4S * (gl_WorkGroupID.z * pc.vertices + v)] = vec4(x, 0.0);
}
