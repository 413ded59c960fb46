#version 450
// Player, step 2 of 3: area-weighted unit vertex normals of the blended template, gathered over each vertex's
// incident triangles (CSR, ascending), so no float atomics and the same summation order as frame_reference.cpp.

#extension GL_GOOGLE_include_directive : require
#include "facsmap/rig/gpu_interface.h"

layout(local_size_x_id = FACSMAP_SPEC_WORKGROUP_SIZE) in;

layout(std430, set = 0, binding = FACSMAP_NORMALS_TRIANGLES) readonly buffer Triangles { uint triangles[]; };
layout(std430, set = 0, binding = FACSMAP_NORMALS_VERTEX_TRIANGLE_OFFSETS) readonly buffer VertexTriangleOffsets {
    uint vertexTriangleOffsets[];
};
layout(std430, set = 0, binding = FACSMAP_NORMALS_VERTEX_TRIANGLES) readonly buffer VertexTriangles {
    uint vertexTriangles[];
};
layout(std430, set = 0, binding = FACSMAP_NORMALS_FRAME) buffer Frame { vec4 frame[]; }; // reads x, writes n

layout(push_constant) uniform Push { FACSMAP_NORMALS_PUSH_MEMBERS } pc;

void main() {
    const uint group = gl_WorkGroupID.y * gl_NumWorkGroups.x + gl_WorkGroupID.x;
    const uint v = group * gl_WorkGroupSize.x + gl_LocalInvocationID.x;
    if (v >= pc.vertices) {
        return;
    }
    vec3 sum = vec3(0.0);
    for (uint e = vertexTriangleOffsets[v]; e < vertexTriangleOffsets[v + 1]; ++e) {
        const uint t = 3 * vertexTriangles[e];
        const vec3 a = frame[FACSMAP_PLAYER_FRAME_VEC4S * triangles[t]].xyz;
        const vec3 e1 = frame[FACSMAP_PLAYER_FRAME_VEC4S * triangles[t + 1]].xyz - a;
        const vec3 e2 = frame[FACSMAP_PLAYER_FRAME_VEC4S * triangles[t + 2]].xyz - a;
        sum += vec3(e1.y * e2.z - e2.y * e1.z, e1.z * e2.x - e2.z * e1.x, e1.x * e2.y - e2.x * e1.y);
    }
    const float lengthSquared = dot(sum, sum);
    frame[FACSMAP_PLAYER_FRAME_VEC4S * v + 1] = vec4(lengthSquared > 0.0 ? sum / sqrt(lengthSquared) : vec3(0.0), 0.0);
}
