#pragma once
// The target landmarks `facsmap conform` and `facsmap transfer` find themselves when no --target-landmarks is given
// (registration/landmark_search.hpp), and what their report.json says about them.

#include "facsmap/core/landmarks.hpp"
#include "facsmap/core/mesh.hpp"
#include "facsmap/core/progress.hpp"

#include <nlohmann/json.hpp>

#include <cstdint>
#include <span>
#include <string>

namespace facsmap::cli {

struct AutoLandmarks {
    Landmarks landmarks;   ///< in the target's own vertex numbering
    nlohmann::json report; ///< "found_automatically", each landmark's vertex and confidence, the pose search's figures
};

/// Finds `templateLandmarks` of `templ` (its `templateRegion`, empty = all) on `target`, searching only its
/// `targetRegion` (empty = all). @throws InvalidInput naming `targetName` when the search refuses the target.
AutoLandmarks findTargetLandmarks(const Mesh& templ, const Landmarks& templateLandmarks,
                                  std::span<const std::uint32_t> templateRegion, const Mesh& target,
                                  std::span<const std::uint32_t> targetRegion, const std::string& targetName,
                                  unsigned threads, Progress* progress);

} // namespace facsmap::cli
