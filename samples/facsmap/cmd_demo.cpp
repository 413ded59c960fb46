// facsmap demo [--out DIR] [--data DIR] [--recipe NAME|FILE] [--fps N] [--size WxH] [--frames obj|none]
// The main job, end to end: a source face with AU peak frames, a different target face, conform -> deviation
// transfer -> binding -> rig -> GPU playback and rendering of an expression sequence. It ends with what a person looks
// at: contact_sheet.png (the six basic emotions at their peaks), demo.mp4 (the sequence; PNG frames in video/ when
// ffmpeg is absent) and demo.glb (the rig with the sequence, for any glTF viewer); mesh frames only with --frames obj.
// With no data it runs on the built-in SYNTHETIC faces (procedural, not measured from anyone), so it works on a
// fresh machine; with --data it uses ICT-FaceKit as the source and the Lee Perry-Smith head scan as the target.

#include "commands.hpp"
#include "output_directory.hpp"
#include "play_to_files.hpp"
#include "render_command.hpp"
#include "source_loading.hpp"
#include "terminal_progress.hpp"

#include "facsmap/core/atomic_file.hpp"
#include "facsmap/core/error.hpp"
#include "facsmap/export/gltf_export.hpp"
#include "facsmap/io/landmarks_json.hpp"
#include "facsmap/io/mesh_io.hpp"
#include "facsmap/rig/rig_file.hpp"
#include "facsmap/registration/rigid_registration.hpp"
#include "facsmap/fixtures/synthetic_face.hpp"
#include "facsmap/core/vertex_region.hpp"

#include <nlohmann/json.hpp>

#include <Eigen/Geometry>

#include <cstdio>
#include <filesystem>
#include <memory>

#ifndef FACSMAP_SOURCE_DIR
#define FACSMAP_SOURCE_DIR "."
#endif

namespace facsmap::cli {
namespace {

namespace fs = std::filesystem;

struct DemoArgs {
    std::string out = "facsmap-demo";
    std::string data;
    std::string recipe;
    double fps = 30.0;
    std::string size = "384x384";
    std::string frames = "none";
};

struct DemoInputs {
    std::string description;
    SourceFace source;
    Mesh target;
    Landmarks targetLandmarks;
    TransferPipelineOptions options;
};

// Source: the default synthetic face. Target: another synthetic person, denser, triangulated, in millimetres,
// turned 20 degrees and moved, so every stage (scale, pose, topology, density) has work to do.
DemoInputs syntheticInputs() {
    DemoInputs in;
    SyntheticFace source = makeSyntheticFace({});
    in.source.neutral = std::move(source.neutral);
    in.source.shapeNames = std::move(source.shapeNames);
    in.source.shapes = std::move(source.shapes);
    in.source.landmarks = std::move(source.landmarks);

    SyntheticFaceOptions targetOptions;
    targetOptions.resolution = 110;
    targetOptions.identity = syntheticIdentityFromSeed(7);
    targetOptions.triangles = true;
    targetOptions.unitsPerCm = 10.0;
    targetOptions.units = "mm";
    SyntheticFace target = makeSyntheticFace(targetOptions);
    Similarity pose;
    pose.rotation = Eigen::AngleAxisd(20.0 * 3.14159265358979 / 180.0, Eigen::Vector3d::UnitY()).toRotationMatrix();
    pose.translation = Eigen::Vector3d(120.0, -40.0, 300.0);
    target.neutral.positions = pose.apply(target.neutral.positions);
    in.target = std::move(target.neutral);
    in.targetLandmarks = std::move(target.landmarks);
    in.description = "SYNTHETIC source (" + source.name + ") onto SYNTHETIC target (" + target.name + ")";
    return in;
}

// Source: ICT-FaceKit neutral + its 35 expressions (skin region 0-11247). Target: the Lee Perry-Smith head scan.
DemoInputs realInputs(const fs::path& data) {
    const fs::path landmarks = fs::path(FACSMAP_SOURCE_DIR) / "data" / "landmarks";
    if (!fs::is_directory(landmarks)) {
        throw IoError(landmarks, "landmark files of the shared faces not found (they ship with the source tree)");
    }
    DemoInputs in;
    const fs::path ict = data / "ict-facekit";
    in.source = readSourceFace(ict / "generic_neutral_mesh.obj", shapeFiles({(ict / "expressions").string()}),
                               landmarks / "ict_neutral.json");
    const fs::path head = data / "lee-perry-smith-head" / "head.OBJ";
    in.target = readMesh(head);
    in.targetLandmarks = readLandmarks(landmarks / "lee_perry_smith_head.json");
    checkLandmarks(in.targetLandmarks, in.target, landmarks / "lee_perry_smith_head.json");
    in.options.templateRegion = parseVertexRanges("0-11247", in.source.neutral.vertexCount());
    in.description = "ICT-FaceKit (MIT) onto the Lee Perry-Smith head scan (CC BY 3.0, triplegangers.com)";
    return in;
}

// Every built-in expression in turn, one after the other: the demo's performance.
Recipe demoRecipe() {
    Recipe sequence;
    sequence.name = "six-basic-emotions";
    double start = 0.0;
    for (const std::string& name : builtinRecipeNames()) {
        const Recipe one = builtinRecipe(name);
        for (AuEvent event : one.events) {
            event.start += start;
            sequence.events.push_back(event);
        }
        start += one.duration() + 0.2;
    }
    return sequence;
}

void runDemo(const DemoArgs& args) {
    if (args.frames != "obj" && args.frames != "none") {
        throw InvalidInput("--frames " + args.frames + ": expected obj or none");
    }
    // Written beside --out and moved in once complete (frames included): a failed run leaves --out as it was. Made
    // first: it takes --out's lock.
    StagedOutput staged(args.out);
    // Before the pipeline's seconds of work: a mistyped recipe fails at once.
    const Recipe recipe = args.recipe.empty() ? demoRecipe() : loadRecipe(args.recipe);
    TerminalProgress progress;
    DemoInputs in;
    if (args.data.empty()) {
        in = syntheticInputs();
    } else {
        if (!fs::is_directory(args.data)) {
            throw InvalidInput("--data " + args.data + ": not a directory");
        }
        in = realInputs(args.data);
    }
    std::printf("facsmap demo: %s\n", in.description.c_str());
    std::printf("  source: %zu vertices, %zu AU shapes; target: %zu vertices, %zu faces\n",
                in.source.neutral.vertexCount(), in.source.shapes.size(), in.target.vertexCount(),
                in.target.faces.size());
    std::fflush(stdout);

    const TransferPipelineResult result =
        runTransferPipeline(in.source, nullptr, in.target, in.targetLandmarks, in.options, &progress);
    const RegistrationReport& fit = result.targetConform.report;

    const fs::path& out = staged.path();
    fs::create_directory(out / "shapes");
    writeRig(out / "rig.facsrig", result.rig);
    Mesh shapeMesh = in.target;
    shapeMesh.normals = Positions();
    progress.stage("write shapes");
    for (std::size_t k = 0; k < result.rig.shapeNames.size(); ++k) {
        shapeMesh.positions = shapeOnTarget(result.rig, k);
        writeMesh(out / "shapes" / (result.rig.shapeNames[k] + ".obj"), shapeMesh);
        progress.update(static_cast<double>(k + 1) / static_cast<double>(result.rig.shapeNames.size()));
    }
    progress.done();

    // What a person looks at, rendered from the rig just written (the render command's own code).
    const std::string rigFile = (out / "rig.facsrig").string();
    const std::string recipeFile = (out / "recipe.json").string();
    writeFileAtomically(
        recipeFile, [&](std::ostream& os) { os << recipeToJson(recipe) << "\n"; }, false);
    RenderArgs sheet;
    sheet.rig = rigFile;
    sheet.recipe = "happiness,sadness,surprise,fear,anger,disgust";
    sheet.out = out.string();
    sheet.size = "256x256";
    sheet.columns = 3;
    sheet.contactSheet = true;
    sheet.quiet = true;
    renderContactSheet(sheet);
    RenderArgs video;
    video.rig = rigFile;
    video.recipe = recipeFile;
    video.out = (out / "video").string();
    video.size = args.size;
    video.fps = args.fps;
    video.mp4 = !ffmpegOnPath().empty();
    video.quiet = true;
    renderAnimation(video);
    if (video.mp4) {
        // The video replaces its PNG frames.
        fs::rename(out / "video" / (recipe.name + ".mp4"), out / "demo.mp4");
        fs::remove_all(out / "video");
    }
    GltfExportOptions gltf;
    gltf.fps = args.fps;
    progress.stage("export glTF");
    (void)exportGltf(out / "demo.glb", result.rig, &recipe, gltf);
    progress.done();

    PlayToFilesResult played;
    if (args.frames == "obj") {
        PlayToFilesOptions playOptions;
        playOptions.fps = args.fps;
        played = playToFiles(result.rig, recipe, out / "frames", playOptions, &progress);
    }

    nlohmann::json summary = {{"description", in.description},
                              {"fit_rms", fit.distance.rms},
                              {"fit_p95", fit.distance.p95},
                              {"flipped_triangles", fit.triangles.flipped},
                              {"anchors", result.anchorCount},
                              {"seconds",
                               {{"conform", result.seconds.conformTarget},
                                {"factor", result.seconds.factor},
                                {"transfer", result.seconds.transfer},
                                {"bind", result.seconds.bind}}},
                              {"recipe", recipe.name},
                              {"outputs",
                               {{"contact_sheet", "contact_sheet.png"},
                                {"video", video.mp4 ? "demo.mp4" : "video/"},
                                {"gltf", "demo.glb"},
                                {"mesh_frames", args.frames == "obj" ? "frames/" : ""}}}};
    if (args.frames == "obj") {
        summary["frames"] = played.frames;
        summary["gpu_ms_per_frame"] = played.gpuMillisecondsMedian;
        summary["device"] = played.device;
    }
    const std::string text = summary.dump(2) + "\n";
    writeFileAtomically(
        out / "demo.json", [&](std::ostream& os) { os << text; }, false);
    staged.commit({"demo.json"});

    std::printf("  fit: RMS %.4g, p95 %.4g %s (flipped triangles: %zu)\n", fit.distance.rms, fit.distance.p95,
                in.targetLandmarks.units.c_str(), static_cast<std::size_t>(fit.triangles.flipped));
    std::printf("  transfer: %zu shapes, factor %.3f s, all shapes %.3f s; bind %.3f s\n", result.rig.shapeNames.size(),
                result.seconds.factor, result.seconds.transfer, result.seconds.bind);
    if (args.frames == "obj") {
        std::printf("  mesh frames '%s': %zu frames at %.0f fps, %.3f ms GPU per frame on %s\n", recipe.name.c_str(),
                    played.frames, args.fps, played.gpuMillisecondsMedian, played.device.c_str());
    }
    const fs::path shown(args.out);
    std::printf("  look at: %s (the six emotions), %s (the sequence), %s (any glTF viewer)\n",
                (shown / "contact_sheet.png").c_str(), (video.mp4 ? shown / "demo.mp4" : shown / "video").c_str(),
                (shown / "demo.glb").c_str());
    std::printf("  also wrote %s/{rig.facsrig, shapes/, recipe.json, demo.json%s}\n", args.out.c_str(),
                args.frames == "obj" ? ", frames/" : "");
}

} // namespace

void addDemoCommand(CLI::App& app) {
    auto args = std::make_shared<DemoArgs>();
    CLI::App* sub =
        app.add_subcommand("demo", "The whole pipeline end to end (built-in synthetic faces; real faces with --data)");
    sub->add_option("--out", args->out, "Output directory")->capture_default_str();
    sub->add_option("--data", args->data, "Shared data directory (ICT-FaceKit source, Lee Perry-Smith target)");
    sub->add_option("--recipe", args->recipe, "Built-in expression name or recipe JSON (default: all six in turn)");
    sub->add_option("--fps", args->fps, "Frames per second of the video and the glTF animation")->capture_default_str();
    sub->add_option("--size", args->size, "WIDTHxHEIGHT of the video")->capture_default_str();
    sub->add_option("--frames", args->frames, "also write the animation as mesh frames: obj, or none")
        ->capture_default_str();
    sub->callback([args] { runDemo(*args); });
}

} // namespace facsmap::cli
