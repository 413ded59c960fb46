#pragma once
/// @file
/// Discrete differential geometry on a triangle mesh (Meyer, Desbrun, Schroeder and Barr 2003):
/// ordered 1-ring neighbourhoods, the cotangent Laplacian, mixed Voronoi areas and the mean curvature normal. Used by
/// deviation transfer (docs/METHOD.md section 2) and binding (section 3).

#include "facsmap/core/mesh.hpp"
#include "facsmap/geometry/point_normals.hpp"

#include <Eigen/Sparse>

#include <cstdint>
#include <span>
#include <vector>

namespace facsmap {

/// Vertex adjacency of a triangle mesh: the neighbours of each vertex in fan order around it. For a boundary vertex
/// the fan starts at a boundary edge, so consecutive neighbours share a triangle; non-manifold fans are listed
/// in a deterministic (first-seen) order and flagged as boundary.
class OneRings {
  public:
    OneRings() = default; ///< no vertices
    /// @throws InvalidInput when a triangle uses a vertex >= vertexCount or repeats a vertex.
    OneRings(std::size_t vertexCount, std::span<const Triangle> triangles);

    std::size_t vertexCount() const noexcept { return offsets_.size() - 1; }
    std::span<const std::uint32_t> neighbours(std::size_t vertex) const {
        return {neighbours_.data() + offsets_[vertex], offsets_[vertex + 1] - offsets_[vertex]};
    }
    /// True for a vertex on an open fan (mesh border, mouth and eye openings) or a non-manifold one.
    bool isBoundary(std::size_t vertex) const { return boundary_[vertex] != 0; }
    const std::vector<std::uint32_t>& offsets() const noexcept { return offsets_; }
    const std::vector<std::uint32_t>& flatNeighbours() const noexcept { return neighbours_; }

  private:
    std::vector<std::uint32_t> offsets_{0};
    std::vector<std::uint32_t> neighbours_;
    std::vector<std::uint8_t> boundary_;
};

/// How cotangents are made robust. A degenerate triangle has an infinite cotangent; an obtuse one a negative one.
struct CotangentOptions {
    double maxCotangent = 1.0e3;       ///< each corner's cotangent is clamped to [-max, max]
    bool clampNegativeWeights = false; ///< edge weights (cot a + cot b)/2 below minWeight are raised to it
    double minWeight = 1.0e-3;         ///< used when clampNegativeWeights (keeps the matrix an M-matrix)
};

/// The cotangent Laplacian as a positive semi-definite matrix: (L x)_i = sum_j w_ij (x_i - x_j) with
/// w_ij = (cot a_ij + cot b_ij) / 2. Rows of isolated vertices are empty.
/// @throws InvalidInput when positions are non-finite or a triangle index is out of range.
Eigen::SparseMatrix<double> cotangentLaplacian(const Positions& positions, std::span<const Triangle> triangles,
                                               const CotangentOptions& options = {});

/// Mixed Voronoi area per vertex (Meyer 2003, figure 4): Voronoi region for non-obtuse triangles, half or a
/// quarter of the area for obtuse ones; degenerate triangles give a third of their (tiny) area to each corner.
Eigen::VectorXd mixedVoronoiAreas(const Positions& positions, std::span<const Triangle> triangles);

/// Mean curvature normal H n per vertex, (L x)_i / (2 A_i) (Meyer 2003, eq. 8). For a sphere of radius r it has length
/// 1/r and points outward. Zero for a vertex with zero area. Uses options.maxCotangent only (never clamps edge
/// weights). Meaningless on boundary vertices (an open fan).
Positions meanCurvatureNormals(const Positions& positions, std::span<const Triangle> triangles,
                               const CotangentOptions& options = {});

// Area-weighted vertex normals: vertexNormals() of point_normals.hpp (included here).

/// Mean length of the edges from each vertex to its 1-ring neighbours (0 for an isolated vertex).
Eigen::VectorXd meanRingEdgeLengths(const Positions& positions, const OneRings& rings);

} // namespace facsmap
