// facsmap landmarks TARGET --out L.json [--template T --template-landmarks TL [--template-region RANGES]]
//                   [--data DIR] [--target-region RANGES] [--units NAME] [--threads N] [--no-refine]
// Finds the template's named landmarks on a target mesh or point cloud in any pose and unit, with no landmark file
// for the target (registration/landmark_search.hpp). Writes L.json in the landmarks format (vertex indices of the
// target, or positions where a cloud has no point close by; each with its "confidence") and L.png beside it: the
// target seen from the front of the found face with the landmarks drawn on it. Without --template the template is
// the ICT-FaceKit neutral of --data (default $FACSMAP_DATA or ../shared/data) with the project's ICT landmarks and
// its face region 0-9408.

#include "commands.hpp"
#include "auto_landmarks.hpp"
#include "terminal_progress.hpp"

#include "facsmap/core/atomic_file.hpp"
#include "facsmap/core/error.hpp"
#include "facsmap/core/vertex_region.hpp"
#include "facsmap/imaging/image_io.hpp"
#include "facsmap/imaging/landmark_image.hpp"
#include "facsmap/io/landmarks_json.hpp"
#include "facsmap/io/mesh_io.hpp"

#include <nlohmann/json.hpp>

#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>

namespace facsmap::cli {
namespace {

namespace fs = std::filesystem;

struct LandmarksArgs {
    std::string target;
    std::string out;
    std::string templateMesh;
    std::string templateLandmarks;
    std::string templateRegion;
    std::string data;
    std::string targetRegion;
    std::string units;
    unsigned threads = 0;
    bool noRefine = false;
};

LandmarkTemplate templateInputs(const LandmarksArgs& args) {
    if (args.templateMesh.empty() != args.templateLandmarks.empty()) {
        throw InvalidInput("landmarks: give --template and --template-landmarks together (or neither: ICT-FaceKit)");
    }
    if (args.templateMesh.empty()) {
        LandmarkTemplate t = defaultLandmarkTemplate(args.data, "landmarks");
        if (!args.templateRegion.empty()) t.region = parseVertexRanges(args.templateRegion, t.mesh.vertexCount());
        return t;
    }
    LandmarkTemplate t;
    t.mesh = readMesh(args.templateMesh);
    t.landmarks = readLandmarks(args.templateLandmarks);
    checkLandmarks(t.landmarks, t.mesh, args.templateLandmarks);
    if (!args.templateRegion.empty()) t.region = parseVertexRanges(args.templateRegion, t.mesh.vertexCount());
    return t;
}

fs::path pictureOf(const fs::path& json) {
    fs::path png = json;
    png.replace_extension(".png");
    return png;
}

void runLandmarks(const LandmarksArgs& args) {
    const fs::path out(args.out);
    if (out.extension() != ".json") throw InvalidInput("landmarks: --out must name a .json file, not " + args.out);
    const LandmarkTemplate templ = templateInputs(args);
    const Mesh target = readMesh(args.target);
    const std::vector<std::uint32_t> targetRegion = args.targetRegion.empty()
                                                        ? std::vector<std::uint32_t>{}
                                                        : parseVertexRanges(args.targetRegion, target.vertexCount());
    LandmarkSearchOptions options;
    options.threads = args.threads;
    options.refine = !args.noRefine;
    TerminalProgress progress;
    const LandmarkSearchResult found =
        searchTarget(templ.mesh, templ.landmarks, templ.region, target, targetRegion, args.target, options, &progress)
            .search;
    // The picture shows what was searched: a body's eyes, teeth and joint helpers are not drawn over its face.
    const Mesh shown = targetRegion.empty() ? target : cutToVertices(target, targetRegion).mesh;

    nlohmann::json landmarks = nlohmann::json::object();
    std::vector<ImageLandmark> drawn;
    for (const FoundLandmark& f : found.landmarks) {
        nlohmann::json entry;
        if (f.vertex >= 0) entry["vertex"] = static_cast<std::uint64_t>(f.vertex);
        entry["position"] = {f.position.x(), f.position.y(), f.position.z()};
        entry["confidence"] = f.confidence;
        landmarks[f.name] = entry;
        drawn.push_back({f.name, f.position, f.confidence});
    }
    nlohmann::json doc;
    doc["units"] = args.units;
    doc["source"] = "facsmap landmarks " + fs::path(args.target).filename().string() +
                    " (found automatically: pose search, then the template conformed from it)";
    doc["pose"] = {{"coverage", found.coverage},
                   {"mismatch", found.mismatch},
                   {"runner_up_mismatch", found.runnerUpMismatch},
                   {"runner_up_degrees", found.runnerUpDegrees},
                   {"face_size", found.faceSize},
                   {"hypotheses", found.hypotheses},
                   {"seconds_search", found.secondsSearch},
                   {"seconds_refine", found.secondsRefine}};
    doc["landmarks"] = landmarks;

    LandmarkImageOptions image;
    image.view = found.pose.rotation.transpose(); // the template's front, whatever the target's pose
    image.focusRadius = 0.8 * found.faceSize;     // the face and a little round it (a body's face is small)
    char caption[128];
    std::snprintf(caption, sizeof caption, "%zu LANDMARKS  COVERAGE %.0f%%  %.1f S", found.landmarks.size(),
                  100.0 * found.coverage, found.secondsSearch + found.secondsRefine);
    image.caption = caption;
    const fs::path png = pictureOf(out);
    writePng(png, renderLandmarkImage(shown, drawn, image));
    const std::string text = doc.dump(2) + "\n";
    writeFileAtomically(
        out, [&](std::ostream& os) { os << text; }, false);

    std::cout << "found " << found.landmarks.size() << " landmarks on " << args.target << " ("
              << (shown.isPointCloud() ? "point cloud" : "mesh") << ", " << shown.vertexCount()
              << " points): template coverage " << static_cast<int>(100.0 * found.coverage + 0.5) << " %, "
              << found.hypotheses << " poses scored, search " << found.secondsSearch << " s, refine "
              << found.secondsRefine << " s\n";
    for (const FoundLandmark& f : found.landmarks) {
        std::printf("  %-24s %s  confidence %.2f\n", f.name.c_str(),
                    f.vertex >= 0
                        ? ("vertex " + std::to_string(landmarks[f.name]["vertex"].get<std::uint64_t>())).c_str()
                        : "position",
                    f.confidence);
    }
    std::cout << "wrote " << out.string() << ", " << png.string() << "\n";
}

} // namespace

void addLandmarksCommand(CLI::App& app) {
    auto args = std::make_shared<LandmarksArgs>();
    CLI::App* sub = app.add_subcommand(
        "landmarks", "Find the named landmarks on a face mesh or point cloud in any pose and unit (no labels needed)");
    sub->add_option("target", args->target, "Target mesh or point cloud (.obj/.ply)")->required();
    sub->add_option("--out", args->out, "Landmarks JSON to write (a picture of them is written beside it as .png)")
        ->required();
    sub->add_option("--template", args->templateMesh, "Template mesh (default: ICT-FaceKit's neutral from --data)");
    sub->add_option("--template-landmarks", args->templateLandmarks, "Template landmarks JSON (with --template)");
    sub->add_option("--template-region", args->templateRegion,
                    "Template vertices to match, inclusive ranges (default with ICT-FaceKit: its face, 0-9408)");
    sub->add_option("--data", args->data, "Shared data directory (default: $FACSMAP_DATA or ../shared/data)");
    sub->add_option("--target-region", args->targetRegion,
                    "Target vertex ranges to search (e.g. 0-13379, MakeHuman's skin); the rest is ignored");
    sub->add_option("--units", args->units, "Units written into the landmarks file (e.g. mm); default none");
    sub->add_option("--threads", args->threads, "Threads (default 0: the cores); results do not depend on it")
        ->check(CLI::Range(0U, 256U));
    sub->add_flag("--no-refine", args->noRefine, "Landmarks of the pose search only (no conform: faster, coarser)");
    sub->callback([args] { runLandmarks(*args); });
}

} // namespace facsmap::cli
