#pragma once
/// @file
/// Rigid stage of correspondence: a similarity (scale, rotation, translation) from landmark pairs (Umeyama 1991),
/// refined by ICP on closest points with rejection of pairs that are too far, on the face's boundary, or whose
/// normals disagree. Scale is always estimated: faces arrive in any unit and pose (docs/METHOD.md section 1).

#include "facsmap/core/mesh.hpp"
#include "facsmap/geometry/surface_query.hpp"

#include <Eigen/Core>

#include <span>

namespace facsmap {

/// x -> scale * rotation * x + translation.
struct Similarity {
    double scale = 1.0;
    Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
    Eigen::Vector3d translation = Eigen::Vector3d::Zero();

    Eigen::Vector3d apply(const Eigen::Vector3d& p) const { return scale * (rotation * p) + translation; }
    Positions apply(const Positions& points) const;
    /// Directions (normals) only rotate.
    Positions applyToDirections(const Positions& directions) const;
    Similarity inverse() const;
    /// `this` first, then `next`.
    Similarity then(const Similarity& next) const;
};

/// The weighted least-squares similarity mapping `from` onto `to` (Umeyama 1991; reflections excluded).
/// `weights` empty = all 1. `withScale` false gives a rigid transform (scale 1).
/// @throws InvalidInput when sizes differ, fewer than 3 points (of positive weight) are given, a weight is negative
///         or not finite, or the points are (nearly) collinear so that the rotation is undetermined.
Similarity umeyama(const Positions& from, const Positions& to, std::span<const double> weights = {},
                   bool withScale = true);

struct RigidIcpOptions {
    int maxIterations = 50;
    /// Stop when the transform moves the template by less than this RMS, relative to the template's RMS radius.
    double tolerance = 1e-6;
    double maxNormalAngleDegrees = 60.0; ///< pairs whose normals differ more are rejected
    double rejectFactor = 2.5;           ///< pairs farther than this times the median pair distance are rejected
    /// Landmarks as a share of the total data weight: they keep ICP from sliding along a smooth face.
    double landmarkShare = 0.2;
    bool estimateScale = true;
    unsigned threads = 0; ///< for the closest-point queries; 0 = the cores; the result does not depend on it
};

struct RigidIcpResult {
    Similarity transform;
    int iterations = 0;
    double rmsDistance = 0.0;  ///< of the accepted pairs, in target units
    std::size_t pairsUsed = 0; ///< accepted pairs in the last iteration
};

/// ICP of `templatePoints` (with `templateNormals`, unit, may be empty: no normal test) to `target`, starting
/// from `initial`. Point-to-plane in effect: each pair's target point is the foot of the moved template point on
/// the face (exact for meshes, the tangent plane for clouds), so iterating converges to the point-to-plane optimum.
/// `templateLandmarks[l]` should land on `targetLandmarks[l]` (rows paired; may be empty).
/// @throws InvalidInput when sizes do not match or no pair survives rejection.
RigidIcpResult rigidIcp(const Positions& templatePoints, const Positions& templateNormals, const SurfaceQuery& target,
                        const Similarity& initial, const Positions& templateLandmarks, const Positions& targetLandmarks,
                        const RigidIcpOptions& options = {});

} // namespace facsmap
