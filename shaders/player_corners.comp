#version 450
// Player, step 2b (after the normals): each binding triangle's corner positions and normals gathered once into
// 5 vec4s, so the map step reads a triangle with 5 vector loads instead of 1 + 6 (lavapipe loads storage buffers lane
// by lane with a branch per load instruction: the number of loads, not the bytes, bounds the map step there).
// Layout per triangle: (xa, xb.x), (xb.yz, xc.xy), (xc.z, na), (nb, nc.x), (nc.yz, 0, 0).

#extension GL_GOOGLE_include_directive : require
#include "facsmap/rig/gpu_interface.h"

layout(local_size_x_id = FACSMAP_SPEC_WORKGROUP_SIZE) in;

layout(set = 0, binding = FACSMAP_CORNERS_FRAME) uniform samplerBuffer frame; // (x, 0), (n, 0): gathered texels
layout(set = 0, binding = FACSMAP_CORNERS_TRIANGLES) uniform usamplerBuffer triangles; // a, b, c, 0
layout(std430, set = 0, binding = FACSMAP_CORNERS_CORNERS) writeonly buffer Corners {
    vec4 corners[]; // FACSMAP_PLAYER_CORNER_TEXELS per triangle
};

layout(push_constant) uniform Push { FACSMAP_CORNERS_PUSH_MEMBERS } pc;

void main() {
    const uint group = gl_WorkGroupID.y * gl_NumWorkGroups.x + gl_WorkGroupID.x;
    const uint t = group * gl_WorkGroupSize.x + gl_LocalInvocationID.x;
    if (t >= pc.triangles) {
        return;
    }
    const uvec3 corners3 = FACSMAP_PLAYER_FRAME_VEC4S * texelFetch(triangles, int(t)).xyz;
    const uint ia = corners3.x, ib = corners3.y, ic = corners3.z;
    const vec3 xa = texelFetch(frame, int(ia)).xyz, xb = texelFetch(frame, int(ib)).xyz,
               xc = texelFetch(frame, int(ic)).xyz;
    const vec3 na = texelFetch(frame, int(ia + 1)).xyz, nb = texelFetch(frame, int(ib + 1)).xyz,
               nc = texelFetch(frame, int(ic + 1)).xyz;
    corners[FACSMAP_PLAYER_CORNER_TEXELS * t] = vec4(xa, xb.x);
    corners[FACSMAP_PLAYER_CORNER_TEXELS * t + 1] = vec4(xb.yz, xc.xy);
    corners[FACSMAP_PLAYER_CORNER_TEXELS * t + 2] = vec4(xc.z, na);
    corners[FACSMAP_PLAYER_CORNER_TEXELS * t + 3] = vec4(nb, nc.x);
    corners[FACSMAP_PLAYER_CORNER_TEXELS * t + 4] = vec4(nc.yz, 0.0, 0.0);
}
