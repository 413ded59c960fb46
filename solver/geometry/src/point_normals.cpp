#include "facsmap/geometry/point_normals.hpp"

#include "facsmap/core/error.hpp"
#include "facsmap/geometry/detail/kd_tree.hpp"
#include "facsmap/core/detail/parallel_for.hpp"
#include "facsmap/geometry/detail/spatial_order.hpp"

#include <Eigen/Geometry>
#include <Eigen/LU>
#include <Eigen/Eigenvalues>

#include <string>

namespace facsmap {

Positions vertexNormals(const Positions& positions, std::span<const Triangle> triangles) {
    Positions normals = Positions::Zero(positions.rows(), 3);
    const auto n = static_cast<std::uint32_t>(positions.rows());
    for (const Triangle& t : triangles) {
        if (t[0] >= n || t[1] >= n || t[2] >= n) {
            throw InvalidInput("vertexNormals: triangle index out of range");
        }
        const Eigen::Vector3d a = positions.row(t[0]);
        const Eigen::Vector3d b = positions.row(t[1]);
        const Eigen::Vector3d c = positions.row(t[2]);
        const Eigen::Vector3d area2 = (b - a).cross(c - a); // length = 2 * area: area weighting for free
        for (std::uint32_t v : t) {
            normals.row(v) += area2.transpose();
        }
    }
    for (Eigen::Index i = 0; i < normals.rows(); ++i) {
        const double len = normals.row(i).norm();
        if (len > 1e-300) {
            normals.row(i) /= len;
        }
    }
    return normals;
}

using detail::parallelFor;

namespace {

// PCA normal of the first `count` of `idx` (rows of `points`), signed away from `centroid` at `p`. The one rule of
// estimatePointNormals and estimateCloudNormals, so both give the same normals bit for bit.
Eigen::Vector3d pcaNormal(const Positions& points, const std::uint32_t* idx, std::size_t count,
                          const Eigen::Vector3d& p, const Eigen::Vector3d& centroid) {
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    for (std::size_t j = 0; j < count; ++j) {
        mean += points.row(idx[j]).transpose();
    }
    mean /= static_cast<double>(count);
    Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
    for (std::size_t j = 0; j < count; ++j) {
        const Eigen::Vector3d d = points.row(idx[j]).transpose() - mean;
        cov += d * d.transpose();
    }
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);
    Eigen::Vector3d n = eig.eigenvectors().col(0);
    if (n.dot(p - centroid) < 0.0) {
        n = -n;
    }
    return n;
}

// Cloud-edge test at `p` with normal `n` over its `count` nearest (`idx`, squared distances `d2`, the point itself
// among them): the mean neighbour offset, in the tangent plane, is large against the mean spacing on an edge. False
// when the neighbourhood is too small to tell. The one rule of estimateCloudBoundary and estimateCloudNormals.
bool cloudEdge(const Positions& points, const std::uint32_t* idx, const double* d2, std::size_t count,
               const Eigen::Vector3d& p, const Eigen::Vector3d& n, double threshold) {
    Eigen::Vector3d offset = Eigen::Vector3d::Zero();
    double meanDistance = 0.0;
    for (std::size_t j = 0; j < count; ++j) {
        offset += points.row(idx[j]).transpose() - p;
        meanDistance += std::sqrt(d2[j]);
    }
    if (count < 2 || meanDistance <= 0.0) {
        return false;
    }
    offset /= static_cast<double>(count - 1); // the point itself is among its neighbours
    meanDistance /= static_cast<double>(count - 1);
    offset -= n * n.dot(offset);
    return offset.norm() > threshold * meanDistance;
}

} // namespace

Positions estimatePointNormals(const Positions& points, std::size_t k, unsigned threads) {
    if (points.rows() < 3 || k < 3) {
        throw InvalidInput("estimatePointNormals: needs at least 3 points and k >= 3 (got " +
                           std::to_string(points.rows()) + " points, k = " + std::to_string(k) + ")");
    }
    k = std::min<std::size_t>(k, static_cast<std::size_t>(points.rows()));
    const detail::KdTree3 tree(points);
    const Eigen::Vector3d centroid = points.colwise().mean();
    Positions normals(points.rows(), 3);
    parallelFor(
        static_cast<std::size_t>(points.rows()),
        [&](std::size_t begin, std::size_t end) {
            std::vector<std::uint32_t> idx(k);
            std::vector<double> d2(k);
            for (std::size_t i = begin; i < end; ++i) {
                const Eigen::Vector3d p = points.row(static_cast<Eigen::Index>(i));
                const std::size_t found = tree.knn(p, k, idx.data(), d2.data());
                normals.row(static_cast<Eigen::Index>(i)) =
                    pcaNormal(points, idx.data(), found, p, centroid).transpose();
            }
        },
        2048, threads);
    return normals;
}

CloudNormals estimateCloudNormals(const Positions& points, std::size_t normalNeighbours, std::size_t boundaryNeighbours,
                                  double threshold, unsigned threads) {
    if (points.rows() < 3 || normalNeighbours < 3 || boundaryNeighbours < 3) {
        throw InvalidInput("estimateCloudNormals: needs at least 3 points and k >= 3 (got " +
                           std::to_string(points.rows()) + " points, k = " + std::to_string(normalNeighbours) + ", " +
                           std::to_string(boundaryNeighbours) + ")");
    }
    const auto count = static_cast<std::size_t>(points.rows());
    const std::size_t kn = std::min(normalNeighbours, count);
    const std::size_t kb = std::min(boundaryNeighbours, count);
    const std::size_t k = std::max(kn, kb);
    const std::vector<std::uint32_t> order = detail::spatialOrder(points);
    const Positions sorted = detail::reordered(points, order);
    const detail::KdTree3 tree(sorted);
    const Eigen::Vector3d centroid = points.colwise().mean();
    CloudNormals out;
    out.normals.resize(points.rows(), 3);
    std::vector<char> flags(count, 0);
    parallelFor(
        count,
        [&](std::size_t begin, std::size_t end) {
            std::vector<std::uint32_t> idx(k);
            std::vector<double> d2(k);
            for (std::size_t j = begin; j < end; ++j) {
                const Eigen::Vector3d p = sorted.row(static_cast<Eigen::Index>(j));
                const std::size_t found = tree.knn(p, k, idx.data(), d2.data()); // nearest first
                // Normal: PCA of the kn nearest; edge: over the kb nearest (the normal's sign does not matter there).
                const Eigen::Vector3d n = pcaNormal(sorted, idx.data(), std::min(found, kn), p, centroid);
                out.normals.row(order[j]) = n.transpose();
                flags[order[j]] =
                    cloudEdge(sorted, idx.data(), d2.data(), std::min(found, kb), p, n, threshold) ? 1 : 0;
            }
        },
        2048, threads);
    out.boundary.assign(flags.begin(), flags.end());
    return out;
}

void orientNormalsLike(const Positions& points, Positions& normals, const Positions& referencePoints,
                       const Positions& referenceNormals, double maxDistance, unsigned threads) {
    if (normals.rows() != points.rows() || referenceNormals.rows() != referencePoints.rows()) {
        throw InvalidInput("orientNormalsLike: normals do not match their points");
    }
    if (referencePoints.rows() == 0) {
        throw InvalidInput("orientNormalsLike: the reference is empty");
    }
    const detail::KdTree3 tree(referencePoints);
    const double max2 = maxDistance * maxDistance;
    parallelFor(
        static_cast<std::size_t>(points.rows()),
        [&](std::size_t begin, std::size_t end) {
            for (std::size_t ii = begin; ii < end; ++ii) {
                const auto i = static_cast<Eigen::Index>(ii);
                const auto [r, d2] = tree.nearest(points.row(i).transpose());
                if (d2 <= max2 && normals.row(i).dot(referenceNormals.row(r)) < 0.0) {
                    normals.row(i) = -normals.row(i);
                }
            }
        },
        2048, threads);
}

std::vector<bool> estimateCloudBoundary(const Positions& points, const Positions& normals, std::size_t k,
                                        double threshold, unsigned threads) {
    if (normals.rows() != points.rows() || k < 3) {
        throw InvalidInput("estimateCloudBoundary: normals do not match the points, or k < 3");
    }
    k = std::min<std::size_t>(k, static_cast<std::size_t>(points.rows()));
    const detail::KdTree3 tree(points);
    std::vector<char> flags(static_cast<std::size_t>(points.rows()), 0);
    parallelFor(
        flags.size(),
        [&](std::size_t begin, std::size_t end) {
            std::vector<std::uint32_t> idx(k);
            std::vector<double> d2(k);
            for (std::size_t i = begin; i < end; ++i) {
                const Eigen::Vector3d p = points.row(static_cast<Eigen::Index>(i));
                const Eigen::Vector3d n = normals.row(static_cast<Eigen::Index>(i));
                const std::size_t found = tree.knn(p, k, idx.data(), d2.data());
                flags[i] = cloudEdge(points, idx.data(), d2.data(), found, p, n, threshold) ? 1 : 0;
            }
        },
        2048, threads);
    return {flags.begin(), flags.end()};
}

} // namespace facsmap
