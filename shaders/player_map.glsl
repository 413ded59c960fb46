// Player, step 3 of 3 (included by player_map_packed.comp and player_map_float.comp): every active dense vertex
// through its 28-byte record (solver/playback_rig.hpp):
//   q = b0 xa + b1 xb + b2 xc + d m,  m = normalize(b0 na + b1 nb + b2 nc),  p = c + w q,  n = normalize(cn + w m).
// Workgroups run over the chunk's ACTIVE blocks only (blocks holding a vertex with falloff weight > 0): the output
// of a block of still vertices holds the rest frame from the start and is never touched again.

layout(local_size_x_id = 0) in;

layout(std430, set = 0, binding = 0) readonly buffer Records { uint records[]; };     // 7 words per vertex
layout(std430, set = 0, binding = 1) readonly buffer Triangles { uint triangles[]; };
layout(std430, set = 0, binding = 2) readonly buffer Frame { vec4 frame[]; };         // (x, 0), (n, 0)
layout(std430, set = 0, binding = 3) readonly buffer ActiveBlocks { uint activeBlocks[]; };
layout(std430, set = 0, binding = 4) writeonly buffer Output { uint outputWords[]; };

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
    const uint i = activeBlocks[pc.listOffset + group] * gl_WorkGroupSize.x + gl_LocalInvocationID.x;
    if (i >= pc.vertices) {
        return;
    }
    const uint r = 7 * i;
    const uint w0 = records[r];
    const uint w1 = records[r + 1];
    const float d = uintBitsToFloat(records[r + 2]);
    const vec3 c = vec3(uintBitsToFloat(records[r + 3]), uintBitsToFloat(records[r + 4]),
                        uintBitsToFloat(records[r + 5]));
    const uint cnBits = records[r + 6];

    const uint t = 3 * (w0 & 0xFFFFFu);
    const float w = float(w0 >> 20) * (1.0 / 4095.0);
    const float b1 = float(w1 & 0xFFFFu) * (1.0 / 65535.0);
    const float b2 = float(w1 >> 16) * (1.0 / 65535.0);
    const float b0 = 1.0 - b1 - b2;
    const uint ia = 2 * triangles[t];
    const uint ib = 2 * triangles[t + 1];
    const uint ic = 2 * triangles[t + 2];

    const vec3 m = safeNormalize(b0 * frame[ia + 1].xyz + b1 * frame[ib + 1].xyz + b2 * frame[ic + 1].xyz);
    const vec3 q = b0 * frame[ia].xyz + b1 * frame[ib].xyz + b2 * frame[ic].xyz + d * m;
    const vec3 p = c + w * q;
    const vec3 cn = 2.0 * vec3(snorm10Component(cnBits & 0x3FFu), snorm10Component((cnBits >> 10) & 0x3FFu),
                               snorm10Component((cnBits >> 20) & 0x3FFu));
    const vec3 n = safeNormalize(cn + w * m);
#ifdef PLAYER_OUTPUT_FLOAT
    const uint o = 6 * i;
    outputWords[o] = floatBitsToUint(p.x);
    outputWords[o + 1] = floatBitsToUint(p.y);
    outputWords[o + 2] = floatBitsToUint(p.z);
    outputWords[o + 3] = floatBitsToUint(n.x);
    outputWords[o + 4] = floatBitsToUint(n.y);
    outputWords[o + 5] = floatBitsToUint(n.z);
#else
    const uint o = 4 * i;
    outputWords[o] = floatBitsToUint(p.x);
    outputWords[o + 1] = floatBitsToUint(p.y);
    outputWords[o + 2] = floatBitsToUint(p.z);
    outputWords[o + 3] = packSnorm10(n);
#endif
}
