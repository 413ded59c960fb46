#version 450
// Crowd, step 1 of 4 (facsmap/playback/crowd.hpp): one workgroup an instance (workgroup z, parameter block
// pc.firstInstance + z) computes its shape weights (player_weights.glsl, the Player's own code) and stores them for
// crowd_blend.comp, so a crowd evaluates an instance's curves once a frame instead of once a blend workgroup (on
// lavapipe a barrier costs a pass over every invocation of the workgroup). Stored compacted: the count of non-zero
// weights, then (shape, weight) pairs in ascending shape order, so the blend loops over the shapes that move (a
// recipe drives a few of a rig's shapes at a time) in the Player's summation order.

#extension GL_GOOGLE_include_directive : require
#include "facsmap/rig/gpu_interface.h"

layout(local_size_x = FACSMAP_CROWD_WEIGHTS_LOCAL_SIZE) in;

#include "player_weights.glsl"

layout(std430, set = 0, binding = FACSMAP_CROWD_WEIGHTS_OUTPUT) writeonly buffer ShapeWeights {
    // FACSMAP_CROWD_ACTIVE_WORDS(shapeCount) an instance of the group: n, then n pairs (shape, weight bits)
    uint activeWeights[];
};

void main() {
    computeShapeWeights(pc.firstInstance + gl_WorkGroupID.z);
    if (gl_LocalInvocationID.x == 0) {
        const uint base = gl_WorkGroupID.z * FACSMAP_CROWD_ACTIVE_WORDS(pc.shapeCount);
        uint n = 0;
        for (uint j = 0; j < pc.shapeCount; ++j) {
            const float s = shapeWeight[j];
            if (s != 0.0) {
                activeWeights[base + 1 + 2 * n] = j;
                activeWeights[base + 2 + 2 * n] = floatBitsToUint(s);
                ++n;
            }
        }
        activeWeights[base] = n;
    }
}
