#pragma once
/// @file
/// Automatic landmarks (docs/METHOD.md, section 1, "Automatic landmarks"): the named landmarks of a template found on a target mesh or point
/// cloud in any pose and unit, with no landmarks given for the target. A global pose search places the template's face
/// on the target (nose-tip candidates from the target's own surface, many orientations and scales each, scored by how
/// much of the template lands on the target and with agreeing normals, the best refined by a similarity ICP); then
/// the template is conformed to the target from that pose (conform.hpp, with the pose's landmarks weighted lightly, so
/// the surface decides), and each template landmark's conformed position is the found landmark.

#include "facsmap/core/landmarks.hpp"
#include "facsmap/core/mesh.hpp"
#include "facsmap/core/progress.hpp"
#include "facsmap/registration/conform.hpp"
#include "facsmap/registration/rigid_registration.hpp"

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace facsmap {

/// The refinement's conform options: conform.hpp's defaults with the short stiffness schedule 10, 2, 0.8, ten rigid
/// iterations and, per stage, 5 inner iterations on a mesh and 8 on a point cloud (docs/tuning.md, "Landmark
/// refinement schedule": the found landmarks within 0.01-0.05 cm of the full schedule's on the shared faces, in two
/// thirds of its time; a cloud's fit, through a subsample, needs the longer stages for its transfer to stay within 3 % of
/// the hand-labelled one).
ConformOptions landmarkRefinement(bool pointCloud = false);

struct LandmarkSearchOptions {
    /// Template vertices taking part (original indices, sorted unique); empty = all. A face region (no back of the
    /// head) is what the search matches best: a partial face mask has nothing else.
    std::vector<std::uint32_t> region;
    /// Points the pose search looks at: samples of a mesh's surface, a stride subsample of a larger cloud.
    std::size_t searchPoints = 100000;
    std::size_t anchors = 24;   ///< nose-tip candidates kept per protrusion radius
    int rolls = 12;             ///< orientations about each candidate's forward direction
    std::size_t finalists = 64; ///< best hypotheses refined by ICP
    /// The pose is refused as "no face-like region" when less than this share of the template's inner face lands on
    /// the target (measured: faces 0.61-0.99, a sphere, a bumpy plane and the back of a head 0.26-0.37).
    double minCoverage = 0.5;
    /// The pose is refused as "ambiguous orientation" when a pose within a face size of the best but turned by more
    /// than 30 degrees has a mismatch within this margin of the best's (the shared faces: 0.02-0.34 apart). A pose
    /// more than a face size away that covers the template within 5 % as much refuses it as "several faces".
    double ambiguityMargin = 0.01;
    bool refine = true; ///< conform from the found pose (false: the pose search's landmarks only)
    /// Of the refinement (empty: landmarkRefinement() for the target's kind); its region and threads are set from
    /// this struct's, its landmark weights to light ones.
    std::optional<ConformOptions> conform;
    unsigned threads = 0; ///< 0 = the cores; the result does not depend on it
};

/// One found landmark.
struct FoundLandmark {
    std::string name;
    Eigen::Vector3d position = Eigen::Vector3d::Zero(); ///< on the target, target units
    /// Nearest target vertex (a mesh, or a cloud point within a fiftieth of the face size); -1: none that close.
    std::int64_t vertex = -1;
    /// 0..1: how well the conformed template lies on the target at the landmark (exp(-distance / (a hundredth of
    /// the face size))) times how clearly the pose won against the runner-up (its mismatch margin / 0.2, at most 1).
    double confidence = 0.0;
};

struct LandmarkSearchResult {
    std::vector<FoundLandmark> landmarks; ///< in the template's landmark order (by name)
    Similarity pose;                      ///< template -> target of the pose search
    double coverage = 0.0; ///< share of the template's samples within the match tolerance of the target at `pose`
    double featureCoverage = 0.0;  ///< the same for the samples around the template's landmarks
    double mismatch = 0.0;         ///< the pose's score: mean truncated squared distance (0 = on the surface, 1 = off)
    double runnerUpMismatch = 0.0; ///< the best pose turned or moved away from `pose` (see ambiguityMargin)
    double runnerUpDegrees = 0.0;  ///< its rotation from `pose`
    double runnerUpCoverage = 0.0; ///< its coverage
    double runnerUpApart = 0.0;    ///< its distance from `pose`, in face sizes
    std::size_t hypotheses = 0;    ///< poses scored
    double faceSize = 0.0;         ///< the template region's bounding-box diagonal at the pose, target units
    double secondsSearch = 0.0;
    double secondsRefine = 0.0;
    /// The found landmarks as a landmarks file: vertex indices where FoundLandmark::vertex >= 0, else positions.
    Landmarks asLandmarks(const std::string& units) const;
};

/// Finds `templateLandmarks` (vertices of `templateMesh`; "nose_tip" is required, it anchors the search) on `target`.
/// Deterministic and the same for any thread count.
/// @throws InvalidInput when the template has no nose_tip landmark or no triangles in the region, the target has
///         fewer than 100 points or a non-finite one, no pose covers minCoverage of the template ("no face-like
///         region"), a second face-like region fits about as well ("several faces"), or two poses more than 30
///         degrees apart fit alike ("ambiguous orientation"); and what conformTemplate throws during the refinement.
LandmarkSearchResult findLandmarks(const Mesh& templateMesh, const Landmarks& templateLandmarks, const Mesh& target,
                                   const LandmarkSearchOptions& options = {}, Progress* progress = nullptr);

} // namespace facsmap
