// Player, step 3 of 3 (included by player_map_packed.comp, _float.comp and _compact.comp): every active dense vertex
// through its record (gpu_interface.h: on the device three words, barycentrics, rest normal, triangle and offset)
// and its rest complement c and falloff w, from the rest table where its group's mask has its bit (c = 0, w = 1
// where not). Records, triangles, the template frame and the active-block list are read through uniform texel
// buffers: lavapipe loads storage buffers lane by lane with a branch per load instruction but fetches texels for
// all lanes at once.
//   q = b0 xa + b1 xb + b2 xc + d m,  m = normalize(b0 na + b1 nb + b2 nc),  p = c + w q,  n = normalize(cn + w m).
// The three corners are gathered from the template frame by the rig's triangles (one uvec4 and six texels). With
// FACSMAP_CROWD_MAP (crowd_map_*.comp) workgroup z is a crowd instance: its own template frame, its output range.
// Workgroups run over the chunk's ACTIVE blocks only (blocks holding a vertex with falloff weight > 0): the output
// of a block of still vertices holds the rest frame from the start and is never touched again.

#extension GL_GOOGLE_include_directive : require
#include "facsmap/rig/gpu_interface.h"

layout(local_size_x_id = FACSMAP_SPEC_WORKGROUP_SIZE) in;
layout(constant_id = FACSMAP_SPEC_RGB_RECORDS) const bool rgbRecords = false;

#ifdef FACSMAP_CROWD_MAP
// Up to four bands' output ranges (gpu_interface.h), written one of them by workgroup z / pc.bandInstances.
#if defined(PLAYER_OUTPUT_FLOAT) || defined(PLAYER_OUTPUT_COMPACT)
layout(std430, set = 0, binding = 0) writeonly buffer Output0 { uvec2 pairs0[]; };
layout(std430, set = 0, binding = 1) writeonly buffer Output1 { uvec2 pairs1[]; };
layout(std430, set = 0, binding = 2) writeonly buffer Output2 { uvec2 pairs2[]; };
layout(std430, set = 0, binding = 3) writeonly buffer Output3 { uvec2 pairs3[]; };
#else
layout(std430, set = 0, binding = 0) writeonly buffer Output0 { uvec4 vertices0[]; };
layout(std430, set = 0, binding = 1) writeonly buffer Output1 { uvec4 vertices1[]; };
layout(std430, set = 0, binding = 2) writeonly buffer Output2 { uvec4 vertices2[]; };
layout(std430, set = 0, binding = 3) writeonly buffer Output3 { uvec4 vertices3[]; };
#endif
layout(set = 0, binding = FACSMAP_CROWD_MAP_RECORDS) uniform usamplerBuffer records;
layout(set = 0, binding = FACSMAP_CROWD_MAP_ACTIVE_BLOCKS) uniform usamplerBuffer activeBlocks; // R32_UINT
layout(set = 0, binding = FACSMAP_CROWD_MAP_RESTS) uniform samplerBuffer rests;
layout(set = 0, binding = FACSMAP_CROWD_MAP_REST_GROUPS) uniform usamplerBuffer restGroups;
layout(set = 0, binding = FACSMAP_CROWD_MAP_FRAME) uniform samplerBuffer frames; // (x, 0), (n, 0) a vertex
layout(set = 0, binding = FACSMAP_CROWD_MAP_TRIANGLES) uniform usamplerBuffer triangles;
layout(push_constant) uniform Push { FACSMAP_CROWD_MAP_PUSH_MEMBERS } pc;
#else
#if defined(PLAYER_OUTPUT_FLOAT) || defined(PLAYER_OUTPUT_COMPACT)
layout(std430, set = 0, binding = FACSMAP_MAP_OUTPUT) writeonly buffer Output {
    uvec2 outputPairs[]; // three a vertex (float), one (compact)
};
#else
layout(std430, set = 0, binding = FACSMAP_MAP_OUTPUT) writeonly buffer Output {
    uvec4 outputVertices[]; // one store a vertex
};
#endif
// R32G32B32_UINT, a vertex of the chunk a texel (or R32_UINT, three: rgbRecords below).
layout(set = 0, binding = FACSMAP_MAP_RECORDS) uniform usamplerBuffer records;
layout(set = 0, binding = FACSMAP_MAP_ACTIVE_BLOCKS) uniform usamplerBuffer activeBlocks; // R32_UINT
layout(set = 0, binding = FACSMAP_MAP_RESTS) uniform samplerBuffer rests;           // the chunk's rest table
layout(set = 0, binding = FACSMAP_MAP_REST_GROUPS) uniform usamplerBuffer restGroups; // the chunk's masks
layout(set = 0, binding = FACSMAP_MAP_FRAME) uniform samplerBuffer frames;        // (x, 0), (n, 0) a vertex
layout(set = 0, binding = FACSMAP_MAP_TRIANGLES) uniform usamplerBuffer triangles; // a, b, c, 0
layout(push_constant) uniform Push { FACSMAP_MAP_PUSH_MEMBERS } pc;
#endif

vec3 safeNormalize(vec3 v) {
    const float lengthSquared = v.x * v.x + v.y * v.y + v.z * v.z;
    return lengthSquared > 0.0 ? v / sqrt(lengthSquared) : vec3(0.0);
}

float snorm10Component(uint bits) { return FACSMAP_SNORM10_DECODE(bits); }

// Rounds half away from zero, as playback_rig.cpp's packSnorm10.
uint packSnorm10(vec3 v) {
    const vec3 c = clamp(v, -1.0, 1.0) * FACSMAP_SNORM10_SCALE;
    const ivec3 q = ivec3(mix(ceil(c - 0.5), floor(c + 0.5), greaterThanEqual(c, vec3(0.0))));
    return FACSMAP_SNORM10_PACK(uint(q.x), uint(q.y), uint(q.z));
}

// compact_vertex.cpp's packOctahedral and packCompactVertex, in the same operation order (precise: no contraction).
uint packOctahedral(vec3 n) {
    const float l1 = abs(n.x) + abs(n.y) + abs(n.z);
    vec2 o = l1 > 0.0 ? n.xy / l1 : vec2(0.0);
    if (n.z < 0.0) {
        o = (1.0 - abs(o.yx)) * vec2(o.x >= 0.0 ? 1.0 : -1.0, o.y >= 0.0 ? 1.0 : -1.0);
    }
    precise const vec2 c = clamp(o, -1.0, 1.0) * FACSMAP_COMPACT_OCT_SCALE;
    const ivec2 q = ivec2(mix(ceil(c - 0.5), floor(c + 0.5), greaterThanEqual(c, vec2(0.0))));
    return (uint(q.x) & FACSMAP_COMPACT_OCT_MASK) | ((uint(q.y) & FACSMAP_COMPACT_OCT_MASK) << FACSMAP_COMPACT_OCT_V_SHIFT);
}

uvec2 packCompact(vec3 p, vec3 n) {
    precise const vec3 t = (p - vec3(pc.boxOriginX, pc.boxOriginY, pc.boxOriginZ)) *
                           vec3(pc.boxScaleX, pc.boxScaleY, pc.boxScaleZ);
    const uvec3 q = uvec3(floor(clamp(t, 0.0, FACSMAP_COMPACT_POSITION_MAX) + 0.5));
    return uvec2(q.x | (q.y << FACSMAP_COMPACT_HIGH_SHIFT), q.z | (packOctahedral(n) << FACSMAP_COMPACT_HIGH_SHIFT));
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
    // The record's three words (gpu_interface.h): barycentrics, rest normal | triangle high bits, triangle | offset.
    const uvec3 r = rgbRecords ? texelFetch(records, int(i)).xyz
                               : uvec3(texelFetch(records, int(3 * i)).x, texelFetch(records, int(3 * i + 1)).x,
                                       texelFetch(records, int(3 * i + 2)).x);
    const uint w1 = r.x;
    const uint cnBits = r.y & FACSMAP_DEVICE_REST_NORMAL_MASK;
    const uint triangle = FACSMAP_DEVICE_TRIANGLE(r.y, r.z);
    const float d = float(int(r.z) >> 16) * pc.offsetScale; // snorm16, as the host record's value
    // Every lane fetches (the index of one without a rest texel is that of the next one, or the trailing zero).
    const uvec2 restGroup = texelFetch(restGroups, int(i / FACSMAP_REST_GROUP)).xy;
    const uint bit = i % FACSMAP_REST_GROUP;
    const vec4 restTexel = texelFetch(rests, int(restGroup.y + bitCount(restGroup.x & ((1u << bit) - 1u))));
    const bool hasRest = ((restGroup.x >> bit) & 1u) != 0u;
    const vec3 c = hasRest ? restTexel.xyz : vec3(0.0); // (c, w) where c != 0 or w != 1
    const float w = hasRest ? restTexel.w : 1.0;

    const float b1 = FACSMAP_RECORD_B1(w1);
    const float b2 = FACSMAP_RECORD_B2(w1);
    const float b0 = 1.0 - b1 - b2;
    // The instance's template frame: a crowd's are one after another, a Player has one.
#ifdef FACSMAP_CROWD_MAP
    const int frame = int(FACSMAP_PLAYER_FRAME_VEC4S * (pc.firstInstance + gl_WorkGroupID.z) * pc.templateVertices);
    const uint band = gl_WorkGroupID.z / pc.bandInstances;
    const uint outIndex = (gl_WorkGroupID.z - band * pc.bandInstances) * pc.outputStride + i;
#else
    const int frame = 0;
    const uint outIndex = i;
#endif
    const uvec4 tri = texelFetch(triangles, int(triangle)); // a, b, c, 0
    const int ia = frame + int(FACSMAP_PLAYER_FRAME_VEC4S * tri.x);
    const int ib = frame + int(FACSMAP_PLAYER_FRAME_VEC4S * tri.y);
    const int ic = frame + int(FACSMAP_PLAYER_FRAME_VEC4S * tri.z);
    const vec3 xa = texelFetch(frames, ia).xyz, xb = texelFetch(frames, ib).xyz, xc = texelFetch(frames, ic).xyz;
    const vec3 na = texelFetch(frames, ia + 1).xyz, nb = texelFetch(frames, ib + 1).xyz,
               nc = texelFetch(frames, ic + 1).xyz;

    const vec3 m = safeNormalize(b0 * na + b1 * nb + b2 * nc);
    const vec3 q = b0 * xa + b1 * xb + b2 * xc + d * m;
    const vec3 p = c + w * q;
    const vec3 cn = 2.0 * vec3(snorm10Component(FACSMAP_SNORM10_X_BITS(cnBits)),
                               snorm10Component(FACSMAP_SNORM10_Y_BITS(cnBits)),
                               snorm10Component(FACSMAP_SNORM10_Z_BITS(cnBits)));
#ifdef PLAYER_OUTPUT_COMPACT
    // The octahedral projection divides by the L1 norm anyway: the direction needs no normalisation first (the
    // CPU reference packs the unit normal; the two round to the same 8-bit steps but where a float falls either side).
    const vec3 n = cn + w * m;
#else
    const vec3 n = safeNormalize(cn + w * m);
#endif
#ifdef FACSMAP_CROWD_MAP
#ifdef PLAYER_OUTPUT_COMPACT
    const uvec2 v = packCompact(p, n);
    if (band == 0) {
        pairs0[outIndex] = v;
    } else if (band == 1) {
        pairs1[outIndex] = v;
    } else if (band == 2) {
        pairs2[outIndex] = v;
    } else {
        pairs3[outIndex] = v;
    }
#elif defined(PLAYER_OUTPUT_FLOAT)
    const uint o = 3 * outIndex;
    const uvec2 a = floatBitsToUint(p.xy), b = floatBitsToUint(vec2(p.z, n.x)), e = floatBitsToUint(n.yz);
    if (band == 0) {
        pairs0[o] = a;
        pairs0[o + 1] = b;
        pairs0[o + 2] = e;
    } else if (band == 1) {
        pairs1[o] = a;
        pairs1[o + 1] = b;
        pairs1[o + 2] = e;
    } else if (band == 2) {
        pairs2[o] = a;
        pairs2[o + 1] = b;
        pairs2[o + 2] = e;
    } else {
        pairs3[o] = a;
        pairs3[o + 1] = b;
        pairs3[o + 2] = e;
    }
#else
    const uvec4 v = uvec4(floatBitsToUint(p), packSnorm10(n));
    if (band == 0) {
        vertices0[outIndex] = v;
    } else if (band == 1) {
        vertices1[outIndex] = v;
    } else if (band == 2) {
        vertices2[outIndex] = v;
    } else {
        vertices3[outIndex] = v;
    }
#endif
#elif defined(PLAYER_OUTPUT_COMPACT)
    outputPairs[outIndex] = packCompact(p, n);
#elif defined(PLAYER_OUTPUT_FLOAT)
    const uint o = 3 * outIndex;
    outputPairs[o] = floatBitsToUint(p.xy);
    outputPairs[o + 1] = floatBitsToUint(vec2(p.z, n.x));
    outputPairs[o + 2] = floatBitsToUint(n.yz);
#else
    outputVertices[outIndex] = uvec4(floatBitsToUint(p), packSnorm10(n));
#endif
}
