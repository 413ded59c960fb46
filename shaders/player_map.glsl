// Player, step 3 of 3 (included by player_map_packed.comp and player_map_float.comp): every active dense vertex
// through its record (solver/playback_rig.hpp's 7 words, padded to 8 on the device so it is read as two uvec4).
// Records, triangle corners and the active-block list are read through uniform texel buffers: lavapipe loads storage
// buffers lane by lane with a branch per load instruction but fetches texels for all lanes at once.
//   q = b0 xa + b1 xb + b2 xc + d m,  m = normalize(b0 na + b1 nb + b2 nc),  p = c + w q,  n = normalize(cn + w m).
// Workgroups run over the chunk's ACTIVE blocks only (blocks holding a vertex with falloff weight > 0): the output
// of a block of still vertices holds the rest frame from the start and is never touched again.

layout(local_size_x_id = 0) in;

#ifdef PLAYER_OUTPUT_FLOAT
layout(std430, set = 0, binding = 0) writeonly buffer Output { uvec2 outputPairs[]; }; // three a vertex
#else
layout(std430, set = 0, binding = 0) writeonly buffer Output { uvec4 outputVertices[]; }; // one store a vertex
#endif
layout(set = 0, binding = 1) uniform usamplerBuffer records; // R32G32B32A32_UINT, 2 texels a vertex of the chunk
// Corner positions and normals of each template triangle (player_corners.comp), 5 R32G32B32A32_SFLOAT texels each.
layout(set = 0, binding = 2) uniform samplerBuffer corners;
layout(set = 0, binding = 3) uniform usamplerBuffer activeBlocks; // R32_UINT

layout(push_constant) uniform Push {
    uint vertices;    // of this chunk
    uint listOffset;  // first entry of this chunk in activeBlocks
    uint blockCount;  // active blocks of this chunk
} pc;

vec3 safeNormalize(vec3 v) {
    const float lengthSquared = v.x * v.x + v.y * v.y + v.z * v.z;
    return lengthSquared > 0.0 ? v / sqrt(lengthSquared) : vec3(0.0);
}

float snorm10Component(uint bits) {
    return max(float(int(bits << 22) >> 22) / 511.0, -1.0);
}

uint packSnorm10(vec3 v) {
    const vec3 c = clamp(v, -1.0, 1.0) * 511.0;
    const ivec3 q = ivec3(mix(ceil(c - 0.5), floor(c + 0.5), greaterThanEqual(c, vec3(0.0))));
    return (uint(q.x) & 0x3FFu) | ((uint(q.y) & 0x3FFu) << 10) | ((uint(q.z) & 0x3FFu) << 20);
}

void main() {
    const uint group = gl_WorkGroupID.y * gl_NumWorkGroups.x + gl_WorkGroupID.x;
    if (group >= pc.blockCount) {
        return;
    }
    const uint i = texelFetch(activeBlocks, int(pc.listOffset + group)).x * gl_WorkGroupSize.x + gl_LocalInvocationID.x;
    if (i >= pc.vertices) {
        return;
    }
    const uvec4 r0 = texelFetch(records, int(2 * i));
    const uvec4 r1 = texelFetch(records, int(2 * i + 1));
    const uint w0 = r0.x;
    const uint w1 = r0.y;
    const float d = uintBitsToFloat(r0.z);
    const vec3 c = vec3(uintBitsToFloat(r0.w), uintBitsToFloat(r1.x), uintBitsToFloat(r1.y));
    const uint cnBits = r1.z;

    const int t = 5 * int(w0 & 0xFFFFFu);
    const float w = float(w0 >> 20) * (1.0 / 4095.0);
    const float b1 = float(w1 & 0xFFFFu) * (1.0 / 65535.0);
    const float b2 = float(w1 >> 16) * (1.0 / 65535.0);
    const float b0 = 1.0 - b1 - b2;
    const vec4 k0 = texelFetch(corners, t), k1 = texelFetch(corners, t + 1), k2 = texelFetch(corners, t + 2),
               k3 = texelFetch(corners, t + 3), k4 = texelFetch(corners, t + 4);
    const vec3 xa = k0.xyz, xb = vec3(k0.w, k1.xy), xc = vec3(k1.zw, k2.x);
    const vec3 na = k2.yzw, nb = k3.xyz, nc = vec3(k3.w, k4.xy);

    const vec3 m = safeNormalize(b0 * na + b1 * nb + b2 * nc);
    const vec3 q = b0 * xa + b1 * xb + b2 * xc + d * m;
    const vec3 p = c + w * q;
    const vec3 cn = 2.0 * vec3(snorm10Component(cnBits & 0x3FFu), snorm10Component((cnBits >> 10) & 0x3FFu),
                               snorm10Component((cnBits >> 20) & 0x3FFu));
    const vec3 n = safeNormalize(cn + w * m);
#ifdef PLAYER_OUTPUT_FLOAT
    const uint o = 3 * i;
    outputPairs[o] = floatBitsToUint(p.xy);
    outputPairs[o + 1] = floatBitsToUint(vec2(p.z, n.x));
    outputPairs[o + 2] = floatBitsToUint(n.yz);
#else
    outputVertices[i] = uvec4(floatBitsToUint(p), packSnorm10(n));
#endif
}
