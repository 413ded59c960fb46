#pragma once
/// @file
/// Nonrigid stage of correspondence: optimal-step nonrigid ICP (Amberg, Romdhani, Vetter 2007; the per-vertex
/// affine of Allen, Curless, Popovic 2003). Unknown: one 3x4 affine X_i per template vertex, stacked as a 4n x 3
/// matrix. For fixed correspondences
///   E(X) = sum_i w_i^2 |v_i^T X_i - u_i|^2 + alpha^2 sum_(i,j) |G (X_i - X_j)|^2 + beta^2 sum_l |v_l^T X_l - t_l|^2,
/// G = diag(1, 1, 1, gamma), is linear least squares whose normal matrix has a fixed sparsity pattern: it is
/// analysed once and only refactored numerically per iteration.
///
/// Our choices where the paper leaves room (documented here because they decide quality):
/// - correspondences are closest points on the face's surface (not vertices), in a frame normalised to the
///   template's RMS radius so the stiffness schedule means the same in any unit;
/// - a pair is rejected when the face point is on the face's boundary, farther than the distance limit, or its
///   normal disagrees with the template's; template boundary vertices (eye and mouth openings, region cut) take no
///   data term at all and vertices within a few rings of them accept only closely agreeing normals, so openings
///   neither glue shut nor slide into the holes of the face;
/// - landmarks keep a floor weight through every stage, which pins tangential sliding (drift).
/// @see Amberg et al., "Optimal Step Nonrigid ICP Algorithms for Surface Registration", CVPR 2007.

#include "facsmap/core/mesh.hpp"
#include "facsmap/core/progress.hpp"
#include "facsmap/geometry/surface_query.hpp"
#include "facsmap/registration/nonrigid_result.hpp"

#include <cstdint>
#include <span>
#include <string>
#include <vector>

namespace facsmap {

struct NonrigidOptions {
    /// alpha per outer stage, stiff to soft, in the frame normalised to the template's RMS radius (docs/METHOD.md
    /// section 1). Every stage costs a factorisation; with Anderson acceleration these six reach the fit of the eight
    /// first used (docs/tuning.md).
    std::vector<double> stiffness{50, 5, 2, 0.8, 0.5, 0.2};
    double gamma = 1.0;           ///< weight of the translation part in the stiffness term
    double landmarkWeight = 10.0; ///< beta in the first stage; scaled down with alpha afterwards ...
    double landmarkFloor = 2.0;   ///< ... but never below this
    /// Cap of inner iterations per stage; with Anderson acceleration 8 fit as well as 15 (docs/tuning.md).
    int maxInnerIterations = 8;
    /// Refactor within a stage when more than this share of the pairs changed acceptance since the last
    /// factorisation (the matrix depends only on which pairs are accepted); pairs gained in between join at the next
    /// stage. A factorisation costs as much as several iterations (docs/tuning.md).
    double refactorShare = 0.1;
    /// A stage has converged when the mean vertex move of an iteration is below this (relative to the template's
    /// RMS radius).
    double convergence = 2e-5;
    /// Steps of history for Anderson acceleration of the inner loop (0 = plain ICP steps; docs/tuning.md).
    int andersonDepth = 5;
    double maxNormalAngleDegrees = 60.0;  ///< pairs whose normals differ more are rejected
    double holeNormalAngleDegrees = 30.0; ///< the same, for vertices within holeRings of a template boundary
    /// Compare normals up to sign (|n.m|): for targets whose normals have no trustworthy sign, such as PCA
    /// normals of a point cloud (conformTemplate sets it when it estimates them). Their sign comes from the
    /// roughly aligned template's nearest point, which in folds (an ear) lies on the wrong side, and the signed test
    /// would reject whole patches there (docs/tuning.md).
    bool unsignedTargetNormals = false;
    int holeRings = 2;
    double holeStiffness = 4.0; ///< stiffness multiplier (squared weight) of edges within holeRings of a boundary
    /// Fold repair, after the last stage: triangles the fit turned over (normal against the template's) get the
    /// edges within foldRings of their vertices foldStiffness times stiffer, and the affines within foldRings + 2
    /// are solved again with the others held (the last stage's alpha and inner iterations, a small system), up to
    /// foldRepairRounds times (0 = never). Folds sit where the template's triangles are smaller than the fit's
    /// sliding: the mouth corners. Wider rings or milder stiffening repair more folds but tear the lip seam of a
    /// closed-mouth scan (docs/tuning.md).
    int foldRepairRounds = 5;
    int foldRings = 0;
    double foldStiffness = 8.0;
    /// Pairs farther than this (relative to the template's RMS radius) are rejected, and farther than
    /// rejectFactor times the median pair distance of the iteration. The median shrinks as the fit converges, so
    /// with a small factor a region that lags behind (a large chin, a long throat) falls outside the limit for good;
    /// a larger maxDistance attaches scans to the wrong geometry (docs/tuning.md).
    double maxDistance = 0.1;
    double rejectFactor = 30.0;
    double minRejectDistance = 0.02; ///< the median rule never rejects closer than this (relative)
    unsigned threads = 0;            ///< for the closest-point queries; 0 = the cores; the result does not depend on it
};

/// Deforms `templatePositions` (already rigidly aligned to `target`) onto `target`.
/// `landmarkVertices[l]` of the template should land on row l of `landmarkTargets`.
/// @throws InvalidInput when there are no triangles, an index is out of range, a position is not finite, or the
///         landmark lists differ in length; SolverError when the normal matrix cannot be factorised.
NonrigidResult nonrigidRegister(const Positions& templatePositions, std::span<const Triangle> templateTriangles,
                                const SurfaceQuery& target, std::span<const std::uint32_t> landmarkVertices,
                                const Positions& landmarkTargets, const NonrigidOptions& options = {},
                                Progress* progress = nullptr);

} // namespace facsmap
