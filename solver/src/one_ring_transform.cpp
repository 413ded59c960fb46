#include "facsmap/solver/one_ring_transform.hpp"

#include "facsmap/solver/error.hpp"

#include <Eigen/LU>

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

Positions oneRingNormalColumns(const Positions& positions, std::span<const Triangle> triangles, const OneRings& rings,
                               const OneRingOptions& options) {
    checkShape(positions, rings, "oneRingNormalColumns");
    const Positions curvature = meanCurvatureNormals(positions, triangles);
    const Positions normals = vertexNormals(positions, triangles);
    const Eigen::VectorXd edge = meanRingEdgeLengths(positions, rings);
    Positions columns(positions.rows(), 3);
    for (Eigen::Index i = 0; i < positions.rows(); ++i) {
        Eigen::RowVector3d direction = normals.row(i);
        const double h = curvature.row(i).norm();
        if (!rings.isBoundary(static_cast<std::size_t>(i)) && h * edge[i] > options.flatTolerance) {
            Eigen::RowVector3d mcn = curvature.row(i) / h;
            // Mean curvature normal points outward on convex parts and inward on concave ones: align the sign.
            if (mcn.dot(direction) < 0.0) {
                mcn = -mcn;
            }
            if (mcn.dot(direction) > 0.5) {
                direction = mcn;
            }
        }
        columns.row(i) = edge[i] * direction;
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

std::vector<Eigen::Matrix3d> OneRingBasis::transforms(const Positions& deformed) const {
    checkShape(deformed, rings_, "OneRingBasis::transforms");
    const Positions deformedColumns = oneRingNormalColumns(deformed, triangles_, rings_, options_);
    std::vector<Eigen::Matrix3d> result(inverses_.size());
    for (std::size_t i = 0; i < inverses_.size(); ++i) {
        const auto row = static_cast<Eigen::Index>(i);
        Eigen::Matrix3d cross = deformedColumns.row(row).transpose() * normalColumns_.row(row);
        for (std::uint32_t j : rings_.neighbours(i)) {
            const Eigen::Vector3d e = (neutral_.row(row) - neutral_.row(j)).transpose();
            const Eigen::Vector3d d = (deformed.row(row) - deformed.row(j)).transpose();
            cross += d * e.transpose();
        }
        result[i] = (cross + eps_[i] * Eigen::Matrix3d::Identity()) * inverses_[i];
    }
    return result;
}

} // namespace facsmap
