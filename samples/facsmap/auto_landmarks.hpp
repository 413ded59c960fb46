#pragma once
// The landmarks the commands find themselves (registration/landmark_search.hpp): `facsmap landmarks`, and `conform` /
// `transfer` when no --target-landmarks (or, for `transfer`, no --source-landmarks) is given, and what their
// report.json says about them.

#include "facsmap/core/landmarks.hpp"
#include "facsmap/core/mesh.hpp"
#include "facsmap/core/progress.hpp"
#include "facsmap/registration/landmark_search.hpp"

#include <nlohmann/json.hpp>

#include <cstdint>
#include <filesystem>
#include <span>
#include <string>
#include <vector>

namespace facsmap::cli {

/// A template that finds landmarks: its mesh, its landmarks and the region of it that is matched (empty = all).
struct LandmarkTemplate {
    Mesh mesh;
    Landmarks landmarks;
    std::vector<std::uint32_t> region;
};

/// ICT-FaceKit's neutral of `data` (empty: $FACSMAP_DATA or ../shared/data) with the project's
/// data/landmarks/ict_neutral.json and its face 0-9408 (no back of the head, no eyes or teeth), the template of
/// `facsmap landmarks` and of a transfer without --source-landmarks or --template.
/// @throws InvalidInput naming `command` when no data directory holds ICT-FaceKit.
LandmarkTemplate defaultLandmarkTemplate(const std::string& data, const std::string& command);

/// What a search found on a target, with every vertex in the target file's own numbering (not the region's).
struct FoundOnTarget {
    LandmarkSearchResult search; ///< FoundLandmark::vertex renumbered to the file's vertices
    Landmarks landmarks;         ///< the same, as a landmarks file would give them
};

/// Searches the `templateLandmarks` of `templ` (its `templateRegion`, empty = all) on `target`, only on its
/// `targetRegion` (empty = all: what must not be taken for skin, a body's eyes, teeth and joint helpers, is cut away
/// first). `options.region` is replaced by `templateRegion`.
/// @throws InvalidInput naming `targetName` when the search refuses the target.
FoundOnTarget searchTarget(const Mesh& templ, const Landmarks& templateLandmarks,
                           std::span<const std::uint32_t> templateRegion, const Mesh& target,
                           std::span<const std::uint32_t> targetRegion, const std::string& targetName,
                           LandmarkSearchOptions options, Progress* progress);

/// The vertices of the mesh's largest connected piece (most vertices), in order; empty when it is in one piece or a
/// point cloud. A rig's source mesh holds eyes, teeth, gums and lashes as pieces of their own beside the skin, where
/// a found landmark could snap to a coincident vertex of another piece (ICT-FaceKit's inner eye corners onto its eye
/// blend mesh) or a small face among the teeth could score as well as the true pose's first guesses.
std::vector<std::uint32_t> largestPiece(const Mesh& mesh);

struct AutoLandmarks {
    Landmarks landmarks;   ///< in the target's own vertex numbering
    nlohmann::json report; ///< "found_automatically", each landmark's vertex and confidence, the pose search's figures
};

/// searchTarget with the default search options and `threads`, summarised for report.json, and one line on stdout.
AutoLandmarks findTargetLandmarks(const Mesh& templ, const Landmarks& templateLandmarks,
                                  std::span<const std::uint32_t> templateRegion, const Mesh& target,
                                  std::span<const std::uint32_t> targetRegion, const std::string& targetName,
                                  unsigned threads, Progress* progress);

} // namespace facsmap::cli
