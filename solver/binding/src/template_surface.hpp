#pragma once
// Private: the triangulated conformed template with what binding a point to it needs, and the anchor of a bound
// point (the template vertex it follows most). Shared by the closest-point binding and the seam consistency.

#include "facsmap/binding/binding.hpp"
#include "facsmap/core/mesh.hpp"
#include "facsmap/geometry/surface_query.hpp"

#include "facsmap/geometry/detail/kd_tree.hpp"

#include <Eigen/Core>

#include <array>
#include <cstdint>
#include <span>
#include <vector>

namespace facsmap::detail {

// BindingOptions' falloff (fractions of the template's bounding-box diagonal) on its own, so that this header needs
// no surface_binding.hpp (whose source file includes this one: a cycle between concepts).
struct Falloff {
    double fadeStart = 0.0;
    double fadeEnd = 0.0;
    double boundaryFadeEnd = 0.0;
};

// The triangulated template with normals, vertex -> incident triangles and vertex -> neighbouring vertices (CSR,
// neighbours ascending), the border edges, a k-d tree over the vertices.
class TemplateSurface {
  public:
    TemplateSurface(const Mesh& conformedTemplate, const Falloff& falloff);

    const std::vector<Triangle>& triangles() const noexcept { return tris_; }
    std::size_t vertexCount() const noexcept { return static_cast<std::size_t>(x_.rows()); }
    const KdTree3& tree() const noexcept { return tree_; }
    std::span<const std::uint32_t> incident(std::uint32_t v) const {
        return {incident_.data() + start_[v], start_[v + 1] - start_[v]};
    }
    std::span<const std::uint32_t> neighbours(std::uint32_t v) const {
        return {neighbours_.data() + neighbourStart_[v], neighbourStart_[v + 1] - neighbourStart_[v]};
    }
    Eigen::Vector3d position(std::uint32_t v) const { return x_.row(v).transpose(); }
    double diagonal() const noexcept { return diagonal_; }

    // Tests triangle `t` against the best closest point so far. Ties (a point closest to a shared edge or vertex)
    // go to the lowest triangle index: deterministic. Inline: the binding's inner loop.
    void consider(const Eigen::Vector3d& p, std::uint32_t t, double& best, std::uint32_t& bestTriangle,
                  Eigen::Vector2d& bestBary) const {
        const Triangle& tri = tris_[t];
        const Eigen::Vector3d a = x_.row(tri[0]), b = x_.row(tri[1]), c = x_.row(tri[2]);
        Eigen::Vector3d barycentric;
        (void)closestPointOnTriangle(p, a, b, c, barycentric); // surface_query's exact test
        const Eigen::Vector2d bary(barycentric[1], barycentric[2]);
        const double dist = (a + bary[0] * (b - a) + bary[1] * (c - a) - p).squaredNorm();
        if (dist < best || (dist == best && t < bestTriangle)) {
            best = dist;
            bestTriangle = t;
            bestBary = bary;
        }
    }

    // The binding of p to its closest point (squared distance `best`, barycentrics `bary`) on triangle `triangle`.
    BoundPoint bind(const Eigen::Vector3d& p, std::uint32_t triangle, const Eigen::Vector2d& bary, double best) const;

  private:
    const Positions& x_;
    std::vector<Triangle> tris_;
    Positions normals_;
    double diagonal_;
    KdTree3 tree_;
    Falloff falloff_;
    std::vector<std::uint32_t> start_, incident_, neighbourStart_, neighbours_;
    std::vector<std::array<bool, 3>> borderEdge_;
};

// A point on `triangle` at barycentrics (b1, b2), as far as anchorOf needs it (no offset, no weight).
inline BoundPoint pointOn(std::uint32_t triangle, const Eigen::Vector2d& bary) {
    BoundPoint b;
    b.triangle = triangle;
    b.b1 = static_cast<float>(bary[0]);
    b.b2 = static_cast<float>(bary[1]);
    return b;
}

// The template vertex a bound point follows most: the corner with the largest barycentric weight.
inline std::uint32_t anchorOf(const TemplateSurface& surface, const BoundPoint& b) {
    const Triangle& t = surface.triangles()[b.triangle];
    const float b0 = 1.0f - b.b1 - b.b2;
    if (b0 >= b.b1 && b0 >= b.b2) return t[0];
    return b.b1 >= b.b2 ? t[1] : t[2];
}

} // namespace facsmap::detail
