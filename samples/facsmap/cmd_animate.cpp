// facsmap animate RIG --recipe NAME|FILE [--fps 30] --out DIR [--format obj|ply]
// Plays the recipe on the GPU (engine/player.hpp) and writes DIR/frame_0000.obj ... : the dense target with its own
// faces and vertex order, positions and normals of each frame. Two frames in flight: the GPU computes frame k+1
// while frame k is written. Each file is written atomically (writeMesh).

#include "commands.hpp"
#include "terminal_progress.hpp"

#include "facsmap/engine/context.hpp"
#include "facsmap/engine/player.hpp"
#include "facsmap/solver/error.hpp"
#include "facsmap/solver/mesh_io.hpp"
#include "facsmap/solver/playback_rig.hpp"
#include "facsmap/solver/recipe.hpp"
#include "facsmap/solver/rig_file.hpp"

#include <cmath>
#include <cstdio>
#include <filesystem>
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
    if (!(args.fps > 0.0 && args.fps <= 1000.0)) {
        throw InvalidInput("--fps " + std::to_string(args.fps) + ": expected a rate in (0, 1000]");
    }
    if (args.format != "obj" && args.format != "ply") {
        throw InvalidInput("--format " + args.format + ": expected obj or ply");
    }
    TerminalProgress progress;
    progress.stage("loading rig");
    const Rig rig = readRig(args.rig);
    const Recipe recipe = loadRecipe(args.recipe);
    std::vector<std::string> auNames;
    for (const ActionUnit& au : rig.actionUnits) auNames.push_back(au.name);
    checkAgainst(recipe, auNames);
    const PlaybackRig playback = buildPlaybackRig(rig);
    progress.done();

    const Context context;
    PlayerOptions options;
    options.readback = true;
    options.framesInFlight = 2;
    options.format = PlayerVertexFormat::PositionNormalFloat;
    Player player(context, playback, options);
    player.setRecipe(recipe);

    std::filesystem::create_directories(args.out);
    const auto frames = static_cast<std::size_t>(std::floor(recipe.duration() * args.fps)) + 1;
    Mesh mesh;
    mesh.faces = rig.target.faces;
    mesh.positions.resize(static_cast<Eigen::Index>(playback.denseVertices), 3);
    mesh.normals.resize(static_cast<Eigen::Index>(playback.denseVertices), 3);
    progress.stage("writing " + std::to_string(frames) + " frames");
    std::vector<PlayerFrame> inFlight;
    for (std::size_t k = 0; k < std::min<std::size_t>(2, frames); ++k) {
        inFlight.push_back(player.submit(static_cast<double>(k) / args.fps));
    }
    std::vector<float> positions, normals;
    for (std::size_t k = 0; k < frames; ++k) {
        const PlayerFrame frame = inFlight[k % 2];
        player.wait(frame);
        player.download(frame, positions, normals);
        if (k + 2 < frames) {
            inFlight[k % 2] = player.submit(static_cast<double>(k + 2) / args.fps); // the GPU runs on meanwhile
        }
        for (std::size_t i = 0; i < playback.denseVertices; ++i) {
            for (int c = 0; c < 3; ++c) {
                mesh.positions(static_cast<Eigen::Index>(i), c) = positions[3 * i + c];
                mesh.normals(static_cast<Eigen::Index>(i), c) = normals[3 * i + c];
            }
        }
        char name[32];
        std::snprintf(name, sizeof name, "frame_%04zu.%s", k, args.format.c_str());
        writeMesh(std::filesystem::path(args.out) / name, mesh);
        progress.update(static_cast<double>(k + 1) / static_cast<double>(frames), name);
    }
    progress.done();
    std::cout << "wrote " << frames << " frames of " << playback.denseVertices << " vertices to " << args.out << "\n";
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
