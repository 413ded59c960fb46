#include "facsmap/solver/one_ring_transform.hpp"

#include "facsmap/solver/error.hpp"

#include <Eigen/Geometry>
#include <Eigen/LU>

#include <algorithm>
#include <cmath>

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

// The cotangent of the angle between u and v, clamped to [-max, max] (discrete_geometry's rule); a degenerate corner
// gives +-max.
double clampedCot(double cosine, double sine, double maxCotangent) {
    if (sine <= 1e-300) {
        return cosine >= 0.0 ? maxCotangent : -maxCotangent;
    }
    return std::clamp(cosine / sine, -maxCotangent, maxCotangent);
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
    // This runs once per AU frame, so it is one pass over the triangles that accumulates what discrete_geometry
    // computes in three (mixedVoronoiAreas, meanCurvatureNormals, vertexNormals), with the same formulas: each
    // corner's cotangent is computed once instead of twice, and rows are read through raw pointers.
    const auto n = positions.rows();
    const double* p = positions.data();
    const double maxCotangent = CotangentOptions{}.maxCotangent;
    std::vector<double> areas(static_cast<std::size_t>(n), 0.0);
    Positions curvature = Positions::Zero(n, 3);
    Positions normals = Positions::Zero(n, 3);
    double* hc = curvature.data();
    double* nc = normals.data();
    for (const Triangle& tri : triangles) {
        Eigen::Vector3d q[3];
        for (int c = 0; c < 3; ++c) q[c] = Eigen::Map<const Eigen::Vector3d>(p + 3 * static_cast<std::ptrdiff_t>(tri[c]));
        const Eigen::Vector3d crossed = (q[1] - q[0]).cross(q[2] - q[0]);
        for (std::uint32_t v : tri) Eigen::Map<Eigen::Vector3d>(nc + 3 * static_cast<std::ptrdiff_t>(v)) += crossed;
        const double area = 0.5 * crossed.norm();
        const double scale = std::max({(q[1] - q[0]).squaredNorm(), (q[2] - q[1]).squaredNorm(),
                                       (q[0] - q[2]).squaredNorm()});
        const bool degenerate = area <= 1e-12 * scale;
        // Corner c: cosine and sine of the angle at q[c] between q[c+1] - q[c] and q[c+2] - q[c].
        double cot[3];
        int obtuse = -1;
        for (int c = 0; c < 3; ++c) {
            const Eigen::Vector3d u = q[(c + 1) % 3] - q[c];
            const Eigen::Vector3d w = q[(c + 2) % 3] - q[c];
            const double cosine = u.dot(w);
            const double sine = u.cross(w).norm();
            cot[c] = clampedCot(cosine, sine, maxCotangent);
            if (cosine < 0.0) obtuse = c;
            // Curvature: the edge opposite corner c gets w = cot/2 (meanCurvatureNormals).
            const std::uint32_t a = tri[(c + 1) % 3];
            const std::uint32_t b = tri[(c + 2) % 3];
            const Eigen::Vector3d edge = q[(c + 1) % 3] - q[(c + 2) % 3];
            Eigen::Map<Eigen::Vector3d>(hc + 3 * static_cast<std::ptrdiff_t>(a)) += (0.5 * cot[c]) * edge;
            Eigen::Map<Eigen::Vector3d>(hc + 3 * static_cast<std::ptrdiff_t>(b)) -= (0.5 * cot[c]) * edge;
        }
        // Mixed Voronoi area (Meyer et al.): Voronoi region of a non-obtuse triangle, else area halves and quarters.
        for (int c = 0; c < 3; ++c) {
            double share = 0.0;
            if (degenerate) {
                share = area / 3.0;
            } else if (obtuse == -1) {
                const Eigen::Vector3d& P = q[c];
                const Eigen::Vector3d& Q = q[(c + 1) % 3];
                const Eigen::Vector3d& R = q[(c + 2) % 3];
                share = 0.125 * ((R - P).squaredNorm() * cot[(c + 1) % 3] + (Q - P).squaredNorm() * cot[(c + 2) % 3]);
            } else {
                share = c == obtuse ? area / 2.0 : area / 4.0;
            }
            areas[tri[c]] += share;
        }
    }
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
        Eigen::RowVector3d direction = normals.row(i);
        const double length = direction.norm();
        if (length > 1e-300) direction /= length;
        const Eigen::RowVector3d h = areas[vi] > 0.0 ? Eigen::RowVector3d(curvature.row(i) / (2.0 * areas[vi]))
                                                     : Eigen::RowVector3d::Zero();
        const double hn = h.norm();
        if (!rings.isBoundary(vi) && hn * edge > options.flatTolerance) {
            Eigen::RowVector3d mcn = h / hn;
            // Mean curvature normal points outward on convex parts and inward on concave ones: align the sign.
            if (mcn.dot(direction) < 0.0) {
                mcn = -mcn;
            }
            if (mcn.dot(direction) > 0.5) {
                direction = mcn;
            }
        }
        columns.row(i) = edge * direction;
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
    const Positions deformedColumns = oneRingNormalColumns(deformed, triangles_, rings_, options_);
    const auto& offsets = rings_.offsets();
    const auto& flat = rings_.flatNeighbours();
    for (std::size_t i = 0; i < inverses_.size(); ++i) {
        const auto row = static_cast<Eigen::Index>(i);
        Eigen::Matrix3d cross = deformedColumns.row(row).transpose() * normalColumns_.row(row);
        for (std::uint32_t e = offsets[i]; e < offsets[i + 1]; ++e) {
            const std::uint32_t j = flat[e];
            const Eigen::Vector3d en = (neutral_.row(row) - neutral_.row(j)).transpose();
            const Eigen::Vector3d d = (deformed.row(row) - deformed.row(j)).transpose();
            cross += d * en.transpose();
        }
        Eigen::Map<Eigen::Matrix3d>(table.data() + 9 * i) = (cross + eps_[i] * Eigen::Matrix3d::Identity()) * inverses_[i];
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
