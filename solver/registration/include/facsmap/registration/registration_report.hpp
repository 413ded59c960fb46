#pragma once
/// @file
/// What a conform run reports: iterations and timings per stage, distances of the conformed template to the
/// face (mean, RMS, 95th percentile, max; overall and per region) in the face's units, landmark residuals, and
/// triangles the fit collapsed or flipped. Written as report.json, and as a per-vertex error PLY.

#include "facsmap/core/mesh.hpp"
#include "facsmap/geometry/mesh_quality.hpp"
#include "facsmap/registration/nonrigid_registration.hpp"
#include "facsmap/registration/rigid_registration.hpp"

#include <span>
#include <string>
#include <vector>

namespace facsmap {

struct DistanceStats {
    std::size_t count = 0;
    double mean = 0.0;
    double rms = 0.0;
    double p95 = 0.0;
    double max = 0.0;
};

/// Statistics of `values` (non-finite entries are skipped; all zero when nothing is left).
DistanceStats distanceStats(std::span<const double> values);

struct RegionDistance {
    std::string name;
    std::string ranges; ///< in template vertex indices
    DistanceStats distance;
    DistanceStats covered;          ///< over the region's vertices whose closest point is inside the face (see below)
    DistanceStats targetToTemplate; ///< over face points whose closest template triangle lies in the region
};

struct LandmarkResidual {
    std::string name;
    double afterRigid = 0.0;
    double afterNonrigid = 0.0;
};

struct RegistrationReport {
    std::string targetKind;           ///< "mesh" or "point cloud"
    std::string targetUnits;          ///< as the target landmark file says, may be empty
    std::size_t templateVertices = 0; ///< in the region
    std::size_t targetPoints = 0;
    bool targetNormalsEstimated = false;
    Similarity landmarkTransform; ///< Umeyama on the landmarks (template -> face)
    Similarity rigidTransform;    ///< after ICP
    int icpIterations = 0;
    std::size_t icpPairs = 0;
    double icpRms = 0.0;
    double secondsPrepare = 0.0; ///< target query structures, normals
    double secondsRigid = 0.0;
    double secondsNonrigid = 0.0;
    double secondsReport = 0.0;
    NonrigidResult nonrigid; ///< stage logs (positions cleared)
    /// Diagonal of the bounding box of the fitted region, in the face's units: the scale the checks of
    /// facsmap/pipeline/result_checks.hpp judge distances against.
    double faceSize = 0.0;
    DistanceStats distance; ///< over every template vertex in the region
    /// Over the template vertices whose closest point on the face is not on its boundary and has a normal within
    /// NonrigidOptions::maxNormalAngleDegrees of the template's: the part of the template the
    /// face has data for. A face that shows less than the template (a frontal mask such as the
    /// MediaPipe mesh, a scan with holes, a closed mouth where the template has inner lips) leaves the rest of the
    /// template to the stiffness term, far from any surface; `distance` counts those vertices, `covered` judges the
    /// fit where there is something to fit.
    DistanceStats covered;
    /// Distance of the face's points (vertices or samples) to the conformed template surface, over the points whose
    /// closest template point is not on the template's boundary: does the template reach every part of the face
    /// it covers? (`distance` and `covered` look the other way.)
    DistanceStats targetToTemplate;
    std::vector<RegionDistance> regions;
    std::vector<LandmarkResidual> landmarks;
    /// Template landmarks the face's landmark file does not name: the fit used the others (at least 5 in common).
    std::vector<std::string> unmatchedLandmarks;
    TriangleQuality triangles;
};

/// The report as pretty-printed JSON.
std::string reportToJson(const RegistrationReport& report);

} // namespace facsmap
