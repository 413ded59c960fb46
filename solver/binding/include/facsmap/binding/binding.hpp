#pragma once
/// @file
/// Movement mapping (docs/METHOD.md section 3): every dense target vertex or point is bound to the conformed
/// template surface by a triangle, barycentric coordinates, a signed offset along the interpolated normal and a
/// falloff weight. Per frame, with the deformed template x(t) and its vertex normals n(t):
///
///   q(t)   = b0 x_a(t) + b1 x_b(t) + b2 x_c(t) + d * normalize(b0 n_a(t) + b1 n_b(t) + b2 n_c(t))
///   p(t)   = p_rest + w * (q(t) - q(0))
///
/// p_rest is the target's own neutral position, so an unmoving template reproduces the target exactly, and
/// w in [0, 1] fades geometry the template does not cover (neck, back of the head, inside the mouth) to stillness.

#include "facsmap/core/mesh.hpp"

#include <cstdint>
#include <vector>

namespace facsmap {

/// The binding of one dense vertex. b0 = 1 - b1 - b2.
struct BoundPoint {
    std::uint32_t triangle = 0; ///< index into Binding::templateTriangles
    float b1 = 0.0f;
    float b2 = 0.0f;
    float offset = 0.0f; ///< signed distance along the interpolated template normal, in target units
    float weight = 0.0f; ///< falloff: 1 follows the template fully, 0 stays still
    bool operator==(const BoundPoint&) const = default;
};

struct Binding {
    std::vector<Triangle> templateTriangles; ///< triangulated conformed template (its vertex indices)
    std::vector<BoundPoint> points;          ///< one per dense target vertex, in the target's vertex order
    bool operator==(const Binding&) const = default;
};

} // namespace facsmap
