// facsmap animate RIG --recipe NAME|FILE [--fps 30] --out DIR [--format obj|ply]
// Plays the recipe on the GPU (engine/player.hpp) and writes DIR/frame_0000.obj ... : the dense target with its own
// faces and vertex order, positions and normals of each frame (play_to_files.cpp). Each file is written atomically.

#include "commands.hpp"
#include "play_to_files.hpp"
#include "terminal_progress.hpp"

#include "facsmap/solver/error.hpp"
#include "facsmap/solver/recipe.hpp"
#include "facsmap/solver/rig_file.hpp"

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
    if (args.format != "obj" && args.format != "ply") {
        throw InvalidInput("--format " + args.format + ": expected obj or ply");
    }
    TerminalProgress progress;
    progress.stage("loading rig");
    const Rig rig = readRig(args.rig);
    const Recipe recipe = loadRecipe(args.recipe);
    progress.done();
    PlayToFilesOptions options;
    options.fps = args.fps;
    options.extension = "." + args.format;
    const PlayToFilesResult result = playToFiles(rig, recipe, args.out, options, &progress);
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
    cmd->add_option("--out", args->out, "output directory")->required();
    cmd->add_option("--format", args->format, "obj or ply (default obj)");
    cmd->callback([args] { runAnimate(*args); });
}

} // namespace facsmap::cli
