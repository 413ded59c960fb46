#pragma once
/// @file
/// Per-vertex 3x3 transforms between a neutral shape and a deformed one, from 1-ring vectors (docs/METHOD.md
/// section 2):
///   V_i = [v_i - v_j1, ..., v_i - v_jm, n_i],   T_i = V~_i V_i^T (V_i V_i^T)^-1.
///
/// Our reading (documented choice): the extra column n_i has the mean curvature normal's DIRECTION (sign aligned with
/// the outward area-weighted normal) and the LENGTH of the mean 1-ring edge. The mean curvature normal itself has
/// units 1/length and would weigh almost nothing beside the edges (|H| h ~ 0.05 on a face), leaving V V^T
/// near singular across the surface; giving it an edge's length makes the normal direction as well determined as
/// the tangent ones. Where the mean curvature normal is unreliable -- nearly flat (|H| h below a tolerance), on a
/// boundary (mouth, eyes, template border: an open fan has no curvature normal) or pointing away from the surface
/// normal -- the unit area-weighted normal is used instead. The inverse is Tikhonov-regularised towards the
/// identity, T = (V~ V^T + eps I)(V V^T + eps I)^-1 with eps relative to trace(V V^T), so a direction the 1-ring
/// does not see is left unchanged rather than collapsed, and an undeformed ring gives exactly T = I.

#include "facsmap/geometry/discrete_geometry.hpp"
#include "facsmap/core/mesh.hpp"

#include <Eigen/Core>

#include <span>
#include <vector>

namespace facsmap {

class OneRingBasis;
namespace detail {
struct FitWorkspace;
void fitDeviations(const OneRingBasis& basis, std::span<const Positions* const> shapes, float* out,
                   std::size_t rowStride, std::size_t componentStride, FitWorkspace& workspace);
} // namespace detail

struct OneRingOptions {
    double flatTolerance = 1.0e-3;  ///< |H| * mean edge length below this counts as flat
    double regularisation = 1.0e-4; ///< eps = regularisation * trace(V V^T) / 3
};

/// The extra column n_i of every vertex's 1-ring vector (see the file comment).
/// @throws InvalidInput when positions are non-finite or do not match `rings`.
Positions oneRingNormalColumns(const Positions& positions, std::span<const Triangle> triangles, const OneRings& rings,
                               const OneRingOptions& options = {});

/// T = (V~ V^T + eps I)(V V^T + eps I)^-1 for one vertex; V and V~ are 3 x (m+1), eps absolute.
/// @throws InvalidInput when the sizes differ.
Eigen::Matrix3d oneRingTransform(const Eigen::Matrix3Xd& neutral, const Eigen::Matrix3Xd& deformed, double eps);

/// The neutral half of every T_i, computed once per neutral shape: (V_i V_i^T + eps I)^-1 and V_i. Evaluating the
/// transforms of a further deformed shape then costs one 3x(m+1) by (m+1)x3 product per vertex.
class OneRingBasis {
  public:
    /// @throws InvalidInput when sizes do not match `rings` or positions are non-finite.
    OneRingBasis(const OneRings& rings, const Positions& neutral, std::span<const Triangle> triangles,
                 const OneRingOptions& options = {});

    std::size_t vertexCount() const noexcept { return inverses_.size(); }
    const Positions& normalColumns() const noexcept { return normalColumns_; }

    /// T_i of every vertex for one deformed shape (same topology as the neutral); exactly I where neither the vertex
    /// nor any of its 1-ring moved (the fit would give I up to rounding).
    /// @throws InvalidInput when `deformed` has the wrong size or is non-finite.
    std::vector<Eigen::Matrix3d> transforms(const Positions& deformed) const;
    /// The same into a caller's table of 9 * vertexCount() numbers: row i holds T_i column-major. No allocation
    /// per vertex: this is the per-AU path of deviation transfer.
    /// @throws InvalidInput when `deformed` has the wrong size or is non-finite, or the table's size is wrong.
    void transformsInto(const Positions& deformed, std::span<double> table) const;

  private:
    // The per-AU path of deviation transfer: several AUs' fits at once, one per vector lane (one_ring_lanes.hpp).
    friend void detail::fitDeviations(const OneRingBasis&, std::span<const Positions* const>, float*, std::size_t,
                                      std::size_t, detail::FitWorkspace&);

    OneRings rings_;
    std::vector<Triangle> triangles_;
    OneRingOptions options_;
    Positions neutral_;
    Positions normalColumns_;
    std::vector<Eigen::Matrix3d> inverses_;
    std::vector<double> eps_;
};

} // namespace facsmap
