#include "play_to_files.hpp"

#include "facsmap/gpu/context.hpp"
#include "facsmap/playback/player.hpp"
#include "facsmap/core/error.hpp"
#include "facsmap/rig/playback_rig.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace facsmap::cli {

PlayToFilesResult playToFiles(const Rig& rig, const Recipe& recipe, const std::filesystem::path& dir,
                              const PlayToFilesOptions& options, Progress* progress) {
    if (!(options.fps > 0.0 && options.fps <= 1000.0)) {
        throw InvalidInput("--fps " + std::to_string(options.fps) + ": expected a rate in (0, 1000]");
    }
    checkAgainst(recipe, actionUnitNames(rig));

    const Context context;
    PlayerOptions playerOptions;
    playerOptions.readback = true;
    playerOptions.framesInFlight = 2;
    playerOptions.format = PlayerVertexFormat::PositionNormalFloat;
    Player player(context, buildPlaybackRig(rig), playerOptions);
    player.setRecipe(recipe);
    std::filesystem::create_directories(dir);

    const auto frames = static_cast<std::size_t>(std::floor(recipe.duration() * options.fps)) + 1;
    PlayToFilesResult result;
    result.frames = frames;
    result.device = context.deviceName();
    std::vector<double> gpuMs;
    Mesh mesh;
    mesh.faces = rig.target.faces;
    mesh.positions.resize(static_cast<Eigen::Index>(rig.target.vertexCount()), 3);
    mesh.normals.resize(static_cast<Eigen::Index>(rig.target.vertexCount()), 3);
    reportStage(progress, "play '" + recipe.name + "' (" + std::to_string(frames) + " frames) on " + result.device);
    // Two frames in flight: the GPU computes frame k+2 while frame k is written.
    std::vector<PlayerFrame> inFlight;
    for (std::size_t k = 0; k < std::min<std::size_t>(2, frames); ++k) {
        inFlight.push_back(player.submit(static_cast<double>(k) / options.fps));
    }
    std::vector<float> positions;
    std::vector<float> normals;
    for (std::size_t k = 0; k < frames; ++k) {
        const PlayerFrame frame = inFlight[k % 2];
        player.wait(frame);
        gpuMs.push_back(player.gpuMilliseconds(frame));
        player.download(frame, positions, normals);
        if (k + 2 < frames) {
            inFlight[k % 2] = player.submit(static_cast<double>(k + 2) / options.fps);
        }
        for (Eigen::Index i = 0; i < mesh.positions.rows(); ++i) {
            for (int c = 0; c < 3; ++c) {
                mesh.positions(i, c) = positions[static_cast<std::size_t>(3 * i + c)];
                mesh.normals(i, c) = normals[static_cast<std::size_t>(3 * i + c)];
            }
        }
        char name[32];
        std::snprintf(name, sizeof name, "frame_%04zu", k);
        writeMesh(dir / (name + options.extension), mesh);
        reportUpdate(progress, static_cast<double>(k + 1) / static_cast<double>(frames), name);
    }
    reportDone(progress);
    std::sort(gpuMs.begin(), gpuMs.end());
    result.gpuMillisecondsMedian = gpuMs[gpuMs.size() / 2];
    return result;
}

} // namespace facsmap::cli
