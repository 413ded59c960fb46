#include "facsmap/rig/frame_reference.hpp"

#include "facsmap/animation/curve.hpp"
#include "facsmap/core/error.hpp"

#include "facsmap/core/detail/parallel_for.hpp"
#include "playback_math.hpp"

#include <algorithm>
#include <cstring>
#include <string>
#include <thread>

namespace facsmap {

std::vector<float> clampedWeights(std::span<const float> weights) {
    std::vector<float> out(weights.size());
    for (std::size_t k = 0; k < weights.size(); ++k) {
        out[k] = std::clamp(weights[k], 0.0f, 1.0f); // GLSL clamp(x, 0.0, 1.0) on finite weights
    }
    return out;
}

std::vector<float> auWeightsFromCurves(const PlaybackCurves& curves, float t) {
    const std::size_t auCount = curves.offsets.empty() ? 0 : curves.offsets.size() - 1;
    std::vector<float> weights(auCount, 0.0f);
    for (std::size_t a = 0; a < auCount; ++a) {
        float sum = 0.0f;
        for (std::uint32_t c = curves.offsets[a]; c < curves.offsets[a + 1]; ++c) {
            CurveSegments segments;
            std::memcpy(static_cast<void*>(&segments), curves.curves.data() + std::size_t{FACSMAP_CURVE_FLOATS} * c,
                        sizeof segments);
            sum += evaluateSegments(segments, t);
        }
        weights[a] = std::clamp(sum, 0.0f, 1.0f);
    }
    return weights;
}

std::vector<float> shapeWeightsFromAus(const PlaybackRig& rig, std::span<const float> auWeights) {
    if (auWeights.size() != rig.auCount()) {
        throw InvalidInput("shapeWeightsFromAus: " + std::to_string(auWeights.size()) + " AU weights for a rig of " +
                           std::to_string(rig.auCount()) + " AUs");
    }
    std::vector<float> shapes(rig.shapeCount, 0.0f);
    for (std::uint32_t j = 0; j < rig.shapeCount; ++j) {
        float s = 0.0f;
        for (std::uint32_t e = rig.shapeAuOffsets[j]; e < rig.shapeAuOffsets[j + 1]; ++e) {
            s += rig.shapeAuWeights[e] * auWeights[rig.shapeAus[e]];
        }
        shapes[j] = s;
    }
    return shapes;
}

TemplateFrame templateFrame(const PlaybackRig& rig, std::span<const float> shapeWeights, unsigned threads) {
    if (shapeWeights.size() != rig.shapeCount) {
        throw InvalidInput("templateFrame: " + std::to_string(shapeWeights.size()) + " shape weights for a rig of " +
                           std::to_string(rig.shapeCount) + " shapes");
    }
    const std::size_t n = rig.templateVertices;
    TemplateFrame frame;
    frame.positions = rig.restTemplate;
    detail::runInChunks(n, threads, [&](std::size_t begin, std::size_t end) {
        for (std::uint32_t j = 0; j < rig.shapeCount; ++j) {
            const float s = shapeWeights[j];
            if (s == 0.0f) {
                continue;
            }
            const float* d = rig.displacements.data() + std::size_t{j} * 3 * n;
            for (std::size_t i = 3 * begin; i < 3 * end; ++i) {
                frame.positions[i] += s * d[i];
            }
        }
    });
    frame.normals = templateNormals(rig, frame.positions, threads);
    return frame;
}

DenseFrame mapDense(const PlaybackRig& rig, const TemplateFrame& deformed, unsigned threads) {
    const std::size_t n = rig.templateVertices;
    if (deformed.positions.size() != 3 * n || deformed.normals.size() != 3 * n) {
        throw InvalidInput("mapDense: the template frame does not match the rig's " + std::to_string(n) +
                           " template vertices");
    }
    const std::size_t dense = rig.denseVertices;
    DenseFrame out;
    out.positions.resize(3 * dense);
    out.normals.resize(3 * dense);
    detail::runInChunks(dense, threads, [&](std::size_t begin, std::size_t end) {
        for (std::size_t i = begin; i < end; ++i) {
            const std::uint32_t* r = rig.records.data() + std::size_t{kPlaybackRecordWords} * i;
            const detail::DecodedRecord rec = detail::decodeRecord(r);
            float c[3];
            std::memcpy(c, r + FACSMAP_RECORD_REST_WORD, sizeof c);
            float cn[3];
            unpackSnorm10(r[FACSMAP_RECORD_REST_NORMAL_WORD], cn[0], cn[1], cn[2]);
            detail::Vec3f q, m;
            detail::surfacePoint(rec, rig.triangles.data(), deformed.positions.data(), deformed.normals.data(), q, m);
            out.positions[3 * i] = c[0] + rec.w * q.x;
            out.positions[3 * i + 1] = c[1] + rec.w * q.y;
            out.positions[3 * i + 2] = c[2] + rec.w * q.z;
            const detail::Vec3f normal = detail::safeNormalize(
                {2.0f * cn[0] + rec.w * m.x, 2.0f * cn[1] + rec.w * m.y, 2.0f * cn[2] + rec.w * m.z});
            out.normals[3 * i] = normal.x;
            out.normals[3 * i + 1] = normal.y;
            out.normals[3 * i + 2] = normal.z;
        }
    });
    return out;
}

DenseFrame referenceFrame(const PlaybackRig& rig, std::span<const float> shapeWeights, unsigned threads) {
    return mapDense(rig, templateFrame(rig, shapeWeights, threads), threads);
}

} // namespace facsmap
