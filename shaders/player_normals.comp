#version 450
// Player, step 2 of 3: area-weighted unit vertex normals of the blended template, gathered over each vertex's
// incident triangles (CSR, ascending), so no float atomics and the same summation order as frame_reference.cpp.

layout(local_size_x_id = 0) in;

layout(std430, set = 0, binding = 0) readonly buffer Triangles { uint triangles[]; };
layout(std430, set = 0, binding = 1) readonly buffer VertexTriangleOffsets { uint vertexTriangleOffsets[]; };
layout(std430, set = 0, binding = 2) readonly buffer VertexTriangles { uint vertexTriangles[]; };
layout(std430, set = 0, binding = 3) buffer Frame { vec4 frame[]; }; // reads x (even), writes n (odd)

layout(push_constant) uniform Push {
    uint vertices;
} pc;

void main() {
    const uint group = gl_WorkGroupID.y * gl_NumWorkGroups.x + gl_WorkGroupID.x;
    const uint v = group * gl_WorkGroupSize.x + gl_LocalInvocationID.x;
    if (v >= pc.vertices) {
        return;
    }
    vec3 sum = vec3(0.0);
    for (uint e = vertexTriangleOffsets[v]; e < vertexTriangleOffsets[v + 1]; ++e) {
        const uint t = 3 * vertexTriangles[e];
        const vec3 a = frame[2 * triangles[t]].xyz;
        const vec3 e1 = frame[2 * triangles[t + 1]].xyz - a;
        const vec3 e2 = frame[2 * triangles[t + 2]].xyz - a;
        sum += vec3(e1.y * e2.z - e2.y * e1.z, e1.z * e2.x - e2.z * e1.x, e1.x * e2.y - e2.x * e1.y);
    }
    const float lengthSquared = dot(sum, sum);
    frame[2 * v + 1] = vec4(lengthSquared > 0.0 ? sum / sqrt(lengthSquared) : vec3(0.0), 0.0);
}
