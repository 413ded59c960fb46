#include "play_to_files.hpp"

#include "facsmap/engine/context.hpp"
#include "facsmap/engine/player.hpp"
#include "facsmap/solver/error.hpp"
#include "facsmap/solver/playback_rig.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace facsmap::cli {

PlayToFilesResult playToFiles(const Rig& rig, const Recipe& recipe, const std::filesystem::path& dir,
                              const PlayToFilesOptions& options, Progress* progress) {
    if (!(options.fps > 0.0) || !std::isfinite(options.fps)) {
        throw InvalidInput("--fps must be a positive number");
    }
    std::vector<std::string> rigAus;
    for (const ActionUnit& au : rig.actionUnits) {
        rigAus.push_back(au.name);
    }
    checkAgainst(recipe, rigAus);
    std::filesystem::create_directories(dir);

    const Context context;
    PlayerOptions playerOptions;
    playerOptions.readback = true;
    playerOptions.format = PlayerVertexFormat::PositionNormalFloat;
    Player player(context, buildPlaybackRig(rig), playerOptions);
    player.setRecipe(recipe);

    const auto frames = static_cast<std::size_t>(std::floor(recipe.duration() * options.fps)) + 1;
    PlayToFilesResult result;
    result.frames = frames;
    result.device = context.deviceName();
    std::vector<double> gpuMs;
    Mesh mesh = rig.target;
    mesh.normals.resize(static_cast<Eigen::Index>(rig.target.vertexCount()), 3);
    std::vector<float> positions;
    std::vector<float> normals;
    reportStage(progress, "play '" + recipe.name + "' on " + context.deviceName());
    for (std::size_t f = 0; f < frames; ++f) {
        const PlayerFrame frame = player.submit(static_cast<double>(f) / options.fps);
        player.wait(frame);
        gpuMs.push_back(player.gpuMilliseconds(frame));
        player.download(frame, positions, normals);
        for (Eigen::Index i = 0; i < mesh.positions.rows(); ++i) {
            for (int c = 0; c < 3; ++c) {
                mesh.positions(i, c) = positions[static_cast<std::size_t>(3 * i + c)];
                mesh.normals(i, c) = normals[static_cast<std::size_t>(3 * i + c)];
            }
        }
        char name[32];
        std::snprintf(name, sizeof name, "frame_%04zu", f);
        writeMesh(dir / (name + options.extension), mesh);
        reportUpdate(progress, static_cast<double>(f + 1) / static_cast<double>(frames), name);
    }
    reportDone(progress);
    std::sort(gpuMs.begin(), gpuMs.end());
    result.gpuMillisecondsMedian = gpuMs[gpuMs.size() / 2];
    return result;
}

} // namespace facsmap::cli
