#pragma once
/// @file
/// Correspondence, end to end (docs/METHOD.md section 1): conform a template (cut to a region) to a face given as a
/// mesh or a point cloud, guided by named landmarks: Umeyama on the landmarks, ICP, optimal-step nonrigid ICP,
/// and a report of the fit.

#include "facsmap/core/landmarks.hpp"
#include "facsmap/core/mesh.hpp"
#include "facsmap/registration/nonrigid_registration.hpp"
#include "facsmap/core/progress.hpp"
#include "facsmap/registration/registration_report.hpp"
#include "facsmap/registration/rigid_registration.hpp"

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace facsmap {

/// A named subset of template vertices the report gives distances for.
struct NamedRegion {
    std::string name;
    std::string ranges; ///< RANGES text in original template indices (see parseVertexRanges)
};

struct ConformOptions {
    /// Template vertices taking part (original indices, sorted unique); empty = all.
    std::vector<std::uint32_t> region;
    std::vector<NamedRegion> reportRegions;
    RigidIcpOptions rigid;
    NonrigidOptions nonrigid;
    bool nonrigidStage = true;
    std::size_t normalNeighbours = 12; ///< k for the normals of a cloud that has none
    /// Landmarks whose Umeyama residual exceeds this share of the landmarks' RMS spread make the run fail:
    /// a mislabelled landmark silently ruins a fit, so it is an error rather than a warning.
    double maxLandmarkResidual = 0.35;
    /// Whether the report measures the target -> template distances (RegistrationReport::targetToTemplate and each
    /// region's): a closest-point query of every target point, the report's costliest part on a dense target. The
    /// landmark search's refinement, which reads only the fit, goes without (0.05-0.1 s of a 50k-vertex target).
    bool measureTargetToTemplate = true;
    /// Threads of every stage (normals of a cloud, rigid, nonrigid, report); 0 = the cores. It replaces
    /// rigid.threads and nonrigid.threads; the result does not depend on it.
    unsigned threads = 0;
};

struct ConformResult {
    /// Every template vertex in template order: region vertices conformed, the others moved by the rigid transform.
    Positions positions;
    std::vector<bool> inRegion;   ///< per template vertex
    std::vector<double> distance; ///< per template vertex: distance to the face (NaN outside the region)
    Similarity rigid;             ///< template -> face after ICP
    RegistrationReport report;
};

/// Conforms `templateMesh` to `target`. Landmarks are matched by name; at least 5 must be common.
/// Template landmarks given as positions snap to the nearest region vertex.
/// @throws InvalidInput for fewer than 5 common landmarks, a landmark vertex out of range or outside the region,
///         a template without triangles or with (mostly) degenerate ones, a target with no data near its landmarks,
///         landmarks that disagree (residual above ConformOptions::maxLandmarkResidual);
///         SolverError when the nonrigid system cannot be solved.
/// `meshQuery`: for a mesh target, a TriangleMeshQuery over `target` the caller has built already (the landmark
/// search has; built here when null or for a cloud) - the same answers, without building it twice.
ConformResult conformTemplate(const Mesh& templateMesh, const Landmarks& templateLandmarks, const Mesh& target,
                              const Landmarks& targetLandmarks, const ConformOptions& options = {},
                              Progress* progress = nullptr, const SurfaceQuery* meshQuery = nullptr);

} // namespace facsmap
