#include "facsmap/rig/playback_rig.hpp"

#include "facsmap/core/error.hpp"
#include "facsmap/geometry/point_normals.hpp"

#include "facsmap/core/detail/parallel_for.hpp"
#include "playback_math.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>
#include <string>
#include <utility>

namespace facsmap {
namespace {

std::uint32_t quantiseUnit(double value, double scale, const char* what, std::size_t index) {
    // Barycentrics may stray below 0 or above 1 by rounding in the binding search: tolerate that, reject real errors.
    if (!(value >= -1e-4 && value <= 1.0 + 1e-4)) {
        throw InvalidInput(std::string("buildPlaybackRig: ") + what + " of dense vertex " + std::to_string(index) +
                           " is " + std::to_string(value) + ", outside [0, 1]");
    }
    return static_cast<std::uint32_t>(std::lround(std::clamp(value, 0.0, 1.0) * scale));
}

// The binding may put a point just beside its triangle (bindToSurface accepts a Newton solution up to 0.05 outside,
// so offset points are reproduced exactly). unorm16 cannot hold that: move the barycentrics onto the triangle. The rest
// position is unaffected (the record stores p_rest - w q(0) with q(0) from the stored barycentrics); only how the point
// follows the template changes, and only by the small excursion.
constexpr double kBarycentricSlack = 0.1;

std::pair<double, double> ontoTriangle(const BoundPoint& b, std::size_t index) {
    const double b1 = b.b1;
    const double b2 = b.b2;
    if (!(b1 >= -kBarycentricSlack && b2 >= -kBarycentricSlack && b1 + b2 <= 1.0 + kBarycentricSlack)) {
        throw InvalidInput("buildPlaybackRig: barycentrics (" + std::to_string(b1) + ", " + std::to_string(b2) +
                           ") of dense vertex " + std::to_string(index) + " are outside its triangle");
    }
    double c1 = std::max(b1, 0.0);
    double c2 = std::max(b2, 0.0);
    if (c1 + c2 > 1.0) {
        const double sum = c1 + c2;
        c1 /= sum;
        c2 /= sum;
    }
    return {c1, c2};
}

// Words 0-2 of dense vertex `index`'s record (gpu_interface.h): triangle and falloff, barycentrics, offset.
void encodeBinding(const BoundPoint& b, std::size_t index, float offsetScale, std::uint32_t* r) {
    r[FACSMAP_RECORD_TRIANGLE_WEIGHT_WORD] = FACSMAP_RECORD_PACK_TRIANGLE_WEIGHT(
        b.triangle, quantiseUnit(b.weight, kPlaybackWeightMax, "falloff weight", index));
    const auto [b1, b2] = ontoTriangle(b, index);
    r[FACSMAP_RECORD_BARYCENTRIC_WORD] =
        FACSMAP_RECORD_PACK_BARYCENTRICS(quantiseUnit(b1, FACSMAP_RECORD_BARYCENTRIC_MAX, "barycentric b1", index),
                                         quantiseUnit(b2, FACSMAP_RECORD_BARYCENTRIC_MAX, "barycentric b2", index));
    // What the device computes from its snorm16: float(q) * scale, one float multiply.
    const float d = static_cast<float>(quantiseOffset(static_cast<float>(b.offset), offsetScale)) * offsetScale;
    r[FACSMAP_RECORD_OFFSET_WORD] = std::bit_cast<std::uint32_t>(d);
}

// A fully bound vertex (w = 1) whose binding puts it back at its rest position to within `tolerance` per component:
// its c is what float rounding and the barycentrics' quantisation leave, and storing 0 instead lets the device skip
// it (rig_asset's rest table holds c and w only for the vertices whose c is not 0 or w not 1).
bool reproducedByBinding(const std::uint32_t* r, const float* c, float tolerance) {
    return FACSMAP_RECORD_WEIGHT_Q(r[FACSMAP_RECORD_TRIANGLE_WEIGHT_WORD]) == kPlaybackWeightMax &&
           std::fabs(c[0]) <= tolerance && std::fabs(c[1]) <= tolerance && std::fabs(c[2]) <= tolerance;
}

int snorm10(float v) {
    // Round to nearest (half away from zero), the same expression as the shaders.
    return static_cast<int>(detail::roundHalfAwayFromZero(std::clamp(v, -1.0f, 1.0f) * FACSMAP_SNORM10_SCALE));
}

} // namespace

std::uint32_t packSnorm10(float x, float y, float z) {
    const auto q = [](float v) { return static_cast<std::uint32_t>(snorm10(v)); };
    return FACSMAP_SNORM10_PACK(q(x), q(y), q(z));
}

std::int32_t quantiseOffset(float d, float scale) {
    const double q = std::clamp(double{d} / double{scale}, -double{kPlaybackOffsetMax}, double{kPlaybackOffsetMax});
    return static_cast<std::int32_t>(std::lround(q));
}

void unpackSnorm10(std::uint32_t packed, float& x, float& y, float& z) {
    x = FACSMAP_SNORM10_DECODE(FACSMAP_SNORM10_X_BITS(packed));
    y = FACSMAP_SNORM10_DECODE(FACSMAP_SNORM10_Y_BITS(packed));
    z = FACSMAP_SNORM10_DECODE(FACSMAP_SNORM10_Z_BITS(packed));
}

std::size_t PlaybackRig::bytes() const {
    return sizeof(float) * (restTemplate.size() + displacements.size() + shapeAuWeights.size()) +
           sizeof(std::uint32_t) * (triangles.size() + vertexTriangleOffsets.size() + vertexTriangles.size() +
                                    shapeAuOffsets.size() + shapeAus.size() + records.size());
}

std::vector<float> templateNormals(const PlaybackRig& rig, std::span<const float> positions, unsigned threads) {
    const std::size_t n = rig.templateVertices;
    std::vector<float> normals(3 * n, 0.0f);
    detail::runInChunks(n, threads, [&](std::size_t begin, std::size_t end) {
        for (std::size_t v = begin; v < end; ++v) {
            detail::Vec3f sum;
            for (std::uint32_t e = rig.vertexTriangleOffsets[v]; e < rig.vertexTriangleOffsets[v + 1]; ++e) {
                const std::uint32_t* t = rig.triangles.data() + std::size_t{3} * rig.vertexTriangles[e];
                const detail::Vec3f a = detail::load3(positions.data(), t[0]);
                const detail::Vec3f b = detail::load3(positions.data(), t[1]);
                const detail::Vec3f c = detail::load3(positions.data(), t[2]);
                const detail::Vec3f e1{b.x - a.x, b.y - a.y, b.z - a.z};
                const detail::Vec3f e2{c.x - a.x, c.y - a.y, c.z - a.z};
                sum.x += e1.y * e2.z - e2.y * e1.z;
                sum.y += e1.z * e2.x - e2.z * e1.x;
                sum.z += e1.x * e2.y - e2.x * e1.y;
            }
            const detail::Vec3f unit = detail::safeNormalize(sum);
            normals[3 * v] = unit.x;
            normals[3 * v + 1] = unit.y;
            normals[3 * v + 2] = unit.z;
        }
    });
    return normals;
}

PlaybackRig buildPlaybackRig(const Rig& rig, unsigned threads) {
    PlaybackRig out;
    const auto n = static_cast<std::size_t>(rig.templateNeutral.rows());
    const std::size_t dense = rig.target.vertexCount();
    const std::size_t triangleCount = rig.binding.templateTriangles.size();
    if (n == 0 || dense == 0) {
        throw InvalidInput("buildPlaybackRig: the rig has an empty template or target");
    }
    if (rig.binding.points.size() != dense) {
        throw InvalidInput("buildPlaybackRig: " + std::to_string(rig.binding.points.size()) + " bound points for " +
                           std::to_string(dense) + " target vertices");
    }
    if (triangleCount == 0 || triangleCount > kPlaybackMaxTriangles) {
        throw InvalidInput("buildPlaybackRig: " + std::to_string(triangleCount) +
                           " binding triangles; between 1 and 2^18 supported");
    }
    if (rig.shapeDisplacements.size() != rig.shapeNames.size()) {
        throw InvalidInput("buildPlaybackRig: shape names and displacement sets differ in count");
    }
    out.templateVertices = static_cast<std::uint32_t>(n);
    out.shapeCount = static_cast<std::uint32_t>(rig.shapeDisplacements.size());
    out.denseVertices = static_cast<std::uint32_t>(dense);

    out.restTemplate.resize(3 * n);
    for (std::size_t v = 0; v < n; ++v) {
        for (int c = 0; c < 3; ++c) {
            out.restTemplate[3 * v + c] = static_cast<float>(rig.templateNeutral(static_cast<Eigen::Index>(v), c));
        }
    }
    out.displacements.resize(std::size_t{out.shapeCount} * 3 * n);
    for (std::size_t j = 0; j < out.shapeCount; ++j) {
        const Positions& d = rig.shapeDisplacements[j];
        if (static_cast<std::size_t>(d.rows()) != n) {
            throw InvalidInput("buildPlaybackRig: shape '" + rig.shapeNames[j] + "' has " + std::to_string(d.rows()) +
                               " displacements for " + std::to_string(n) + " template vertices");
        }
        float* dst = out.displacements.data() + j * 3 * n;
        for (std::size_t v = 0; v < n; ++v) {
            for (int c = 0; c < 3; ++c) {
                dst[3 * v + c] = static_cast<float>(d(static_cast<Eigen::Index>(v), c));
            }
        }
    }

    // Triangles and the vertex -> incident triangle lists (ascending triangle order: the GPU gathers the same way).
    out.triangles.resize(3 * triangleCount);
    std::vector<std::uint32_t> counts(n + 1, 0);
    for (std::size_t t = 0; t < triangleCount; ++t) {
        for (int k = 0; k < 3; ++k) {
            const std::uint32_t v = rig.binding.templateTriangles[t][k];
            if (v >= n) {
                throw InvalidInput("buildPlaybackRig: binding triangle " + std::to_string(t) + " uses vertex " +
                                   std::to_string(v) + " of a " + std::to_string(n) + "-vertex template");
            }
            out.triangles[3 * t + k] = v;
            ++counts[v + 1];
        }
    }
    out.vertexTriangleOffsets.assign(n + 1, 0);
    for (std::size_t v = 0; v < n; ++v) {
        out.vertexTriangleOffsets[v + 1] = out.vertexTriangleOffsets[v] + counts[v + 1];
    }
    out.vertexTriangles.resize(out.vertexTriangleOffsets[n]);
    std::vector<std::uint32_t> fill(out.vertexTriangleOffsets.begin(), out.vertexTriangleOffsets.end() - 1);
    for (std::size_t t = 0; t < triangleCount; ++t) {
        for (int k = 0; k < 3; ++k) {
            const std::uint32_t v = out.triangles[3 * t + k];
            // A degenerate triangle listing a vertex twice counts once per corner, as in the area-weighted sum.
            out.vertexTriangles[fill[v]++] = static_cast<std::uint32_t>(t);
        }
    }

    out.shapeNames = rig.shapeNames; // what a host's tracker calls them (Player::setWeights)
    // The AU table transposed: per shape, the AUs that drive it.
    out.auNames = actionUnitNames(rig);
    std::vector<std::vector<std::pair<std::uint32_t, float>>> perShape(out.shapeCount);
    for (std::size_t a = 0; a < rig.actionUnits.size(); ++a) {
        for (const AuShapeWeight& sw : rig.actionUnits[a].shapes) {
            if (sw.shape >= out.shapeCount) {
                throw InvalidInput("buildPlaybackRig: " + rig.actionUnits[a].name + " uses shape " +
                                   std::to_string(sw.shape) + " of " + std::to_string(out.shapeCount));
            }
            perShape[sw.shape].emplace_back(static_cast<std::uint32_t>(a), sw.weight);
        }
    }
    out.shapeAuOffsets.push_back(0);
    for (const auto& entries : perShape) {
        for (const auto& [a, w] : entries) {
            out.shapeAus.push_back(a);
            out.shapeAuWeights.push_back(w);
        }
        out.shapeAuOffsets.push_back(static_cast<std::uint32_t>(out.shapeAus.size()));
    }

    // Rest normals of the target (see the header), then the records with c and cn from q(0), m(0) computed by the
    // very arithmetic a frame uses, so that an undeformed frame gives back p_rest up to float rounding.
    Positions targetNormals;
    if (rig.target.normals.rows() == static_cast<Eigen::Index>(dense)) {
        targetNormals = rig.target.normals;
    } else if (!rig.target.isPointCloud()) {
        targetNormals = vertexNormals(rig.target.positions, rig.target.triangles());
    }
    const std::vector<float> restNormals = templateNormals(out, out.restTemplate, threads);
    const float restTolerance = static_cast<float>(
        kPlaybackRestTolerance *
        (rig.templateNeutral.colwise().maxCoeff() - rig.templateNeutral.colwise().minCoeff()).norm());
    // Checked here, single-threaded: the worker threads below must not throw.
    double largestOffset = 0.0;
    for (std::size_t i = 0; i < dense; ++i) {
        const BoundPoint& b = rig.binding.points[i];
        if (b.triangle >= triangleCount) {
            throw InvalidInput("buildPlaybackRig: dense vertex " + std::to_string(i) + " is bound to triangle " +
                               std::to_string(b.triangle) + " of " + std::to_string(triangleCount));
        }
        if (!std::isfinite(b.offset)) {
            throw InvalidInput("buildPlaybackRig: dense vertex " + std::to_string(i) + " has a non-finite offset");
        }
        largestOffset = std::max(largestOffset, double{std::abs(b.offset)});
        (void)quantiseUnit(b.weight, kPlaybackWeightMax, "falloff weight", i);
        (void)ontoTriangle(b, i);
    }
    out.offsetScale = largestOffset > 0.0 ? static_cast<float>(largestOffset / kPlaybackOffsetMax) : 1.0f;
    out.records.resize(std::size_t{kPlaybackRecordWords} * dense);
    detail::parallelFor(dense, [&](std::size_t begin, std::size_t end) {
        for (std::size_t i = begin; i < end; ++i) {
            const BoundPoint& b = rig.binding.points[i];
            std::uint32_t* r = out.records.data() + std::size_t{kPlaybackRecordWords} * i;
            encodeBinding(b, i, out.offsetScale, r);
            const detail::DecodedRecord rec = detail::decodeRecord(r);
            detail::Vec3f q0, m0;
            detail::surfacePoint(rec, out.triangles.data(), out.restTemplate.data(), restNormals.data(), q0, m0);
            const auto row = static_cast<Eigen::Index>(i);
            const double qs[3] = {q0.x, q0.y, q0.z};
            float c[3];
            for (int k = 0; k < 3; ++k) {
                c[k] = static_cast<float>(rig.target.positions(row, k) - double{rec.w} * qs[k]);
            }
            if (reproducedByBinding(r, c, restTolerance)) {
                c[0] = c[1] = c[2] = 0.0f;
            }
            std::memcpy(r + FACSMAP_RECORD_REST_WORD, c, sizeof c);
            detail::Vec3f nRest = m0;
            if (targetNormals.rows() != 0) {
                nRest = detail::safeNormalize({static_cast<float>(targetNormals(row, 0)),
                                               static_cast<float>(targetNormals(row, 1)),
                                               static_cast<float>(targetNormals(row, 2))});
            }
            r[FACSMAP_RECORD_REST_NORMAL_WORD] = packSnorm10(
                0.5f * (nRest.x - rec.w * m0.x), 0.5f * (nRest.y - rec.w * m0.y), 0.5f * (nRest.z - rec.w * m0.z));
        }
    });
    return out;
}

PlaybackCurves sortCurvesByAu(std::span<const PackedCurve> packed, std::uint32_t auCount) {
    PlaybackCurves out;
    out.offsets.assign(std::size_t{auCount} + 1, 0);
    for (const PackedCurve& p : packed) {
        if (p.au >= auCount) {
            throw InvalidInput("sortCurvesByAu: a curve drives AU index " + std::to_string(p.au) + " of " +
                               std::to_string(auCount));
        }
        ++out.offsets[p.au + 1];
    }
    for (std::uint32_t a = 0; a < auCount; ++a) {
        out.offsets[a + 1] += out.offsets[a];
    }
    static_assert(sizeof(CurveSegments) == FACSMAP_CURVE_FLOATS * sizeof(float));
    out.curves.resize(packed.size() * FACSMAP_CURVE_FLOATS);
    std::vector<std::uint32_t> fill(out.offsets.begin(), out.offsets.end() - 1);
    for (const PackedCurve& p : packed) {
        const std::uint32_t at = fill[p.au]++;
        std::memcpy(out.curves.data() + std::size_t{FACSMAP_CURVE_FLOATS} * at, &p.curve, sizeof(CurveSegments));
    }
    return out;
}

} // namespace facsmap
