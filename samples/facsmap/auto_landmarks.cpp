#include "auto_landmarks.hpp"

#include "facsmap/core/error.hpp"
#include "facsmap/core/mesh_topology.hpp"
#include "facsmap/core/vertex_region.hpp"
#include "facsmap/fixtures/data_dir.hpp"
#include "facsmap/io/landmarks_json.hpp"
#include "facsmap/io/mesh_io.hpp"

#include <algorithm>
#include <iostream>
#include <optional>
#include <vector>

namespace facsmap::cli {

LandmarkTemplate defaultLandmarkTemplate(const std::string& data, const std::string& command) {
    namespace fs = std::filesystem;
    const std::vector<fs::path> roots{fs::path(FACSMAP_SOURCE_DIR)};
    const std::optional<fs::path> dir = data.empty() ? findSharedData(roots) : fs::path(data);
    if (!dir) {
        throw InvalidInput(command + ": no template and no data directory with ICT-FaceKit (pass --data or set "
                                     "FACSMAP_DATA)");
    }
    const fs::path marks = fs::path(FACSMAP_SOURCE_DIR) / "data" / "landmarks" / "ict_neutral.json";
    LandmarkTemplate t;
    t.mesh = readMesh(*dir / "ict-facekit" / "generic_neutral_mesh.obj");
    t.landmarks = readLandmarks(marks);
    checkLandmarks(t.landmarks, t.mesh, marks);
    t.region = parseVertexRanges("0-9408", t.mesh.vertexCount());
    return t;
}

std::vector<std::uint32_t> largestPiece(const Mesh& mesh) {
    if (mesh.isPointCloud()) return {};
    const Components pieces = connectedComponents(mesh.faces, mesh.vertexCount());
    if (pieces.count - pieces.isolated <= 1) return {};
    std::vector<std::size_t> size(pieces.count, 0);
    for (std::uint32_t label : pieces.label) ++size[label];
    const auto largest = static_cast<std::uint32_t>(std::max_element(size.begin(), size.end()) - size.begin());
    std::vector<std::uint32_t> out;
    out.reserve(size[largest]);
    for (std::uint32_t v = 0; v < pieces.label.size(); ++v) {
        if (pieces.label[v] == largest) out.push_back(v);
    }
    return out;
}

FoundOnTarget searchTarget(const Mesh& templ, const Landmarks& templateLandmarks,
                           std::span<const std::uint32_t> templateRegion, const Mesh& target,
                           std::span<const std::uint32_t> targetRegion, const std::string& targetName,
                           LandmarkSearchOptions options, Progress* progress) {
    options.region.assign(templateRegion.begin(), templateRegion.end());
    const SubMesh cut = targetRegion.empty() ? SubMesh{} : cutToVertices(target, targetRegion);
    const Mesh& searched = targetRegion.empty() ? target : cut.mesh;
    FoundOnTarget out;
    out.search = namingInvalidInput(
        targetName, [&] { return findLandmarks(templ, templateLandmarks, searched, options, progress); });
    if (!targetRegion.empty()) {
        for (FoundLandmark& f : out.search.landmarks) {
            if (f.vertex >= 0) f.vertex = cut.toOriginal[static_cast<std::size_t>(f.vertex)];
        }
    }
    out.landmarks = out.search.asLandmarks("");
    return out;
}

AutoLandmarks findTargetLandmarks(const Mesh& templ, const Landmarks& templateLandmarks,
                                  std::span<const std::uint32_t> templateRegion, const Mesh& target,
                                  std::span<const std::uint32_t> targetRegion, const std::string& targetName,
                                  unsigned threads, Progress* progress) {
    LandmarkSearchOptions options;
    options.threads = threads;
    const FoundOnTarget found =
        searchTarget(templ, templateLandmarks, templateRegion, target, targetRegion, targetName, options, progress);
    const LandmarkSearchResult& search = found.search;
    AutoLandmarks out;
    out.landmarks = found.landmarks;
    nlohmann::json marks = nlohmann::json::object();
    for (const FoundLandmark& f : search.landmarks) {
        nlohmann::json entry;
        if (f.vertex >= 0) {
            entry["vertex"] = static_cast<std::uint32_t>(f.vertex);
        } else {
            entry["position"] = {f.position.x(), f.position.y(), f.position.z()};
        }
        entry["confidence"] = f.confidence;
        marks[f.name] = entry;
    }
    out.report = {{"found_automatically", true},
                  {"landmarks", marks},
                  {"coverage", search.coverage},
                  {"mismatch", search.mismatch},
                  {"runner_up_mismatch", search.runnerUpMismatch},
                  {"hypotheses", search.hypotheses},
                  {"seconds_search", search.secondsSearch},
                  {"seconds_refine", search.secondsRefine}};
    double lowest = 1.0;
    for (const FoundLandmark& f : search.landmarks) lowest = std::min(lowest, f.confidence);
    std::cout << "found " << search.landmarks.size() << " landmarks on " << targetName << " automatically (template "
              << static_cast<int>(100.0 * search.coverage + 0.5) << " % on it; lowest confidence " << lowest << ")\n";
    return out;
}

} // namespace facsmap::cli
