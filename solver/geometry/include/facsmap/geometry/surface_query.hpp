#pragma once
/// @file
/// Closest-point queries against a face given as a triangle mesh or as a point cloud, through nanoflann k-d trees.
/// Registration asks the same question of both (where is the face nearest to this point, which way does it face
/// there, is that the edge of the data), so both answer through one interface, SurfaceQuery.

#include "facsmap/core/mesh.hpp"

#include <Eigen/Core>

#include <cstdint>
#include <memory>
#include <span>
#include <vector>

namespace facsmap {

/// The answer to a closest-point query.
struct SurfaceSample {
    Eigen::Vector3d point =
        Eigen::Vector3d::Zero(); ///< closest point (cloud: foot on the nearest sample's tangent plane)
    Eigen::Vector3d normal = Eigen::Vector3d::Zero(); ///< unit normal there (mesh: interpolated vertex normal)
    double distance = 0.0;                            ///< |query - point|
    double sampleDistance = 0.0; ///< mesh: = distance; cloud: distance to the nearest sample itself
    std::uint32_t element = 0;   ///< mesh: triangle index (into SurfaceQuery::triangles()); cloud: point index
    Eigen::Vector3d barycentric = Eigen::Vector3d::Zero(); ///< mesh only: weights of the triangle's three vertices
    bool onBoundary = false; ///< the point lies on a boundary edge/vertex of the mesh, or is a cloud's edge sample
};

/// A face that answers closest-point queries. Thread-safe for concurrent const queries.
class SurfaceQuery {
  public:
    virtual ~SurfaceQuery() = default;
    /// Closest point of the face to `query`.
    virtual SurfaceSample closest(const Eigen::Vector3d& query) const = 0;
    /// The same, given the element (SurfaceSample::element) that answered a nearby query before, which can
    /// make the search cheaper (registration asks again for points that moved a little). The answer is the
    /// closest point either way; among equally close elements the one reported may differ.
    virtual SurfaceSample closest(const Eigen::Vector3d& query, std::uint32_t hint) const {
        static_cast<void>(hint);
        return closest(query);
    }
    /// Distance from `query` to the face as data (mesh: exact surface distance; cloud: nearest sample).
    virtual double distanceTo(const Eigen::Vector3d& query) const = 0;
    virtual bool isPointCloud() const noexcept = 0;
    /// The vertices (mesh) or samples (cloud) the query answers about.
    virtual const Positions& points() const noexcept = 0;
};

/// Exact closest point on the surface of a triangle mesh: a k-d tree over triangle centroids gives a first
/// bound, then every triangle whose bounding sphere can reach nearer than the best found is tested with the
/// exact point-triangle distance.
class TriangleMeshQuery final : public SurfaceQuery {
  public:
    /// @throws InvalidInput when there are no triangles, a triangle index is out of range, or a position is not finite.
    TriangleMeshQuery(Positions positions, std::vector<Triangle> triangles);
    ~TriangleMeshQuery() override;
    TriangleMeshQuery(const TriangleMeshQuery&) = delete;
    TriangleMeshQuery& operator=(const TriangleMeshQuery&) = delete;

    SurfaceSample closest(const Eigen::Vector3d& query) const override;
    /// The hint's triangle bounds the search at once, in place of a nearest-centroid search per size level.
    SurfaceSample closest(const Eigen::Vector3d& query, std::uint32_t hint) const override;
    double distanceTo(const Eigen::Vector3d& query) const override { return closest(query).distance; }
    bool isPointCloud() const noexcept override { return false; }
    const Positions& points() const noexcept override;
    const std::vector<Triangle>& triangles() const noexcept;
    /// Area-weighted unit vertex normals used for SurfaceSample::normal.
    const Positions& vertexNormals() const noexcept;
    /// Per vertex: does it lie on a boundary edge (an edge used by exactly one triangle)?
    const std::vector<bool>& boundaryVertices() const noexcept;

  private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

/// Nearest sample of an unordered point cloud. The returned point is the foot of the query on the nearest
/// sample's tangent plane, so a fit converges to the sampled surface rather than to the samples (their spacing
/// would otherwise bias every distance by about half of it).
class PointCloudQuery final : public SurfaceQuery {
  public:
    /// `normals`: unit normals, one per point (see estimatePointNormals). `boundary`: optional per-point flags
    /// (see estimateCloudBoundary; empty = none on the boundary).
    /// @throws InvalidInput when there are no points, normals do not match the points, or a value is not finite.
    PointCloudQuery(Positions points, Positions normals, std::vector<bool> boundary = {});
    ~PointCloudQuery() override;
    PointCloudQuery(const PointCloudQuery&) = delete;
    PointCloudQuery& operator=(const PointCloudQuery&) = delete;

    SurfaceSample closest(const Eigen::Vector3d& query) const override;
    using SurfaceQuery::closest;
    double distanceTo(const Eigen::Vector3d& query) const override;
    bool isPointCloud() const noexcept override { return true; }
    const Positions& points() const noexcept override;
    const Positions& normals() const noexcept;
    /// The k nearest samples of `query`, nearest first.
    std::vector<std::uint32_t> nearest(const Eigen::Vector3d& query, std::size_t k) const;

  private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

/// Closest point of triangle (a, b, c) to p, with its barycentric weights (Ericson, Real-Time Collision Detection 5.1.5).
Eigen::Vector3d closestPointOnTriangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                                       const Eigen::Vector3d& c, Eigen::Vector3d& barycentric);

} // namespace facsmap
