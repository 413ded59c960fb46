#pragma once
// Private: the per-dense-vertex arithmetic of playback_rig.hpp, shared by buildPlaybackRig (for q(0), m(0)) and the
// CPU reference frame, written in the operation order of shaders/player_map.glsl.

#include "facsmap/rig/gpu_interface.h"

#include <cmath>
#include <cstdint>

namespace facsmap::detail {

struct Vec3f {
    float x = 0.0f, y = 0.0f, z = 0.0f;
};

inline Vec3f load3(const float* base, std::uint32_t index) {
    const float* p = base + std::size_t{3} * index;
    return {p[0], p[1], p[2]};
}

// Rounds half away from zero, the expression of the shaders' snorm packing (packSnorm10, packOctahedral).
inline float roundHalfAwayFromZero(float c) { return c >= 0.0f ? std::floor(c + 0.5f) : std::ceil(c - 0.5f); }

// Unit vector or zero (never NaN), as the shader's safeNormalize.
inline Vec3f safeNormalize(Vec3f v) {
    const float lengthSquared = v.x * v.x + v.y * v.y + v.z * v.z;
    if (!(lengthSquared > 0.0f)) {
        return {0.0f, 0.0f, 0.0f};
    }
    const float length = std::sqrt(lengthSquared);
    return {v.x / length, v.y / length, v.z / length};
}

struct DecodedRecord {
    std::uint32_t triangle;
    float w, b0, b1, b2, d;
};

inline DecodedRecord decodeRecord(const std::uint32_t* r) {
    DecodedRecord out{};
    out.triangle = FACSMAP_RECORD_TRIANGLE(r[FACSMAP_RECORD_TRIANGLE_WEIGHT_WORD]);
    out.w = FACSMAP_RECORD_WEIGHT(r[FACSMAP_RECORD_TRIANGLE_WEIGHT_WORD]);
    out.b1 = FACSMAP_RECORD_B1(r[FACSMAP_RECORD_BARYCENTRIC_WORD]);
    out.b2 = FACSMAP_RECORD_B2(r[FACSMAP_RECORD_BARYCENTRIC_WORD]);
    out.b0 = 1.0f - out.b1 - out.b2;
    float d;
    static_assert(sizeof(float) == sizeof(std::uint32_t));
    __builtin_memcpy(&d, &r[FACSMAP_RECORD_OFFSET_WORD], sizeof d);
    out.d = d;
    return out;
}

// q = b0 xa + b1 xb + b2 xc + d m, m = normalize(b0 na + b1 nb + b2 nc).
inline void surfacePoint(const DecodedRecord& rec, const std::uint32_t* triangles, const float* xs, const float* ns,
                         Vec3f& q, Vec3f& m) {
    const std::uint32_t* t = triangles + std::size_t{3} * rec.triangle;
    const Vec3f xa = load3(xs, t[0]), xb = load3(xs, t[1]), xc = load3(xs, t[2]);
    const Vec3f na = load3(ns, t[0]), nb = load3(ns, t[1]), nc = load3(ns, t[2]);
    const Vec3f s{rec.b0 * na.x + rec.b1 * nb.x + rec.b2 * nc.x, rec.b0 * na.y + rec.b1 * nb.y + rec.b2 * nc.y,
                  rec.b0 * na.z + rec.b1 * nb.z + rec.b2 * nc.z};
    m = safeNormalize(s);
    q = {rec.b0 * xa.x + rec.b1 * xb.x + rec.b2 * xc.x + rec.d * m.x,
         rec.b0 * xa.y + rec.b1 * xb.y + rec.b2 * xc.y + rec.d * m.y,
         rec.b0 * xa.z + rec.b1 * xb.z + rec.b2 * xc.z + rec.d * m.z};
}

} // namespace facsmap::detail
