#pragma once
/// @file
/// Mesh: positions plus polygon faces kept exactly as given (triangles, quads, n-gons) and in the given vertex order.
/// A point cloud is a Mesh with no faces. Topology (Faces) is a separate value so AU frames can share one.

#include <Eigen/Core>

#include <array>
#include <cstdint>
#include <map>
#include <optional>
#include <span>
#include <string>
#include <vector>

namespace facsmap {

/// N x 3 positions, one row per vertex (row-major so the storage is x0 y0 z0 x1 ...).
using Positions = Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>;
/// N x 2 texture coordinates.
using TexCoords = Eigen::Matrix<double, Eigen::Dynamic, 2, Eigen::RowMajor>;
using Triangle = std::array<std::uint32_t, 3>;

/// Polygon faces as flat arrays: face f has the vertex indices indices()[offsets()[f] .. offsets()[f+1]).
class Faces {
  public:
    Faces() = default;

    /// Appends one polygon. @throws InvalidInput when it has fewer than 3 vertices.
    void add(std::span<const std::uint32_t> vertices);
    void add(std::initializer_list<std::uint32_t> vertices) { add(std::span(vertices.begin(), vertices.size())); }
    void reserve(std::size_t faces, std::size_t indices);

    std::size_t size() const noexcept { return offsets_.size() - 1; }
    bool empty() const noexcept { return size() == 0; }
    std::span<const std::uint32_t> operator[](std::size_t f) const {
        return {indices_.data() + offsets_[f], offsets_[f + 1] - offsets_[f]};
    }
    std::size_t arity(std::size_t f) const { return offsets_[f + 1] - offsets_[f]; }
    const std::vector<std::uint32_t>& offsets() const noexcept { return offsets_; }
    const std::vector<std::uint32_t>& indices() const noexcept { return indices_; }

    /// Number of faces per arity (3 -> triangles, 4 -> quads, ...).
    std::map<std::size_t, std::size_t> arityHistogram() const;
    /// Largest vertex index used plus one (0 when there are no faces).
    std::size_t vertexBound() const;

    /// A triangulated view: quads are split along their shorter diagonal (needs positions),
    /// n-gons are fanned. For binding and rendering only; the faces themselves stay as given.
    std::vector<Triangle>
    triangulate(const Eigen::Ref<const Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>>& positions) const;

    bool operator==(const Faces&) const = default;

  private:
    std::vector<std::uint32_t> offsets_{0};
    std::vector<std::uint32_t> indices_;
};

/// A polygon mesh or a point cloud.
struct Mesh {
    Positions positions;
    Faces faces;
    Positions normals;   ///< per-vertex normals as read from the file; empty when it had none
    TexCoords texcoords; ///< per-vertex texture coordinates where the format stores them so; may be empty

    std::size_t vertexCount() const noexcept { return static_cast<std::size_t>(positions.rows()); }
    bool isPointCloud() const noexcept { return faces.empty(); }
    std::vector<Triangle> triangles() const { return faces.triangulate(positions); }

    /// Checks the invariants every algorithm relies on: finite coordinates, face indices in range,
    /// normals (if any) one per vertex. @throws InvalidInput naming `what` and the first problem found.
    void validate(const std::string& what) const;
};

/// Axis-aligned bounds of a set of positions. @throws InvalidInput when empty.
struct Bounds {
    Eigen::Vector3d min;
    Eigen::Vector3d max;
    Eigen::Vector3d extent() const { return max - min; }
    double diagonal() const { return extent().norm(); }
};
Bounds boundsOf(const Positions& positions);

/// A vertex that `face` lists more than once (a degenerate face), if any: quadratic for small faces, a sorted copy
/// for large ones, so a hostile file's million-corner face costs O(k log k).
std::optional<std::uint32_t> repeatedCorner(std::span<const std::uint32_t> face);

} // namespace facsmap
