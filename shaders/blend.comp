#version 450
// x = v + sum_k w_k D_k over one chunk of vertices. The chunk's positions are a flat float array viewed as vec4
// (4 floats per invocation, whatever vertex they belong to), so every load and store is a full, coalesced vec4.
// Displacements of the chunk are blocked per workgroup: workgroup g's block holds, set after set, the
// gl_WorkGroupSize.x vec4s of its invocations (see blend.hpp).

layout(local_size_x_id = 0) in;

layout(std430, set = 0, binding = 0) readonly buffer Base { vec4 base[]; };
layout(std430, set = 0, binding = 1) readonly buffer Displacements { vec4 displacements[]; };
layout(std430, set = 0, binding = 2) readonly buffer Weights { float weights[]; };
layout(std430, set = 0, binding = 3) writeonly buffer Blended { vec4 blended[]; };

layout(push_constant) uniform Push {
    uint vec4Count; // vec4s of this chunk (its padded vertex count * 3 / 4)
    uint setCount;
} pc;

void main() {
    // A 2D grid folds back into one index: maxComputeWorkGroupCount[0] may be only 65535.
    const uint group = gl_WorkGroupID.y * gl_NumWorkGroups.x + gl_WorkGroupID.x;
    const uint i = group * gl_WorkGroupSize.x + gl_LocalInvocationID.x;
    if (i >= pc.vec4Count) {
        return;
    }
    vec4 x = base[i];
    uint at = group * pc.setCount * gl_WorkGroupSize.x + gl_LocalInvocationID.x;
    for (uint k = 0; k < pc.setCount; ++k) {
        x += weights[k] * displacements[at];
        at += gl_WorkGroupSize.x;
    }
    blended[i] = x;
}
