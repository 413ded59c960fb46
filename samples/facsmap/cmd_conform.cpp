// facsmap conform --template T --template-landmarks TL [--template-region RANGES] --target X [--target-landmarks XL]
//                 --out DIR
// Without --target-landmarks the template finds them itself (as `facsmap landmarks`; report.json has them under
// "automatic_landmarks" with their confidences).
// Writes DIR/conformed.obj (every template vertex, template order: region vertices conformed, the others moved by
// the rigid transform so the file keeps the template's vertex count, order and faces), DIR/report.json and
// DIR/error.ply (the region, coloured by distance to the face as error.png is) and DIR/error.png (the same drawn on the CPU, front
// view in the template's frame, viridis 0 .. p95, with a colour bar).

#include "commands.hpp"
#include "auto_landmarks.hpp"
#include "output_directory.hpp"
#include "fit_messages.hpp"
#include "terminal_progress.hpp"

#include "facsmap/registration/conform.hpp"
#include "facsmap/core/atomic_file.hpp"
#include "facsmap/core/error.hpp"
#include "facsmap/imaging/error_image.hpp"
#include "facsmap/imaging/image_io.hpp"
#include "facsmap/io/landmarks_json.hpp"
#include "facsmap/io/mesh_io.hpp"
#include "facsmap/io/ply_io.hpp"
#include "facsmap/registration/registration_report.hpp"
#include "facsmap/core/vertex_region.hpp"

#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <optional>

namespace facsmap::cli {
namespace {

struct ConformArgs {
    std::string templateMesh;
    std::string templateLandmarks;
    std::string templateRegion;
    std::string target;
    std::string targetRegion;
    std::string targetLandmarks;
    std::string out;
    std::vector<std::string> reportRegions;
    double landmarkWeight = -1.0;
    double landmarkFloor = -1.0;
    bool rigidOnly = false;
    unsigned threads = 0;
};

void runConform(const ConformArgs& args) {
    // Staged, and moved into --out once every file is written: a fit or a write that fails leaves --out as it was.
    // Made first: it takes --out's lock, so a second conform into the same --out is refused before it fits.
    StagedOutput staged(args.out);
    const Mesh templ = readMesh(args.templateMesh);
    const Landmarks templLm = readLandmarks(args.templateLandmarks);
    checkLandmarks(templLm, templ, args.templateLandmarks);
    Mesh target = readMesh(args.target);
    // Without --target-landmarks the template finds them (registration/landmark_search.hpp); report.json says so.
    const bool automatic = args.targetLandmarks.empty();
    const std::string landmarkName = automatic ? "automatic landmarks" : args.targetLandmarks;
    std::optional<AutoLandmarks> found;
    std::vector<std::uint32_t> templateRegion;
    if (!args.templateRegion.empty()) templateRegion = parseVertexRanges(args.templateRegion, templ.vertexCount());
    Landmarks targetLm;
    if (automatic) {
        const std::vector<std::uint32_t> targetRegion =
            args.targetRegion.empty() ? std::vector<std::uint32_t>{}
                                      : parseVertexRanges(args.targetRegion, target.vertexCount());
        TerminalProgress searching;
        found = findTargetLandmarks(templ, templLm, templateRegion, target, targetRegion, args.target, args.threads,
                                    &searching);
        targetLm = found->landmarks;
    } else {
        targetLm = readLandmarks(args.targetLandmarks);
        checkLandmarks(targetLm, target, args.targetLandmarks);
    }
    if (!args.targetRegion.empty()) {
        // Geometry the face must not attract the template to (a body's teeth, eyes and joint helpers) is cut away;
        // vertex landmarks are renumbered into the cut.
        SubMesh cut = cutToVertices(target, parseVertexRanges(args.targetRegion, target.vertexCount()));
        targetLm = landmarksInCut(targetLm, cut.fromOriginal, landmarkName);
        target = std::move(cut.mesh);
    }

    ConformOptions options;
    options.threads = args.threads;
    options.region = templateRegion;
    for (const std::string& r : args.reportRegions) {
        const auto eq = r.find('=');
        if (eq == std::string::npos || eq == 0) {
            throw InvalidInput("--report-region '" + r + "': expected NAME=RANGES");
        }
        options.reportRegions.push_back({r.substr(0, eq), r.substr(eq + 1)});
        (void)parseVertexRanges(options.reportRegions.back().ranges, templ.vertexCount()); // fail before the fit
    }
    if (args.landmarkWeight >= 0.0) {
        options.nonrigid.landmarkWeight = args.landmarkWeight;
    }
    if (args.landmarkFloor >= 0.0) {
        options.nonrigid.landmarkFloor = args.landmarkFloor;
    }
    options.nonrigidStage = !args.rigidOnly;

    TerminalProgress progress;
    const ConformResult result = namingInvalidInput(args.target + " with " + landmarkName, [&] {
        return conformTemplate(templ, templLm, target, targetLm, options, &progress);
    });
    noteUnmatchedLandmarks(result.report, landmarkName);
    const std::vector<ResultWarning> warnings = checkFit(result.report, "the target");
    printWarnings(warnings, args.out);
    const std::filesystem::path& out = staged.path();

    Mesh conformed = templ;
    conformed.positions = result.positions;
    conformed.normals = Positions(); // stale after the fit
    writeMesh(out / "conformed.obj", conformed);
    nlohmann::json report = nlohmann::json::parse(reportToJson(result.report));
    report["warnings"] = warningsJson(warnings);
    if (found) report["automatic_landmarks"] = found->report;
    const std::string reportText = report.dump(2) + "\n";
    writeFileAtomically(
        out / "report.json", [&](std::ostream& os) { os << reportText; }, false);
    // The error mesh is the region only: outside it there is no fit to colour.
    std::vector<std::uint32_t> region = options.region;
    if (region.empty()) {
        for (std::uint32_t i = 0; i < templ.vertexCount(); ++i) {
            region.push_back(i);
        }
    }
    SubMesh sub = cutToVertices(conformed, region);
    std::vector<double> distance;
    distance.reserve(region.size());
    for (std::uint32_t v : region) {
        distance.push_back(result.distance[v]);
    }
    const double scaleMax = std::max(result.report.distance.p95, 1e-12);
    {
        // The same colours as error.png (one colour map for the error data), the distance itself as "quality".
        PlyWriteOptions ply;
        ply.doublePrecision = false;
        ply.comment =
            "facsmap conform: distance to the face, viridis 0 .. " + std::to_string(scaleMax) + ", grey: none";
        for (const Rgba8 c : errorColours(distance, scaleMax)) ply.colours.push_back({c.r, c.g, c.b});
        for (const double d : distance) ply.scalars.push_back(static_cast<float>(d));
        writePly(out / "error.ply", sub.mesh, ply);
    }
    {
        // Seen from the front of the template (its +Z), whatever the target's pose: undo the fitted rotation.
        ErrorImageOptions imageOptions;
        imageOptions.view = result.rigid.rotation.transpose();
        imageOptions.units = targetLm.units;
        char caption[96];
        std::snprintf(caption, sizeof caption, "RMS %.3g  P95 %.3g  MAX %.3g", result.report.distance.rms,
                      result.report.distance.p95, result.report.distance.max);
        imageOptions.caption = caption;
        if (!sub.mesh.isPointCloud()) {
            writePng(out / "error.png", renderErrorImage(sub.mesh, distance, scaleMax, imageOptions));
        }
    }

    staged.commit({"report.json"});
    const std::filesystem::path written(args.out);

    const auto& d = result.report.distance;
    std::cout << "conformed " << region.size() << " template vertices to " << result.report.targetKind << " ("
              << target.vertexCount() << " points): distance mean " << d.mean << ", rms " << d.rms << ", p95 " << d.p95
              << ", max " << d.max << " " << (targetLm.units.empty() ? "(target units)" : targetLm.units)
              << " (where the face has data: rms " << result.report.covered.rms << ", p95 " << result.report.covered.p95
              << " over " << result.report.covered.count << " vertices)"
              << "; degenerate triangles " << result.report.triangles.degenerate << ", flipped "
              << result.report.triangles.flipped << "\n"
              << "wrote " << (written / "conformed.obj").string() << ", " << (written / "report.json").string() << ", "
              << (written / "error.ply").string() << ", " << (written / "error.png").string() << "\n";
}

} // namespace

void addConformCommand(CLI::App& app) {
    auto args = std::make_shared<ConformArgs>();
    CLI::App* sub = app.add_subcommand("conform", "Conform a template face to a target face (mesh or point cloud)");
    sub->add_option("--template", args->templateMesh, "Template mesh (.obj/.ply)")->required();
    sub->add_option("--template-landmarks", args->templateLandmarks, "Template landmarks JSON")->required();
    sub->add_option("--template-region", args->templateRegion,
                    "Template vertices to fit, comma-separated inclusive ranges (e.g. 0-11247)");
    sub->add_option("--target", args->target, "Target mesh or point cloud (.obj/.ply)")->required();
    sub->add_option("--target-region", args->targetRegion,
                    "Target vertex ranges to fit to (e.g. 0-13379, MakeHuman's skin); the rest is ignored");
    sub->add_option("--target-landmarks", args->targetLandmarks,
                    "Target landmarks JSON (same names); default: found automatically (as `facsmap landmarks`)");
    sub->add_option("--out", args->out, "Output directory")->required();
    sub->add_option("--threads", args->threads,
                    "Threads of every stage (default 0: the cores); results do not "
                    "depend on it")
        ->check(CLI::Range(0U, 256U));
    sub->add_option("--report-region", args->reportRegions,
                    "NAME=RANGES: also report distances over these template vertices (repeatable)");
    sub->add_option("--landmark-weight", args->landmarkWeight, "Landmark weight in the stiffest stage (default 10)");
    sub->add_option("--landmark-floor", args->landmarkFloor, "Landmark weight never goes below this (default 2)");
    sub->add_flag("--rigid-only", args->rigidOnly, "Stop after the rigid stage");
    sub->callback([args] { runConform(*args); });
}

} // namespace facsmap::cli
