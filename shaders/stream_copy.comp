#version 450
// dst = src as vec4s: the plain streaming kernel whose bandwidth bounds every memory-bound kernel on a device.

layout(local_size_x_id = 0) in;

layout(std430, set = 0, binding = 0) readonly buffer Source { vec4 src[]; };
layout(std430, set = 0, binding = 1) writeonly buffer Destination { vec4 dst[]; };

layout(push_constant) uniform Push {
    uint vec4Count;
} pc;

void main() {
    const uint group = gl_WorkGroupID.y * gl_NumWorkGroups.x + gl_WorkGroupID.x;
    const uint i = group * gl_WorkGroupSize.x + gl_LocalInvocationID.x;
    if (i < pc.vec4Count) {
        dst[i] = src[i];
    }
}
