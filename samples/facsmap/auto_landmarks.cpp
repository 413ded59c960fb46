#include "auto_landmarks.hpp"

#include "facsmap/core/error.hpp"
#include "facsmap/core/vertex_region.hpp"
#include "facsmap/registration/landmark_search.hpp"

#include <iostream>
#include <vector>

namespace facsmap::cli {

AutoLandmarks findTargetLandmarks(const Mesh& templ, const Landmarks& templateLandmarks,
                                  std::span<const std::uint32_t> templateRegion, const Mesh& target,
                                  std::span<const std::uint32_t> targetRegion, const std::string& targetName,
                                  unsigned threads, Progress* progress) {
    LandmarkSearchOptions options;
    options.region.assign(templateRegion.begin(), templateRegion.end());
    options.threads = threads;
    const SubMesh cut = targetRegion.empty() ? SubMesh{} : cutToVertices(target, targetRegion);
    const Mesh& searched = targetRegion.empty() ? target : cut.mesh;
    const LandmarkSearchResult found = namingInvalidInput(
        targetName, [&] { return findLandmarks(templ, templateLandmarks, searched, options, progress); });
    AutoLandmarks out;
    out.landmarks = found.asLandmarks("");
    nlohmann::json marks = nlohmann::json::object();
    for (const FoundLandmark& f : found.landmarks) {
        nlohmann::json entry;
        if (f.vertex >= 0) {
            const auto v = targetRegion.empty() ? static_cast<std::uint32_t>(f.vertex)
                                                : cut.toOriginal[static_cast<std::size_t>(f.vertex)];
            out.landmarks.byName[f.name].vertex = v;
            entry["vertex"] = v;
        } else {
            entry["position"] = {f.position.x(), f.position.y(), f.position.z()};
        }
        entry["confidence"] = f.confidence;
        marks[f.name] = entry;
    }
    out.report = {{"found_automatically", true},
                  {"landmarks", marks},
                  {"coverage", found.coverage},
                  {"mismatch", found.mismatch},
                  {"runner_up_mismatch", found.runnerUpMismatch},
                  {"hypotheses", found.hypotheses},
                  {"seconds_search", found.secondsSearch},
                  {"seconds_refine", found.secondsRefine}};
    std::cout << "found " << found.landmarks.size() << " landmarks on " << targetName << " automatically (template "
              << static_cast<int>(100.0 * found.coverage + 0.5) << " % on it; lowest confidence ";
    double lowest = 1.0;
    for (const FoundLandmark& f : found.landmarks) lowest = std::min(lowest, f.confidence);
    std::cout << lowest << ")\n";
    return out;
}

} // namespace facsmap::cli
