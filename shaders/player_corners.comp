#version 450
// Player, step 2b (after the normals): each binding triangle's corner positions and normals gathered once into
// 5 vec4s, so the map step reads a triangle with 5 vector loads instead of 1 + 6 (lavapipe loads storage buffers lane
// by lane with a branch per load instruction: the number of loads, not the bytes, bounds the map step there).
// Layout per triangle: (xa, xb.x), (xb.yz, xc.xy), (xc.z, na), (nb, nc.x), (nc.yz, 0, 0).

layout(local_size_x_id = 0) in;

layout(std430, set = 0, binding = 0) readonly buffer Triangles { uint triangles[]; };
layout(std430, set = 0, binding = 1) readonly buffer Frame { vec4 frame[]; };          // (x, 0), (n, 0)
layout(std430, set = 0, binding = 2) writeonly buffer Corners { vec4 corners[]; };     // 5 per triangle

layout(push_constant) uniform Push {
    uint triangles;
} pc;

void main() {
    const uint group = gl_WorkGroupID.y * gl_NumWorkGroups.x + gl_WorkGroupID.x;
    const uint t = group * gl_WorkGroupSize.x + gl_LocalInvocationID.x;
    if (t >= pc.triangles) {
        return;
    }
    const uint ia = 2 * triangles[3 * t];
    const uint ib = 2 * triangles[3 * t + 1];
    const uint ic = 2 * triangles[3 * t + 2];
    const vec3 xa = frame[ia].xyz, xb = frame[ib].xyz, xc = frame[ic].xyz;
    const vec3 na = frame[ia + 1].xyz, nb = frame[ib + 1].xyz, nc = frame[ic + 1].xyz;
    corners[5 * t] = vec4(xa, xb.x);
    corners[5 * t + 1] = vec4(xb.yz, xc.xy);
    corners[5 * t + 2] = vec4(xc.z, na);
    corners[5 * t + 3] = vec4(nb, nc.x);
    corners[5 * t + 4] = vec4(nc.yz, 0.0, 0.0);
}
