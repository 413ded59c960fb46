// facsmap transfer --source-neutral N --source-shapes DIR_OR_FILES... [--source-landmarks NL]
//                  [--template T --template-landmarks TL] [--template-region RANGES] [--source-region RANGES]
//                  --target X [--target-region RANGES] [--target-landmarks XL] --out DIR [--data DIR]
// Without --target-landmarks the template finds the target's landmarks itself (as `facsmap landmarks`; report.json
// has them under "automatic_landmarks" with their confidences). Without --source-landmarks the template finds the
// source's, or ICT-FaceKit's face does when the source neutral is the template (report.json:
// "automatic_source_landmarks").
// Writes DIR/rig.facsrig, DIR/conformed.obj (the template conformed to the target, template vertex order),
// DIR/report.json (per-stage seconds, fit errors) and DIR/shapes/<shape>.obj|ply: every source shape on the
// TARGET's own vertices, same count and order as the target file, its own faces (.ply for a point cloud).
// Everything is computed before the first file is written, and every file is written under a temporary name.

#include "commands.hpp"
#include "transfer_command.hpp"
#include "auto_landmarks.hpp"
#include "output_directory.hpp"
#include "fit_messages.hpp"
#include "source_loading.hpp"
#include "terminal_progress.hpp"

#include "facsmap/core/error.hpp"
#include "facsmap/core/stopwatch.hpp"
#include "facsmap/core/atomic_file.hpp"
#include "facsmap/io/mesh_io.hpp"
#include "facsmap/io/landmarks_json.hpp"
#include "facsmap/registration/registration_report.hpp"
#include "facsmap/rig/rig_file.hpp"
#include "facsmap/core/vertex_region.hpp"

#include <nlohmann/json.hpp>

#include <cmath>
#include <filesystem>
#include <memory>
#include <optional>

namespace facsmap::cli {
namespace {

nlohmann::json timingsJson(const TransferTimings& t, double readSeconds, double writeSeconds) {
    return {{"read_s", readSeconds},
            {"conform_source_s", t.conformSource},
            {"conform_target_s", t.conformTarget},
            {"factor_s", t.factor},
            {"transfer_s", t.transfer},
            {"bind_s", t.bind},
            {"write_s", writeSeconds}};
}

// Removes every timing of a report, wherever it is nested: by the reports' convention their keys are "seconds" or end
// in "_s" (conform's per-iteration query_s, factor_s, solve_s, its timings_s, ...).
void dropTimings(nlohmann::json& json) {
    if (json.is_object()) {
        for (auto it = json.begin(); it != json.end();) {
            const std::string& key = it.key();
            if (key == "seconds" || (key.size() > 2 && key.compare(key.size() - 2, 2, "_s") == 0)) {
                it = json.erase(it);
            } else {
                dropTimings(*it);
                ++it;
            }
        }
    } else if (json.is_array()) {
        for (nlohmann::json& element : json) {
            dropTimings(element);
        }
    }
}

// --template-region, named after the mesh the ranges index: the template, which is the source neutral when none is
// given.
std::vector<std::uint32_t> templateRegionOf(const TransferArgs& args, const Mesh& templateMesh) {
    if (args.templateRegion.empty()) return {};
    return namingInvalidInput((args.templateMesh.empty() ? args.sourceNeutral : args.templateMesh) +
                                  ": --template-region",
                              [&] { return parseVertexRanges(args.templateRegion, templateMesh.vertexCount()); });
}

std::vector<std::uint32_t> sourceRegionOf(const TransferArgs& args, const Mesh& neutral) {
    if (args.sourceRegion.empty()) return {};
    return namingInvalidInput(args.sourceNeutral + ": --source-region",
                              [&] { return parseVertexRanges(args.sourceRegion, neutral.vertexCount()); });
}

} // namespace

TransferSource readTransferSource(const TransferArgs& args) {
    const Stopwatch reading;
    TransferSource source;
    source.face = readSourceFace(args.sourceNeutral, shapeFiles(args.sourceShapes), args.sourceLandmarks, args.threads);
    if (!args.templateMesh.empty()) {
        source.templ = std::make_unique<TemplateFace>();
        source.templ->mesh = readMesh(args.templateMesh);
        source.templ->landmarks = readLandmarks(args.templateLandmarks);
        checkLandmarks(source.templ->landmarks, source.templ->mesh, args.templateLandmarks);
    }
    source.readSeconds = reading.seconds();
    if (args.sourceLandmarks.empty()) {
        // Found on the source neutral by the template, or, when the source neutral is the template itself, by
        // ICT-FaceKit's face as `facsmap landmarks` finds them; within --source-region, else (the source being the
        // template) --template-region, the part that is fitted, else the neutral's largest piece (a rig's eyes and
        // teeth are pieces of their own; ICT-FaceKit's largest, the skin with its mouth socket, was refused as
        // ambiguous once the protrusion candidates were spaced by their radius: the ICP from a pose 10 degrees off
        // drifted to 19 among the socket's walls, while the skin alone and the whole neutral are found).
        LandmarkTemplate ict;
        if (!source.templ) ict = defaultLandmarkTemplate(args.data, "transfer");
        const Mesh& finder = source.templ ? source.templ->mesh : ict.mesh;
        const std::vector<std::uint32_t> region = source.templ ? templateRegionOf(args, finder) : ict.region;
        TerminalProgress searching;
        std::vector<std::uint32_t> searched = sourceRegionOf(args, source.face.neutral);
        if (searched.empty() && !source.templ) searched = templateRegionOf(args, source.face.neutral);
        if (searched.empty()) searched = largestPiece(source.face.neutral);
        AutoLandmarks found =
            findTargetLandmarks(finder, source.templ ? source.templ->landmarks : ict.landmarks, region,
                                source.face.neutral, searched, args.sourceNeutral, args.threads, &searching);
        source.face.landmarks = std::move(found.landmarks);
        source.automaticLandmarks = std::move(found.report);
    }
    return source;
}

void transferOnto(const TransferArgs& args, const TransferSource& transferSource, TransferCache* cache) {
    namespace fs = std::filesystem;
    // Written beside --out and moved in once complete: a failed write leaves no rig without its shapes. Made first:
    // it takes --out's lock, so a second transfer into the same --out is refused before it fits anything.
    StagedOutput staged(args.out);
    const Stopwatch reading;
    const SourceFace& source = transferSource.face;
    const TemplateFace* templ = transferSource.templ.get();
    const Mesh target = readMesh(args.target);
    // Without --target-landmarks the template finds them (registration/landmark_search.hpp); report.json says so.
    const bool automatic = args.targetLandmarks.empty();
    const std::string landmarkName = automatic ? "automatic landmarks" : args.targetLandmarks;
    Landmarks targetLandmarks;
    if (!automatic) {
        targetLandmarks = readLandmarks(args.targetLandmarks);
        checkLandmarks(targetLandmarks, target, args.targetLandmarks);
    }
    const double readSeconds = transferSource.readSeconds + reading.seconds();

    TransferPipelineOptions options;
    options.conform.threads = args.threads;
    options.transfer.threads = args.threads;
    options.binding.threads = args.threads;
    const Mesh& templateMesh = templ ? templ->mesh : source.neutral;
    options.templateRegion = templateRegionOf(args, templateMesh);
    const std::string sourceLandmarkName = args.sourceLandmarks.empty() ? "automatic landmarks" : args.sourceLandmarks;
    options.sourceRegion = sourceRegionOf(args, source.neutral);
    if (!options.sourceRegion.empty()) {
        // Errors name the file the region refers to: the neutral for its ranges, the landmarks for a landmark outside.
        (void)landmarksInCut(source.landmarks, cutToVertices(source.neutral, options.sourceRegion).fromOriginal,
                             sourceLandmarkName, "source"); // fail before the fit, naming the file
    }
    if (!args.targetRegion.empty()) {
        options.targetRegion = namingInvalidInput(args.target + ": --target-region", [&] {
            return parseVertexRanges(args.targetRegion, target.vertexCount());
        });
        if (!automatic) {
            (void)landmarksInCut(targetLandmarks, cutToVertices(target, options.targetRegion).fromOriginal,
                                 args.targetLandmarks); // fail before the fit, naming the file
        }
    }
    std::optional<AutoLandmarks> found;
    if (automatic) {
        TerminalProgress searching;
        found = findTargetLandmarks(templ ? templ->mesh : source.neutral, templ ? templ->landmarks : source.landmarks,
                                    options.templateRegion, target, options.targetRegion, args.target, args.threads,
                                    &searching);
        targetLandmarks = found->landmarks;
    }
    options.targetName = args.target + " with " + landmarkName;
    options.sourceName = args.sourceNeutral + " with " + sourceLandmarkName;
    TerminalProgress progress;
    const TransferPipelineResult result =
        runTransferPipeline(source, templ, target, targetLandmarks, options, &progress, cache);
    noteUnmatchedLandmarks(result.targetConform.report, landmarkName);
    if (result.sourceConform) {
        noteUnmatchedLandmarks(result.sourceConform->report, sourceLandmarkName);
    }
    const std::vector<ResultWarning> warnings = checkTransfer(result);
    printWarnings(warnings, args.out);

    const Stopwatch writing;
    const fs::path& out = staged.path();
    fs::create_directory(out / "shapes"); // not _directories: a staging directory removed under us is an error
    progress.stage("write rig and shapes");
    writeRig(out / "rig.facsrig", result.rig);
    Mesh conformed = templateMesh;
    conformed.positions = result.targetConform.positions;
    conformed.normals = Positions();
    writeMesh(out / "conformed.obj", conformed);
    const std::string extension = target.isPointCloud() ? ".ply" : ".obj";
    Mesh shapeMesh = target;
    shapeMesh.normals = Positions(); // the target's rest normals would be wrong on a deformed shape
    for (std::size_t k = 0; k < result.rig.shapeNames.size(); ++k) {
        shapeMesh.positions = shapeOnTarget(result.rig, k);
        writeMesh(out / "shapes" / (result.rig.shapeNames[k] + extension), shapeMesh);
        progress.update(static_cast<double>(k + 1) / static_cast<double>(result.rig.shapeNames.size()),
                        result.rig.shapeNames[k]);
    }
    progress.done();
    const double writeSeconds = writing.seconds();

    nlohmann::json report;
    report["target"] = args.target;
    report["target_vertices"] = target.vertexCount();
    report["template_vertices"] = result.rig.templateNeutral.rows();
    if (result.sourceConform) {
        report["source_vertices"] = source.neutral.vertexCount();
        report["source_region_vertices"] = result.sourceRegionVertices.size(); // conformed and bound to
    }
    report["shapes"] = result.rig.shapeNames;
    nlohmann::json aus = nlohmann::json::array();
    for (const ActionUnit& au : result.rig.actionUnits) {
        aus.push_back(au.name);
    }
    report["action_units"] = aus;
    report["anchors"] = result.anchorCount;
    report["solve_residual"] = result.solveResidual;
    report["solve_pivot_ratio"] =
        std::isfinite(result.solvePivotRatio) ? nlohmann::json(result.solvePivotRatio) : nlohmann::json(nullptr);
    report["warnings"] = warningsJson(warnings);
    report["seconds"] = timingsJson(result.seconds, readSeconds, writeSeconds);
    report["conform_target"] = nlohmann::json::parse(reportToJson(result.targetConform.report));
    if (found) report["automatic_landmarks"] = found->report;
    if (!transferSource.automaticLandmarks.is_null()) {
        report["automatic_source_landmarks"] = transferSource.automaticLandmarks;
    }
    if (result.sourceConform) {
        report["conform_source"] = nlohmann::json::parse(reportToJson(result.sourceConform->report));
    }
    if (!args.reportSeconds) {
        dropTimings(report);
    }
    const std::string text = report.dump(2) + "\n";
    writeFileAtomically(
        out / "report.json", [&](std::ostream& os) { os << text; }, false);
    staged.commit({"report.json"});
}

void addTransferCommand(CLI::App& app) {
    auto args = std::make_shared<TransferArgs>();
    CLI::App* sub = app.add_subcommand(
        "transfer", "Transfer every source AU shape onto a target and write its rig (conform, transfer, bind)");
    sub->add_option("--source-neutral", args->sourceNeutral, "Source neutral mesh")->required();
    sub->add_option("--source-shapes", args->sourceShapes, "Directory of AU shape meshes, or files")->required();
    sub->add_option("--source-landmarks", args->sourceLandmarks,
                    "Landmarks JSON of the source neutral; default: found automatically (by --template, or by "
                    "ICT-FaceKit's face of --data when there is no --template)");
    auto* templ = sub->add_option("--template", args->templateMesh, "Template mesh (default: the source neutral)");
    sub->add_option("--template-landmarks", args->templateLandmarks, "Landmarks JSON of the template")->needs(templ);
    templ->needs(sub->get_option("--template-landmarks"));
    sub->add_option("--template-region", args->templateRegion, "Template vertex ranges, e.g. 0-11247");
    sub->add_option("--source-region", args->sourceRegion,
                    "Source vertex ranges the template is conformed and bound to (e.g. 0-11247, ICT-FaceKit's skin); "
                    "default: the source's pieces that hold a landmark");
    sub->add_option("--target", args->target, "Target mesh or point cloud (.obj, .ply)")->required();
    sub->add_option("--target-region", args->targetRegion,
                    "Target vertex ranges the template is fitted to (e.g. 0-13379, MakeHuman's skin); the rest stays "
                    "still");
    sub->add_option("--target-landmarks", args->targetLandmarks,
                    "Landmarks JSON of the target; default: found automatically (as `facsmap landmarks`)");
    sub->add_option("--out", args->out, "Output directory")->required();
    sub->add_option("--data", args->data,
                    "Shared data directory of the ICT-FaceKit template that finds the source's landmarks (without "
                    "--source-landmarks and --template; default: $FACSMAP_DATA or ../shared/data)");
    sub->add_option("--threads", args->threads,
                    "Threads of every stage (default 0: the cores); results do not "
                    "depend on it")
        ->check(CLI::Range(0U, 256U));
    sub->callback([args] {
        checkOutputDirectory(args->out); // before the source is read: a bad --out fails at once
        transferOnto(*args, readTransferSource(*args));
    });
}

} // namespace facsmap::cli
