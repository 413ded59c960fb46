#pragma once
/// @file
/// The correspondence step of the NICP: each template vertex's closest point on the face, and the rules that
/// reject a pair (PairRules; NonrigidOptions has their tuning). A pair of vertex i is accepted when
/// - i is in a triangle and not on the template's boundary (openings take no data term at all);
/// - the face point is not on the face's boundary;
/// - the normals agree: n_i . m >= cos(maxNormalAngle), cos(holeNormalAngle) within holeRings of a boundary
///   (|n_i . m| for unsignedTargetNormals);
/// - its distance is at most min(maxDistance, max(minRejectDistance, rejectFactor * median)), the median over the
///   pairs the rules above accept that are within maxDistance.
/// Distances are in the normalised frame (NormalisedFrame).

#include "nicp_system.hpp"

#include "facsmap/core/mesh.hpp"
#include "facsmap/geometry/surface_query.hpp"

#include <cstdint>
#include <limits>
#include <span>
#include <vector>

namespace facsmap {

/// The rejection rules' parameters: NonrigidOptions' of the same names, the angles as cosines. The tuned values
/// live in NonrigidOptions only; these defaults reject nothing but boundaries.
struct PairRules {
    double cosMaxNormalAngle = -1.0;
    double cosHoleNormalAngle = -1.0;
    bool unsignedTargetNormals = false;
    double maxDistance = std::numeric_limits<double>::infinity();
    double rejectFactor = 1.0;
    double minRejectDistance = std::numeric_limits<double>::infinity();
    unsigned threads = 0; ///< for the queries; 0 = the cores; the pairs do not depend on it
};

class ClosestPointPairs {
  public:
    /// The pairs of a template with `triangles` and n = boundary.size() vertices with the face `target`;
    /// `nearHole`: the vertices within holeRings of the template's boundary. Keeps references to `target` and
    /// `triangles`.
    ClosestPointPairs(const SurfaceQuery& target, std::span<const Triangle> triangles, const NormalisedFrame& frame,
                      const std::vector<bool>& boundary, std::vector<bool> nearHole, const PairRules& rules);

    /// Accepted pairs and the sum of their squared distances.
    struct Figures {
        std::size_t accepted = 0;
        double squaredDistances = 0.0;
    };
    /// Pairs the vertices of `current` (the deformed template), only those of `only` when given (the others keep
    /// their last closest points), then applies the rejection rules to all.
    Figures update(const Positions& current, const std::vector<bool>* only = nullptr);
    const NicpPairs& pairs() const noexcept { return pairs_; }

  private:
    const SurfaceQuery& target_;
    std::span<const Triangle> triangles_;
    NormalisedFrame frame_;
    PairRules rules_;
    std::vector<bool> noData_; // boundary vertices and vertices in no triangle
    std::vector<bool> nearHole_;
    NicpPairs pairs_;
    std::vector<double> distance_;
    std::vector<char> candidate_; // passes every rule but the distance limit
    // Each vertex's answering element of the last query: the template moves little per iteration, so it bounds
    // the next search at once (ICT skin queries: 20 instead of 33 ms a pass, one thread).
    std::vector<std::uint32_t> element_;
};

} // namespace facsmap
