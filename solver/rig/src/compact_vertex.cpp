#include "facsmap/rig/compact_vertex.hpp"

#include "playback_math.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <vector>

namespace facsmap {
namespace {

// The largest shape weight a frame can give each shape: 1 when driven by shape weights (clamped to [0, 1]), the sum
// of the AU table's |weights| when driven by AUs in [0, 1].
std::vector<float> largestShapeWeights(const PlaybackRig& rig) {
    std::vector<float> largest(rig.shapeCount, 1.0f);
    for (std::uint32_t j = 0; j < rig.shapeCount && j + 1 < rig.shapeAuOffsets.size(); ++j) {
        float sum = 0.0f;
        for (std::uint32_t e = rig.shapeAuOffsets[j]; e < rig.shapeAuOffsets[j + 1]; ++e) {
            sum += std::abs(rig.shapeAuWeights[e]);
        }
        largest[j] = std::max(largest[j], sum);
    }
    return largest;
}

// How far each template vertex can move along each axis: sum over shapes of the largest weight times |D|.
std::vector<float> templateReach(const PlaybackRig& rig) {
    const std::size_t n = rig.templateVertices;
    const std::vector<float> largest = largestShapeWeights(rig);
    std::vector<float> reach(3 * n, 0.0f);
    for (std::uint32_t j = 0; j < rig.shapeCount; ++j) {
        const float* d = rig.displacements.data() + std::size_t{j} * 3 * n;
        for (std::size_t i = 0; i < 3 * n; ++i) {
            reach[i] += largest[j] * std::abs(d[i]);
        }
    }
    return reach;
}

// A signed 8-bit step, rounded as the shader does; two's complement bits.
std::uint32_t snorm8(float value) {
    return static_cast<std::uint32_t>(static_cast<std::int32_t>(
        detail::roundHalfAwayFromZero(std::clamp(value, -1.0f, 1.0f) * FACSMAP_COMPACT_OCT_SCALE)));
}

std::uint32_t quantise(float value, float maximum) {
    return static_cast<std::uint32_t>(std::floor(std::clamp(value, 0.0f, maximum) + 0.5f));
}

} // namespace

PositionBox positionBox(const PlaybackRig& rig) {
    const std::vector<float> reach = templateReach(rig);
    double lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
    for (std::uint32_t i = 0; i < rig.denseVertices; ++i) {
        const std::uint32_t* r = rig.records.data() + std::size_t{kPlaybackRecordWords} * i;
        float c[3];
        std::memcpy(c, r + FACSMAP_RECORD_REST_WORD, sizeof c);
        const detail::DecodedRecord rec = detail::decodeRecord(r);
        for (int a = 0; a < 3; ++a) {
            double low = c[a], high = c[a];
            if (rec.w > 0.0f) {
                const std::uint32_t* t = rig.triangles.data() + std::size_t{3} * rec.triangle;
                double cornerLo = INFINITY, cornerHi = -INFINITY;
                for (int k = 0; k < 3; ++k) {
                    const double x = rig.restTemplate[std::size_t{3} * t[k] + a];
                    const double reachOf = reach[std::size_t{3} * t[k] + a];
                    cornerLo = std::min(cornerLo, x - reachOf);
                    cornerHi = std::max(cornerHi, x + reachOf);
                }
                const double d = std::abs(rec.d);
                low = c[a] + rec.w * (cornerLo - d);
                high = c[a] + rec.w * (cornerHi + d);
            }
            lo[a] = std::min(lo[a], low);
            hi[a] = std::max(hi[a], high);
        }
    }
    PositionBox box;
    if (rig.denseVertices == 0) {
        return box;
    }
    double largest = 0.0;
    for (int a = 0; a < 3; ++a) {
        largest = std::max(largest, hi[a] - lo[a]);
    }
    const double floorExtent = largest > 0.0 ? 1e-6 * largest : 1.0;
    for (int a = 0; a < 3; ++a) {
        // Widened by a millionth on both sides, so float rounding of a frame at the box's edge is not clamped.
        const double extent = std::max(hi[a] - lo[a], floorExtent);
        const double margin = 1e-6 * extent;
        box.origin[a] = static_cast<float>(lo[a] - margin);
        box.extent[a] = static_cast<float>(extent + 2.0 * margin);
    }
    return box;
}

std::uint32_t packOctahedral(float x, float y, float z) {
    const float l1 = std::abs(x) + std::abs(y) + std::abs(z);
    float u = l1 > 0.0f ? x / l1 : 0.0f;
    float v = l1 > 0.0f ? y / l1 : 0.0f;
    if (z < 0.0f) {
        const float fu = (1.0f - std::abs(v)) * (u >= 0.0f ? 1.0f : -1.0f);
        const float fv = (1.0f - std::abs(u)) * (v >= 0.0f ? 1.0f : -1.0f);
        u = fu;
        v = fv;
    }
    return (snorm8(u) & FACSMAP_COMPACT_OCT_MASK) |
           ((snorm8(v) & FACSMAP_COMPACT_OCT_MASK) << FACSMAP_COMPACT_OCT_V_SHIFT);
}

void unpackOctahedral(std::uint32_t bits, float& x, float& y, float& z) {
    float u = FACSMAP_COMPACT_OCT_DECODE(bits & FACSMAP_COMPACT_OCT_MASK);
    float v = FACSMAP_COMPACT_OCT_DECODE((bits >> FACSMAP_COMPACT_OCT_V_SHIFT) & FACSMAP_COMPACT_OCT_MASK);
    const float w = 1.0f - std::abs(u) - std::abs(v);
    const float t = std::max(-w, 0.0f);
    u += u >= 0.0f ? -t : t;
    v += v >= 0.0f ? -t : t;
    const detail::Vec3f n = detail::safeNormalize({u, v, w});
    x = n.x;
    y = n.y;
    z = n.z;
}

void packCompactVertex(const float position[3], const float normal[3], const PositionBox& box, std::uint32_t out[2]) {
    std::uint32_t q[3];
    for (int a = 0; a < 3; ++a) {
        q[a] = quantise((position[a] - box.origin[a]) * box.scale(a), FACSMAP_COMPACT_POSITION_MAX);
    }
    out[0] = q[0] | (q[1] << FACSMAP_COMPACT_HIGH_SHIFT);
    out[1] = q[2] | (packOctahedral(normal[0], normal[1], normal[2]) << FACSMAP_COMPACT_HIGH_SHIFT);
}

void unpackCompactVertex(const std::uint32_t words[2], const PositionBox& box, float position[3], float normal[3]) {
    const std::uint32_t q[3] = {words[0] & FACSMAP_COMPACT_LOW_MASK, words[0] >> FACSMAP_COMPACT_HIGH_SHIFT,
                                words[1] & FACSMAP_COMPACT_LOW_MASK};
    for (int a = 0; a < 3; ++a) {
        position[a] = box.origin[a] + float(q[a]) * box.step(a);
    }
    unpackOctahedral(words[1] >> FACSMAP_COMPACT_HIGH_SHIFT, normal[0], normal[1], normal[2]);
}

} // namespace facsmap
