#version 450
// Player, step 2 of 3: area-weighted unit vertex normals of the blended template, gathered over each vertex's
// incident triangles (CSR, ascending), so no float atomics and the same summation order as frame_reference.cpp.
// Workgroup z is the instance of a crowd: its frame is the z-th of the bound scratch (a Player dispatches z = 1).

#extension GL_GOOGLE_include_directive : require
#include "facsmap/rig/gpu_interface.h"

layout(local_size_x_id = FACSMAP_SPEC_WORKGROUP_SIZE) in;

// The gathers go through texel buffers (lavapipe fetches texels for all lanes at once); the normals are stored into
// the frame, whose positions the texel view reads (the two never overlap).
layout(set = 0, binding = FACSMAP_NORMALS_TRIANGLES) uniform usamplerBuffer triangles;
layout(set = 0, binding = FACSMAP_NORMALS_VERTEX_TRIANGLE_OFFSETS) uniform usamplerBuffer vertexTriangleOffsets;
layout(set = 0, binding = FACSMAP_NORMALS_VERTEX_TRIANGLES) uniform usamplerBuffer vertexTriangles;
layout(set = 0, binding = FACSMAP_NORMALS_POSITIONS) uniform samplerBuffer positions; // (x, 0), (n, 0) a vertex
layout(std430, set = 0, binding = FACSMAP_NORMALS_FRAME) writeonly buffer Frame { vec4 frame[]; };

layout(push_constant) uniform Push { FACSMAP_NORMALS_PUSH_MEMBERS } pc;

void main() {
    const uint group = gl_WorkGroupID.y * gl_NumWorkGroups.x + gl_WorkGroupID.x;
    const uint v = group * gl_WorkGroupSize.x + gl_LocalInvocationID.x;
    if (v >= pc.vertices) {
        return;
    }
    const uint base = FACSMAP_PLAYER_FRAME_VEC4S * gl_WorkGroupID.z * pc.vertices;
    vec3 sum = vec3(0.0);
    const uint first = texelFetch(vertexTriangleOffsets, int(v)).x;
    const uint end = texelFetch(vertexTriangleOffsets, int(v + 1)).x;
    for (uint e = first; e < end; ++e) {
        const uvec3 t = texelFetch(triangles, int(texelFetch(vertexTriangles, int(e)).x)).xyz;
        const vec3 a = texelFetch(positions, int(base + FACSMAP_PLAYER_FRAME_VEC4S * t.x)).xyz;
        const vec3 e1 = texelFetch(positions, int(base + FACSMAP_PLAYER_FRAME_VEC4S * t.y)).xyz - a;
        const vec3 e2 = texelFetch(positions, int(base + FACSMAP_PLAYER_FRAME_VEC4S * t.z)).xyz - a;
        sum += vec3(e1.y * e2.z - e2.y * e1.z, e1.z * e2.x - e2.z * e1.x, e1.x * e2.y - e2.x * e1.y);
    }
    const float lengthSquared = dot(sum, sum);
    const vec3 n = lengthSquared > 0.0 ? sum / sqrt(lengthSquared) : vec3(0.0);
    frame[base + FACSMAP_PLAYER_FRAME_VEC4S * v + 1] = vec4(n, 0.0);
}
