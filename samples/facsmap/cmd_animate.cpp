// facsmap animate RIG --recipe NAME|FILE [--fps 30] --out DIR [--format obj|ply|glb]
// Plays the recipe on the GPU (facsmap/playback/player.hpp) and writes DIR/frame_0000.obj ... : the dense target with
// its own faces and vertex order, positions and normals of each frame (play_to_files.cpp). Each file is written
// atomically. --format glb writes one binary glTF instead (no GPU: facsmap/export/gltf_export.hpp): the rig's morph
// targets and the recipe as their weights animation, to --out itself when it ends in .glb, else to DIR/<recipe>.glb.

#include "commands.hpp"
#include "gltf_summary.hpp"
#include "output_directory.hpp"
#include "play_to_files.hpp"
#include "terminal_progress.hpp"

#include "facsmap/core/error.hpp"
#include "facsmap/export/gltf_export.hpp"
#include "facsmap/animation/recipe.hpp"
#include "facsmap/rig/rig_file.hpp"

#include <filesystem>
#include <optional>
#include <iostream>
#include <memory>
#include <string>

namespace facsmap::cli {
namespace {

struct AnimateArgs {
    std::string rig;
    std::string recipe;
    double fps = 30.0;
    std::string out;
    std::string format = "obj";
};

void runAnimate(const AnimateArgs& args) {
    if (args.format != "obj" && args.format != "ply" && args.format != "glb") {
        throw InvalidInput("--format " + args.format + ": expected obj, ply or glb");
    }
    // glb: --out is the file itself or a directory for RECIPE.glb.
    const std::filesystem::path out = args.out;
    const bool glbFile = args.format == "glb" && out.extension() == ".glb";
    checkOutputDirectory(glbFile ? out.parent_path() : out);
    // Frames are staged beside --out and moved in once every frame is written: a failure half way leaves --out as it
    // was. Locked before the rig is read, so a second writer of the same --out is refused at once.
    std::optional<StagedOutput> staged;
    if (args.format != "glb") {
        staged.emplace(args.out);
    }
    TerminalProgress progress;
    progress.stage("loading rig");
    const Rig rig = readRig(args.rig);
    const Recipe recipe = loadRecipe(args.recipe);
    progress.done();
    if (args.format == "glb") {
        std::filesystem::path file = out;
        if (!glbFile) {
            std::filesystem::create_directories(file);
            file /= recipe.name + ".glb";
        }
        GltfExportOptions gltf;
        gltf.fps = args.fps;
        progress.stage("export glTF");
        const GltfExportStats stats = exportGltf(file, rig, &recipe, gltf);
        progress.done();
        std::cout << describeGltfExport(file, rig.units, stats) << '\n';
        return;
    }
    PlayToFilesOptions options;
    options.fps = args.fps;
    options.extension = "." + args.format;
    const PlayToFilesResult result = playToFiles(rig, recipe, staged->path(), options, &progress);
    staged->commit();
    std::cout << "wrote " << result.frames << " frames of " << rig.target.vertexCount() << " vertices to " << args.out
              << " (" << result.gpuMillisecondsMedian << " ms GPU per frame on " << result.device << ")\n";
}

} // namespace

void addAnimateCommand(CLI::App& app) {
    auto args = std::make_shared<AnimateArgs>();
    CLI::App* cmd = app.add_subcommand("animate", "play a recipe on a rig on the GPU and write the frames");
    cmd->add_option("rig", args->rig, "rig file (.facsrig)")->required();
    cmd->add_option("--recipe", args->recipe, "built-in recipe name or recipe JSON file")->required();
    cmd->add_option("--fps", args->fps, "frames per second (default 30)");
    cmd->add_option("--out", args->out, "output directory (or FILE.glb with --format glb)")->required();
    cmd->add_option("--format", args->format, "obj, ply or glb (one glTF file with the animation; default obj)");
    cmd->callback([args] { runAnimate(*args); });
}

} // namespace facsmap::cli
