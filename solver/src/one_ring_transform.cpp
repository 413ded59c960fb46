#include "facsmap/solver/one_ring_transform.hpp"

#include "facsmap/solver/error.hpp"

#include <Eigen/Geometry>
#include <Eigen/LU>

#include <algorithm>
#include <cmath>
#include <optional>

namespace facsmap {
namespace {

void checkShape(const Positions& positions, const OneRings& rings, const char* what) {
    if (static_cast<std::size_t>(positions.rows()) != rings.vertexCount()) {
        throw InvalidInput(std::string(what) + ": " + std::to_string(positions.rows()) + " vertices, the 1-rings have " +
                           std::to_string(rings.vertexCount()));
    }
    if (!positions.allFinite()) {
        throw InvalidInput(std::string(what) + ": non-finite coordinate");
    }
}

} // namespace

namespace {

// The cotangent cosine / sine of a corner from its cosine and 1 / sine, clamped to [-max, max] (discrete_geometry's
// rule); a degenerate corner (sine <= 1e-300, passed as inverseSine 0) gives +-max.
double clampedCot(double cosine, double inverseSine, double maxCotangent) {
    if (inverseSine == 0.0) {
        return cosine >= 0.0 ? maxCotangent : -maxCotangent;
    }
    return std::clamp(cosine * inverseSine, -maxCotangent, maxCotangent);
}

} // namespace

namespace {

// What one pass over the triangles sums per vertex, `stride` doubles apart: the mixed Voronoi area, the cotangent
// sum of the edges (2 A H) and the area-weighted normal (unnormalised).
constexpr std::size_t kArea = 0;
constexpr std::size_t kCurvature = 1;
constexpr std::size_t kNormal = 4;
constexpr std::size_t kSums = 7;

// The per-AU pass: what discrete_geometry computes in three (mixedVoronoiAreas, meanCurvatureNormals,
// vertexNormals), with the same formulas in one pass: each corner's cotangent is computed once instead of twice,
// and every corner's sine is the triangle's |cross product| (twice its area), one square root per triangle.
// `sums` must be zero on entry. Where `wanted` is given, only triangles with a corner v whose row has
// sums[stride * v + wanted] != 0 are summed (the rows of other vertices are left incomplete).
void accumulateTriangleSums(const double* p, std::span<const Triangle> triangles, double* sums, std::size_t stride,
                            std::optional<std::size_t> wanted = std::nullopt) {
    const double maxCotangent = CotangentOptions{}.maxCotangent;
    // Plain scalars: Eigen's fixed-size 3-vectors, mapped from the position array, ran at half this speed here.
    const auto sub = [](const double* x, const double* y, double* out) {
        out[0] = x[0] - y[0];
        out[1] = x[1] - y[1];
        out[2] = x[2] - y[2];
    };
    const auto dot = [](const double* x, const double* y) { return x[0] * y[0] + x[1] * y[1] + x[2] * y[2]; };
    for (const Triangle& tri : triangles) {
        if (wanted && sums[stride * tri[0] + *wanted] == 0.0 && sums[stride * tri[1] + *wanted] == 0.0 &&
            sums[stride * tri[2] + *wanted] == 0.0) {
            continue;
        }
        const double* q[3] = {p + 3 * static_cast<std::size_t>(tri[0]), p + 3 * static_cast<std::size_t>(tri[1]),
                              p + 3 * static_cast<std::size_t>(tri[2])};
        // side[c] = q[c+1] - q[c]; the corner at q[c] sees u = side[c] and w = -side[c+2].
        double side[3][3];
        for (int c = 0; c < 3; ++c) sub(q[(c + 1) % 3], q[c], side[c]);
        // side[0] x -side[2]: the same vector (twice the area along the normal) at every corner.
        const double crossed[3] = {side[0][2] * side[2][1] - side[0][1] * side[2][2],
                                   side[0][0] * side[2][2] - side[0][2] * side[2][0],
                                   side[0][1] * side[2][0] - side[0][0] * side[2][1]};
        for (std::uint32_t v : tri) {
            double* normal = sums + stride * v + kNormal;
            for (int k = 0; k < 3; ++k) normal[k] += crossed[k];
        }
        const double twiceArea = std::sqrt(dot(crossed, crossed));
        const double area = 0.5 * twiceArea;
        const double length2[3] = {dot(side[0], side[0]), dot(side[1], side[1]), dot(side[2], side[2])};
        const double scale = std::max({length2[0], length2[1], length2[2]});
        const bool degenerate = area <= 1e-12 * scale;
        double cot[3];
        int obtuse = -1;
        // Every corner's sine is twiceArea: one division for the three cotangents.
        const double inverseSine = twiceArea > 1e-300 ? 1.0 / twiceArea : 0.0;
        for (int c = 0; c < 3; ++c) {
            const double* u = side[c];
            const double* w = side[(c + 2) % 3]; // negated: cos = -u.w
            const double cosine = -dot(u, w);
            cot[c] = clampedCot(cosine, inverseSine, maxCotangent);
            if (cosine < 0.0) obtuse = c;
            // Curvature: the edge opposite corner c, q[c+1] - q[c+2] = -side[c+1], gets w = cot/2
            // (meanCurvatureNormals).
            double* a = sums + stride * tri[(c + 1) % 3] + kCurvature;
            double* b = sums + stride * tri[(c + 2) % 3] + kCurvature;
            const double half = 0.5 * cot[c];
            for (int k = 0; k < 3; ++k) {
                const double edge = -side[(c + 1) % 3][k];
                a[k] += half * edge;
                b[k] -= half * edge;
            }
        }
        // Mixed Voronoi area (Meyer et al.): Voronoi region of a non-obtuse triangle, else area halves and quarters.
        // At corner c: |R - P|^2 = |side[c+2]|^2 with cot at Q = q[c+1], |Q - P|^2 = |side[c]|^2 with cot at R.
        for (int c = 0; c < 3; ++c) {
            double share = 0.0;
            if (degenerate) {
                share = area / 3.0;
            } else if (obtuse == -1) {
                share = 0.125 * (length2[(c + 2) % 3] * cot[(c + 1) % 3] + length2[c] * cot[(c + 2) % 3]);
            } else {
                share = c == obtuse ? area / 2.0 : area / 4.0;
            }
            sums[stride * tri[c] + kArea] += share;
        }
    }
}

// One vertex's normal column from its triangle sums and mean ring edge length (see the header's file comment).
void normalColumn(const double* sums, double meanEdge, bool boundary, const OneRingOptions& options, double* out) {
    const double* normal = sums + kNormal;
    double direction[3] = {normal[0], normal[1], normal[2]};
    const double length = std::sqrt(direction[0] * direction[0] + direction[1] * direction[1] + direction[2] * direction[2]);
    // Reciprocals once, multiplications after: this runs per vertex and AU.
    if (length > 1e-300) {
        const double inverse = 1.0 / length;
        for (double& d : direction) d *= inverse;
    }
    const double area = sums[kArea];
    double h[3] = {0.0, 0.0, 0.0};
    if (area > 0.0) {
        const double inverse = 1.0 / (2.0 * area);
        for (int k = 0; k < 3; ++k) h[k] = sums[kCurvature + k] * inverse;
    }
    const double hn = std::sqrt(h[0] * h[0] + h[1] * h[1] + h[2] * h[2]);
    if (!boundary && hn * meanEdge > options.flatTolerance) {
        // Mean curvature normal points outward on convex parts and inward on concave ones: align the sign.
        const double inverse = 1.0 / hn;
        double along = (h[0] * direction[0] + h[1] * direction[1] + h[2] * direction[2]) * inverse;
        const double sign = along < 0.0 ? -1.0 : 1.0;
        along *= sign;
        if (along > 0.5) {
            for (int k = 0; k < 3; ++k) direction[k] = sign * h[k] * inverse;
        }
    }
    for (int k = 0; k < 3; ++k) out[k] = meanEdge * direction[k];
}

} // namespace

Positions oneRingNormalColumns(const Positions& positions, std::span<const Triangle> triangles, const OneRings& rings,
                               const OneRingOptions& options) {
    checkShape(positions, rings, "oneRingNormalColumns");
    for (const Triangle& tri : triangles) {
        if (tri[0] >= rings.vertexCount() || tri[1] >= rings.vertexCount() || tri[2] >= rings.vertexCount()) {
            throw InvalidInput("oneRingNormalColumns: a triangle index is out of range");
        }
    }
    const auto n = positions.rows();
    std::vector<double> sums(kSums * static_cast<std::size_t>(n), 0.0);
    accumulateTriangleSums(positions.data(), triangles, sums.data(), kSums);
    const auto& offsets = rings.offsets();
    const auto& flat = rings.flatNeighbours();
    Positions columns(n, 3);
    for (Eigen::Index i = 0; i < n; ++i) {
        const auto vi = static_cast<std::size_t>(i);
        double edgeSum = 0.0;
        for (std::uint32_t e = offsets[vi]; e < offsets[vi + 1]; ++e) {
            edgeSum += (positions.row(i) - positions.row(flat[e])).norm();
        }
        const std::uint32_t ringSize = offsets[vi + 1] - offsets[vi];
        const double edge = ringSize == 0 ? 0.0 : edgeSum / static_cast<double>(ringSize);
        normalColumn(sums.data() + kSums * vi, edge, rings.isBoundary(vi), options, columns.data() + 3 * vi);
    }
    return columns;
}

Eigen::Matrix3d oneRingTransform(const Eigen::Matrix3Xd& neutral, const Eigen::Matrix3Xd& deformed, double eps) {
    if (neutral.cols() != deformed.cols()) {
        throw InvalidInput("oneRingTransform: 1-ring vectors of different sizes");
    }
    const Eigen::Matrix3d identity = Eigen::Matrix3d::Identity();
    const Eigen::Matrix3d gram = neutral * neutral.transpose() + eps * identity;
    return (deformed * neutral.transpose() + eps * identity) * gram.inverse();
}

OneRingBasis::OneRingBasis(const OneRings& rings, const Positions& neutral, std::span<const Triangle> triangles,
                           const OneRingOptions& options)
    : rings_(rings), triangles_(triangles.begin(), triangles.end()), options_(options), neutral_(neutral) {
    checkShape(neutral, rings, "OneRingBasis");
    normalColumns_ = oneRingNormalColumns(neutral, triangles, rings, options);
    const std::size_t n = rings.vertexCount();
    inverses_.resize(n);
    eps_.resize(n);
    for (std::size_t i = 0; i < n; ++i) {
        const auto row = static_cast<Eigen::Index>(i);
        Eigen::Matrix3d gram = normalColumns_.row(row).transpose() * normalColumns_.row(row);
        for (std::uint32_t j : rings.neighbours(i)) {
            const Eigen::Vector3d e = (neutral.row(row) - neutral.row(j)).transpose();
            gram += e * e.transpose();
        }
        // Relative to the trace so the regularisation is scale free; a tiny floor keeps isolated vertices finite.
        const double eps = std::max(options.regularisation * gram.trace() / 3.0, 1e-300);
        eps_[i] = eps;
        inverses_[i] = (gram + eps * Eigen::Matrix3d::Identity()).inverse();
    }
}

void OneRingBasis::transformsInto(const Positions& deformed, std::span<double> table) const {
    checkShape(deformed, rings_, "OneRingBasis::transforms");
    if (table.size() != 9 * inverses_.size()) {
        throw InvalidInput("OneRingBasis::transformsInto: the table has " + std::to_string(table.size()) +
                           " entries, expected " + std::to_string(9 * inverses_.size()));
    }
    // The table is the triangle pass's accumulator first (kSums of each row's 9 numbers) and receives T_i in place:
    // row i of the sums is read only for vertex i, before T_i overwrites it. No workspace is allocated per AU.
    // T_i depends on the closed 1-ring of i alone. Where none of it moved (an AU leaves most of a face exactly where
    // it was), T_i is I by definition and not fitted: it would only be I up to rounding, at the full cost. The two
    // spare numbers of each row mark the moved vertices and those to fit.
    constexpr std::size_t kMoved = 8;
    constexpr std::size_t kFit = 7;
    static_assert(kSums <= kFit);
    std::fill(table.begin(), table.end(), 0.0);
    const auto& offsets = rings_.offsets();
    const auto& flat = rings_.flatNeighbours();
    const double* p = neutral_.data();
    const double* q = deformed.data();
    const std::size_t n = inverses_.size();
    for (std::size_t i = 0; i < n; ++i) {
        if (p[3 * i] != q[3 * i] || p[3 * i + 1] != q[3 * i + 1] || p[3 * i + 2] != q[3 * i + 2]) {
            table[9 * i + kMoved] = 1.0;
        }
    }
    for (std::size_t i = 0; i < n; ++i) {
        bool fit = table[9 * i + kMoved] != 0.0;
        for (std::uint32_t e = offsets[i]; e < offsets[i + 1] && !fit; ++e) {
            fit = table[9 * static_cast<std::size_t>(flat[e]) + kMoved] != 0.0;
        }
        table[9 * i + kFit] = fit ? 1.0 : 0.0;
    }
    accumulateTriangleSums(deformed.data(), triangles_, table.data(), 9, kFit);
    // Per AU frame and vertex: cross = V~ V^T accumulated in scalars (Eigen's fixed-size temporaries cost twice as
    // much here), then T = (cross + eps I) (V V^T + eps I)^-1.
    for (std::size_t i = 0; i < n; ++i) {
        double* out = table.data() + 9 * i;
        if (out[kFit] == 0.0) {
            std::fill(out, out + 9, 0.0);
            out[0] = out[4] = out[8] = 1.0;
            continue;
        }
        double c[9] = {}; // column-major
        double edgeSum = 0.0;
        const double* pi = p + 3 * i;
        const double* qi = q + 3 * i;
        for (std::uint32_t e = offsets[i]; e < offsets[i + 1]; ++e) {
            const double* pj = p + 3 * static_cast<std::size_t>(flat[e]);
            const double* qj = q + 3 * static_cast<std::size_t>(flat[e]);
            const double en[3] = {pi[0] - pj[0], pi[1] - pj[1], pi[2] - pj[2]};
            const double d[3] = {qi[0] - qj[0], qi[1] - qj[1], qi[2] - qj[2]};
            edgeSum += std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
            for (int col = 0; col < 3; ++col) {
                for (int r = 0; r < 3; ++r) c[3 * col + r] += d[r] * en[col];
            }
        }
        const std::uint32_t ringSize = offsets[i + 1] - offsets[i];
        double dn[3];
        normalColumn(out, ringSize == 0 ? 0.0 : edgeSum / static_cast<double>(ringSize), rings_.isBoundary(i), options_,
                     dn);
        const double* nn = normalColumns_.data() + 3 * i;
        for (int col = 0; col < 3; ++col) {
            for (int r = 0; r < 3; ++r) c[3 * col + r] += dn[r] * nn[col];
        }
        for (int k = 0; k < 3; ++k) c[4 * k] += eps_[i];
        const Eigen::Matrix3d& inverse = inverses_[i];
        for (int col = 0; col < 3; ++col) {
            for (int r = 0; r < 3; ++r) {
                out[3 * col + r] = c[r] * inverse(0, col) + c[3 + r] * inverse(1, col) + c[6 + r] * inverse(2, col);
            }
        }
    }
}

std::vector<Eigen::Matrix3d> OneRingBasis::transforms(const Positions& deformed) const {
    std::vector<double> table(9 * inverses_.size());
    transformsInto(deformed, table);
    std::vector<Eigen::Matrix3d> result(inverses_.size());
    for (std::size_t i = 0; i < result.size(); ++i) result[i] = Eigen::Map<const Eigen::Matrix3d>(table.data() + 9 * i);
    return result;
}

} // namespace facsmap
