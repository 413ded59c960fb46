#pragma once
/// @file
/// Mesh quality under a deformation: triangles a fit collapsed or turned over, judged against a reference pose.
/// The conform report counts them and the nonrigid fold repair stiffens around them, by the same test.

#include "facsmap/core/mesh.hpp"

#include <cstddef>
#include <span>

namespace facsmap {

/// Triangles of a deformed mesh that lost their shape: degenerate = area below `degenerateRatio` times the
/// triangle's area in the reference (or a zero-area reference triangle); flipped = its normal points against the
/// reference triangle's normal. `reference` should be the template after the rigid stage.
struct TriangleQuality {
    std::size_t triangles = 0;
    std::size_t degenerate = 0;
    std::size_t flipped = 0;
};
TriangleQuality triangleQuality(const Positions& reference, const Positions& deformed,
                                std::span<const Triangle> triangles, double degenerateRatio = 0.01);

enum class TriangleShape { Kept, Degenerate, Flipped };
/// One triangle as triangleQuality counts it.
TriangleShape triangleShape(const Positions& reference, const Positions& deformed, const Triangle& triangle,
                            double degenerateRatio = 0.01);

} // namespace facsmap
