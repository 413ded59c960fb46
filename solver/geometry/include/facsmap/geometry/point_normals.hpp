#pragma once
/// @file
/// Normals of meshes and of point clouds, and the edge of a point cloud.

#include "facsmap/core/mesh.hpp"

#include <cstddef>
#include <span>
#include <vector>

namespace facsmap {

/// Area-weighted unit vertex normals of a triangle mesh (a vertex in no triangle, or only in degenerate ones,
/// gets a zero normal). @throws InvalidInput when a triangle index is out of range.
Positions vertexNormals(const Positions& positions, std::span<const Triangle> triangles);

/// The defaults of the cloud-edge test below: neighbours, and the off-centre threshold.
constexpr std::size_t kCloudBoundaryNeighbours = 16;
constexpr double kCloudBoundaryThreshold = 0.5;

/// Unit normals of an unordered point cloud from the PCA of each point's k nearest neighbours (smallest
/// eigenvector of their covariance), oriented away from the cloud's centroid: for a face seen from the front
/// that is "outwards". Concave places may still be flipped: see orientNormalsLike.
/// @throws InvalidInput when there are fewer than 3 points or k < 3.
/// `threads` (here and below): 0 = the cores; the result does not depend on it.
Positions estimatePointNormals(const Positions& points, std::size_t k = 12, unsigned threads = 0);

/// Unit PCA normals and edge flags of a point cloud.
struct CloudNormals {
    Positions normals;          ///< as estimatePointNormals
    std::vector<bool> boundary; ///< as estimateCloudBoundary (which does not depend on the normals' signs)
};

/// estimatePointNormals(points, normalNeighbours) and estimateCloudBoundary(points, normals,
/// boundaryNeighbours, threshold) from one k-d tree and one neighbour search per point, made in a spatially
/// coherent order. Same results as the two calls (up to ties in neighbour distances); on a 1M-point cloud the
/// two calls took most of `facsmap conform`'s time.
/// @throws InvalidInput when there are fewer than 3 points or a k < 3.
CloudNormals estimateCloudNormals(const Positions& points, std::size_t normalNeighbours = 12,
                                  std::size_t boundaryNeighbours = kCloudBoundaryNeighbours,
                                  double threshold = kCloudBoundaryThreshold, unsigned threads = 0);

/// Flips each normal whose direction disagrees with the normal of the nearest reference point (for example the
/// roughly aligned template): a consistent orientation where the centroid rule fails (nostrils, eye sockets).
/// Points farther than `maxDistance` from every reference point keep their orientation.
/// @throws InvalidInput when sizes do not match or the reference is empty.
void orientNormalsLike(const Positions& points, Positions& normals, const Positions& referencePoints,
                       const Positions& referenceNormals, double maxDistance, unsigned threads = 0);

/// Flags the samples on the edge of a point cloud (holes, the cut at the neck): the centroid of a sample's
/// k neighbours, in the tangent plane, lies far off the sample itself (more than `threshold` times their
/// mean distance). Interior samples of an evenly sampled surface have it near zero.
/// @throws InvalidInput when sizes do not match or k < 3.
std::vector<bool> estimateCloudBoundary(const Positions& points, const Positions& normals,
                                        std::size_t k = kCloudBoundaryNeighbours,
                                        double threshold = kCloudBoundaryThreshold, unsigned threads = 0);

} // namespace facsmap
