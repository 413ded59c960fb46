// Shared by the compute rasteriser's passes (raster_points.comp, raster_triangles.comp, raster_resolve.glsl;
// engine/render/src/compute_raster.cpp records them). Every pixel holds one 64-bit word, depth << 32 | primitive:
// the depth is NDC z in [0, 1], whose float bits order as the floats do, so one atomicMin keeps the nearest
// primitive, and the lower index among equal depths. The result does not depend on the order the invocations run in.
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_shader_explicit_arithmetic_types_int64 : require
#extension GL_EXT_shader_atomic_int64 : require
#include "facsmap/rig/gpu_interface.h"

layout(local_size_x_id = 0) in;
// True for a renderer of compact frames (RendererOptions::compactBox): a constant, so neither pipeline carries the
// other's decoding (lavapipe runs both sides of a branch; a push-constant branch cost the 1M mesh 13 of its 78 ms).
layout(constant_id = FACSMAP_SPEC_RASTER_COMPACT) const bool compactVertices = false;

layout(push_constant) uniform RasterPush { FACSMAP_RASTER_PUSH_MEMBERS } pc;

layout(std430, set = 0, binding = FACSMAP_RASTER_VERTICES) readonly buffer Vertices { uint words[]; } vertices;
layout(std430, set = 0, binding = FACSMAP_RASTER_INDICES) readonly buffer Indices { uint indices[]; } triangles;
layout(std430, set = 0, binding = FACSMAP_RASTER_VISIBILITY) buffer Visibility { uint64_t pixels[]; } visibility;
layout(std430, set = 0, binding = FACSMAP_RASTER_IMAGE) writeonly buffer Image { uint pixels[]; } image;
layout(std140, set = 0, binding = FACSMAP_RASTER_PARAMS) uniform Params { FACSMAP_RASTER_PARAMS_MEMBERS } params;
// The same words for plain reads: lavapipe fetches a texel for all 8 lanes at once but loads a storage buffer lane by
// lane. A read may be stale while the raster pass runs (another invocation's atomicMin not yet seen); words only
// decrease, so a stale word is never below the current one and at worst costs an atomic that changes nothing.
layout(set = 0, binding = FACSMAP_RASTER_VISIBILITY_TEXELS) uniform usamplerBuffer visibilityTexels;

uint invocationIndex() {
    return (gl_WorkGroupID.y * gl_NumWorkGroups.x + gl_WorkGroupID.x) * gl_WorkGroupSize.x + gl_LocalInvocationID.x;
}

uint vertexStride() {
    if (compactVertices) return uint(FACSMAP_COMPACT_VERTEX_WORDS);
    return pc.floatNormals != 0u ? uint(FACSMAP_FLOAT_VERTEX_WORDS) : uint(FACSMAP_PACKED_VERTEX_WORDS);
}

vec3 vertexPosition(uint v) {
    const uint base = v * vertexStride();
    if (compactVertices) {
        const uint xy = vertices.words[base], z = vertices.words[base + 1u];
        const uvec3 q = uvec3(xy & FACSMAP_COMPACT_LOW_MASK, xy >> FACSMAP_COMPACT_HIGH_SHIFT, z & FACSMAP_COMPACT_LOW_MASK);
        return params.boxOrigin.xyz + vec3(q) * params.boxStep.xyz;
    }
    return vec3(uintBitsToFloat(vertices.words[base]), uintBitsToFloat(vertices.words[base + 1u]),
                uintBitsToFloat(vertices.words[base + 2u]));
}

// compact_vertex.cpp's unpackOctahedral: unit length, as the other formats' normals (the triangles' resolve
// interpolates them).
vec3 octahedralNormal(uint bits) {
    vec2 o = vec2(FACSMAP_COMPACT_OCT_DECODE(bits & FACSMAP_COMPACT_OCT_MASK),
                  FACSMAP_COMPACT_OCT_DECODE((bits >> FACSMAP_COMPACT_OCT_V_SHIFT) & FACSMAP_COMPACT_OCT_MASK));
    const float w = 1.0 - abs(o.x) - abs(o.y);
    const float t = max(-w, 0.0);
    o += vec2(o.x >= 0.0 ? -t : t, o.y >= 0.0 ? -t : t);
    return normalize(vec3(o, w));
}

vec3 vertexNormal(uint v) {
    const uint base = v * vertexStride();
    if (compactVertices) {
        return octahedralNormal(vertices.words[base + 1u] >> FACSMAP_COMPACT_HIGH_SHIFT);
    }
    if (pc.floatNormals != 0u) {
        return vec3(uintBitsToFloat(vertices.words[base + 3u]), uintBitsToFloat(vertices.words[base + 4u]),
                    uintBitsToFloat(vertices.words[base + 5u]));
    }
    const uint packed = vertices.words[base + 3u];
    return vec3(FACSMAP_SNORM10_DECODE(FACSMAP_SNORM10_X_BITS(packed)),
                FACSMAP_SNORM10_DECODE(FACSMAP_SNORM10_Y_BITS(packed)),
                FACSMAP_SNORM10_DECODE(FACSMAP_SNORM10_Z_BITS(packed)));
}

// Clip-space position -> (pixel x, pixel y, NDC z): pixel (i, j) covers [i, i + 1) x [j, j + 1), row 0 at the top
// (NDC y = -1, as the graphics pipeline's viewport maps it).
vec3 toScreen(vec4 clip) {
    const vec3 ndc = clip.xyz / clip.w;
    return vec3((ndc.xy * 0.5 + 0.5) * vec2(pc.width, pc.height), ndc.z);
}

uint64_t visibilityAt(uint pixel) {
    const uvec2 halves = texelFetch(visibilityTexels, int(pixel)).xy; // low word first
    return (uint64_t(halves.y) << 32) | uint64_t(halves.x);
}

// Twice the signed area of (a, b, p): the edge function of a triangle's edge a -> b at p.
float edge(vec2 a, vec2 b, vec2 p) { return (b.x - a.x) * (p.y - a.y) - (b.y - a.y) * (p.x - a.x); }

uint64_t visibilityWord(float depth, uint primitive) {
    return (uint64_t(floatBitsToUint(depth)) << 32) | uint64_t(primitive);
}

// Keeps `word` at pixel (x, y) when it is nearer. The plain read first skips most atomics (occluded and repeated
// writes).
void depthTest(int x, int y, uint64_t word) {
    const uint p = uint(y) * pc.width + uint(x);
    if (visibilityAt(p) > word) {
        atomicMin(visibility.pixels[p], word);
    }
}
